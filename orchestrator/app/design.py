"""Multi-criteria choice of the drive torques of one case, and of a damper when a latch takes too
much energy.

Candidates are the constant torque pairs of an ``n x n`` grid over [0, cap]^2 N*m, each run in
full (one batch, :func:`orchestrator.app.batch.run_batch`). A candidate that deploys by t_max
has four costs, all to be small: the largest drive torque max(T1, T2) [N*m] (the paper's
metric), the larger latch impact energy of the two axes [J], the larger peak lock holding torque
|reaction| [N*m] and the deployment time [s]. The Pareto set is the candidates no other one
beats in all four. Under the user's limits (each latch's energy, each lock's torque, a DC motor
line tau = stall_torque (1 - omega / free_speed) that has to deliver the constant torque at
every speed the axis reaches) the recommendation is the admissible candidate with the smallest
drive torque (then the shortest deployment), with its margin to each limit. When only the
latch energy keeps candidates out, the damper that brings it under the limit is sized
(:func:`orchestrator.app.damper.size_damper`) for the cheapest such candidate, on the axis
whose latch takes more (the other latch's energy is then shown, not sized).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import Field, ValidationError

from ..errors import SpecError
from ..io.hdf5 import latch_summary
from ..io.spec import (
    DEFAULT_MAX_CASES,
    CaseSpec,
    _as_json,
    _plain,
    _Strict,
    cases_of,
    format_validation_error,
    read_spec_file,
)
from .batch import run_batch
from .damper import DEVICES, DamperSizing, size_damper
from .surfaces import with_torques

#: the costs, in column order, with their units
COSTS = (("drive_torque", "N*m"), ("latch_energy", "J"), ("lock_torque", "N*m"),
         ("deploy_time", "s"))


class Motor(_Strict):
    """DC motor line: stall torque [N*m], no-load speed [rad/s]."""

    stall_torque: Annotated[float, Field(gt=0, le=1e4)]
    free_speed: Annotated[float, Field(gt=0, le=1e4)]


class Limits(_Strict):
    """The ``limits:`` section of a spec file (each optional): ``latch_energy`` [J] of each
    latch, ``lock_torque`` [N*m] of each lock, ``motor`` the drive of each axis."""

    latch_energy: Annotated[float, Field(gt=0, le=1e6)] | None = None
    lock_torque: Annotated[float, Field(gt=0, le=1e6)] | None = None
    motor: Motor | None = None


def load_limits_spec(path, max_cases: int = DEFAULT_MAX_CASES) -> tuple[list[CaseSpec], Limits]:
    """The cases of a spec file (its sweep, if any) and its ``limits:`` section (required)."""
    p = Path(path)
    data = read_spec_file(p)
    if "limits" not in data:
        raise SpecError(f"{p}: limits: required (latch_energy, lock_torque, motor)")
    raw = data.pop("limits")
    data.pop("uncertain", None)  # a study file may hold both; design uses the nominal case
    try:
        _plain(raw, "limits")
        limits = Limits.model_validate_json(_as_json(raw), strict=True)
    except ValidationError as exc:
        raise SpecError("\n".join(format_validation_error(exc, f"{p}: limits."))) from None
    if limits == Limits():
        raise SpecError(f"{p}: limits: name at least one of latch_energy, lock_torque, motor "
                        "(without a limit every deploying pair is admissible)")
    return cases_of(data, p, max_cases), limits


@dataclass
class CaseDesign:
    """The candidates of one case and the choice among them (see the module docstring).

    ``pairs`` (n, 2) [N*m]; ``costs`` (n, 4) in :data:`COSTS` order (nan for a candidate that
    does not deploy by t_max); ``peak_omega`` (n, 2) [rad/s]; ``pareto``, ``admissible`` (n,)
    bool; ``recommended`` the index of the recommendation (None: no admissible candidate);
    ``margins`` limit - value per limit of the recommendation (positive: inside); ``damper``
    the sizing of a damper (axis, result) when the latch energy alone excluded the cheapest
    candidates."""

    name: str
    mode: str
    airspeed: float
    pairs: np.ndarray
    costs: np.ndarray
    peak_omega: np.ndarray
    pareto: np.ndarray
    admissible: np.ndarray
    recommended: int | None = None
    margins: dict[str, float] = field(default_factory=dict)
    damper: tuple[int, DamperSizing] | None = None
    damper_device: str = "damping"
    note: str = ""
    closest: str = ""   # with no admissible candidate: the one nearest every limit


def pareto_mask(costs: np.ndarray) -> np.ndarray:
    """(n,) bool: rows of ``costs`` (n, k) that no other row dominates (<= in every column and
    < in one); rows with a nan are never in the set."""
    costs = np.asarray(costs, dtype=float)
    ok = np.isfinite(costs).all(axis=1)
    mask = np.zeros(len(costs), dtype=bool)
    idx = np.flatnonzero(ok)
    C = costs[idx]
    for n, i in enumerate(idx):
        dominated = np.all(C <= C[n], axis=1) & np.any(C < C[n], axis=1)
        mask[i] = not dominated.any()
    return mask


def _costs(spec: CaseSpec, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    results = run_batch([with_torques(spec, T1, T2) for T1, T2 in pairs])
    costs = np.full((len(pairs), 4), np.nan)
    omega = np.full((len(pairs), 2), np.nan)
    for i, r in enumerate(results):
        if not (r.deployed and r.deploy_time <= spec.time.t_max + 1e-12):
            continue
        a = r.arrays
        costs[i] = (max(pairs[i]), np.nanmax(latch_summary(r)["latch_energy"]),
                    np.nanmax(np.abs(a["reaction_torque"])), r.deploy_time)
        omega[i] = np.nanmax(np.abs(a["omega"]), axis=0)
    return costs, omega


def admissible_mask(pairs, costs, omega, limits: Limits, skip_energy: bool = False
                    ) -> np.ndarray:
    """(n,) bool: deploys by t_max and within every limit (the latch energy's unless
    ``skip_energy``)."""
    ok = np.isfinite(costs).all(axis=1)
    if limits.latch_energy is not None and not skip_energy:
        ok &= costs[:, 1] <= limits.latch_energy
    if limits.lock_torque is not None:
        ok &= costs[:, 2] <= limits.lock_torque
    if limits.motor is not None:
        m = limits.motor
        ok &= np.all(pairs <= m.stall_torque, axis=1)
        # the constant torque is available up to omega = free_speed (1 - T / stall)
        ok &= np.all(omega <= m.free_speed * (1 - pairs / m.stall_torque), axis=1)
    return ok


def _margins(i: int, pairs, costs, omega, limits: Limits) -> dict[str, float]:
    out = {}
    if limits.latch_energy is not None:
        out["latch_energy"] = limits.latch_energy - costs[i, 1]
    if limits.lock_torque is not None:
        out["lock_torque"] = limits.lock_torque - costs[i, 2]
    if limits.motor is not None:
        m = limits.motor
        out["motor_torque"] = float(m.stall_torque - pairs[i].max())
        out["motor_speed"] = float(np.min(m.free_speed * (1 - pairs[i] / m.stall_torque)
                                          - omega[i]))
    return out


def _scales(limits: Limits) -> dict[str, float]:
    """The limit of each margin of :func:`_margins`, to make it relative."""
    m = limits.motor
    return {"latch_energy": limits.latch_energy or 1.0, "lock_torque": limits.lock_torque or 1.0,
            "motor_torque": m.stall_torque if m else 1.0, "motor_speed": m.free_speed if m else 1.0}


def closest_text(pairs, costs, omega, limits: Limits) -> str:
    """The deploying candidate whose worst margin, relative to its limit, is the least bad,
    and the limits it misses and by how much ('' when none deploys)."""
    deploying = np.flatnonzero(np.isfinite(costs).all(axis=1))
    if not len(deploying):
        return ""
    scale = _scales(limits)

    def worst(i: int) -> float:
        return min(v / scale[k] for k, v in _margins(i, pairs, costs, omega, limits).items())

    i = max(deploying, key=lambda i: (worst(i), -costs[i, 0]))
    units = {"latch_energy": "J", "lock_torque": "N*m", "motor_torque": "N*m",
             "motor_speed": "rad/s"}
    missed = ", ".join(f"{k} by {-v:.3g} {units[k]}" for k, v in
                       _margins(i, pairs, costs, omega, limits).items() if v < 0)
    return (f"closest: T1 = {pairs[i][0]:.3g}, T2 = {pairs[i][1]:.3g} N*m, over {missed}"
            if missed else "")


def _cheapest(mask: np.ndarray, costs: np.ndarray) -> int | None:
    if not mask.any():
        return None
    idx = np.flatnonzero(mask)
    return int(idx[np.lexsort((costs[idx, 3], costs[idx, 0]))[0]])


def design_case(spec: CaseSpec, limits: Limits, *, cap: float = 60.0, grid: int = 13,
                damper: bool = True, c_max: float = 50.0, device: str = "damping"
                ) -> CaseDesign:
    """Candidates, Pareto set and recommendation of one case (see the module docstring).

    Parameters
    ----------
    spec : the case; its drives are replaced by the candidates' constant torques.
    limits : the limits the recommendation has to meet.
    cap : the candidates cover [0, cap]^2 N*m on a ``grid`` x ``grid`` lattice.
    damper : size a damper when the latch energy alone excludes the cheapest candidates.
    c_max : the largest damping coefficient [N*m*s/rad] (or brake torque [N*m]) tried.
    device : 'damping' (a rotary damper) or 'friction' (a brake), see ``size_damper``.
    """
    T = np.linspace(0.0, cap, grid)
    pairs = np.array([(a, b) for a in T for b in T])
    costs, omega = _costs(spec, pairs)
    res = CaseDesign(spec.name, spec.mode, spec.airspeed, pairs, costs, omega,
                     pareto_mask(costs), admissible_mask(pairs, costs, omega, limits))
    res.recommended = _cheapest(res.admissible, costs)
    if res.recommended is not None:
        res.margins = _margins(res.recommended, pairs, costs, omega, limits)
        return res
    if not np.isfinite(costs).all(axis=1).any():
        res.note = f"no candidate up to {cap:g} N*m deploys by t_max"
        return res
    res.closest = closest_text(pairs, costs, omega, limits)
    rest = admissible_mask(pairs, costs, omega, limits, skip_energy=True)
    i = _cheapest(rest, costs)
    if i is None:
        res.note = "no candidate meets the lock-torque and motor limits"
        return res
    res.note = "every candidate inside the other limits exceeds the latch-energy limit"
    if damper and limits.latch_energy is not None:
        case = with_torques(spec, *pairs[i])
        energies = latch_summary(run_batch([case])[0])["latch_energy"]
        axis = int(np.nanargmax(energies)) + 1
        sizing = size_damper(case, axis, limits.latch_energy, c_max=c_max, tol=1e-2,
                             device=device)
        res.damper, res.damper_device = (axis, sizing), device
        what = "a damper" if device == "damping" else "a brake"
        res.note += (f"; {what} on axis {axis} for ({pairs[i][0]:g}, {pairs[i][1]:g}) N*m: "
                     f"{damper_outcome(sizing, device, limits.latch_energy)}")
    return res


def damper_outcome(sizing, device: str, limit: float) -> str:
    """What a sized damper (or brake) does, then the sizing's status: ``damping 44.5
    N*m*s/rad: latch energy 14.6 J (limit 15 J), deploys in 0.432 s; sizing: ok``."""
    if not math.isfinite(sizing.damping):
        return f"none found; sizing: {sizing.status}"
    does = (f"deploys in {sizing.deploy_time:.3g} s" if sizing.deploys else
            "does not deploy by t_max" if math.isnan(sizing.deploy_time) else
            f"deploys too late ({sizing.deploy_time:.3g} s)")
    return (f"{device} {sizing.damping:.3g} {DEVICES[device]}: latch energy "
            f"{sizing.energy:.3g} J (limit {limit:g} J), {does}; sizing: {sizing.status}")


def design_task(spec_json: str, limits_json: str, cap: float, grid: int, damper: bool,
                c_max: float, device: str = "damping") -> CaseDesign:
    """Worker entry point (picklable arguments)."""
    return design_case(CaseSpec.model_validate_json(spec_json),
                       Limits.model_validate_json(limits_json), cap=cap, grid=grid,
                       damper=damper, c_max=c_max, device=device)


def write_design(f, res: CaseDesign, limits: Limits) -> None:
    """Store one case's design as ``/design/<case name>`` (replacing an older one)."""
    g = f.require_group("design")
    if res.name in g:
        del g[res.name]
    h = g.create_group(res.name)
    h.attrs.update({"mode": res.mode, "airspeed": res.airspeed, "note": res.note,
                    "costs": ", ".join(f"{n} [{u}]" for n, u in COSTS),
                    "limits": limits.model_dump_json(),
                    "recommended": -1 if res.recommended is None else res.recommended})
    for key in ("pairs", "costs", "peak_omega", "pareto", "admissible"):
        h.create_dataset(key, data=getattr(res, key))
    for k, v in res.margins.items():
        h.attrs[f"margin_{k}"] = v
    if res.damper is not None:
        axis, s = res.damper
        h.attrs.update({"damper_axis": axis, "damper_c": s.damping, "damper_status": s.status,
                        "damper_device": res.damper_device,
                        "damper_energy": s.energy, "damper_deploy_time": s.deploy_time})


def describe(res: CaseDesign) -> str:
    """One paragraph: the Pareto set's size and the recommendation with its margins."""
    head = (f"{res.name} ({res.mode}, {res.airspeed:g} m/s): {int(res.pareto.sum())} Pareto "
            f"designs of {int(np.isfinite(res.costs).all(axis=1).sum())} that deploy")
    if res.recommended is None:
        return head + f"; none admissible: {res.note}" + (
            f"; {res.closest}." if res.closest else ".")
    i = res.recommended
    c = res.costs[i]
    margins = ", ".join(f"{k} {v:+.3g}" for k, v in res.margins.items())
    return (head + f"; recommended T1 = {res.pairs[i][0]:.3g}, T2 = {res.pairs[i][1]:.3g} N*m: "
            f"latch {c[1]:.3g} J, lock {c[2]:.3g} N*m, deploys in {c[3]:.3f} s"
            + (f" (margins: {margins})" if margins else "") + ".")

"""Minimum constant driving torques for deployment within t_max (the paper's Table 3).

For one case (mode, airspeed, wing), with ``ok(T1, T2)`` = "both axes latch by t_max":

* (a) ``T1_given_T2``: the smallest T1 with the case's own T2, and ``T2_given_T1`` likewise;
* (b) the paper's metric: the smallest ``T* = max(T1, T2)``. Where more torque never slows the
  deployment, a pair whose larger torque is T* is feasible iff (T*, T*) is, so T* is found on the
  diagonal; the non-binding axis is then reduced to its own minimum, giving ``pair``;
* (c) the frontier: the smallest T1 for a few T2 values (just-in-time deployment).

Every minimum is bracketed in [0, cap] and bisected on feasibility to ``tol`` [N*m]: the value
reported deploys by t_max and the value minus ``tol`` does not. Monotonicity is checked by
sampling below each minimum; where the physics is not monotone (a lower torque deploys), the
result says so. A case that cannot deploy at the cap is a result: ``cannot deploy``, with the
furthest angles reached.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..cosim.loop import RunResult, TimeSettings, run
from ..io.build import setup_of
from ..io.spec import CaseSpec
from .surfaces import with_torques


@dataclass
class MinTorqueResult:
    """Outcome of the search for one case; torques in N*m, times in s, angles in deg."""

    name: str
    mode: str
    airspeed: float
    status: str                       # 'ok' | 'cannot deploy' (+ '; non-monotone: ...')
    tol: float
    cap: float
    T_minmax: float = math.nan
    pair: tuple[float, float] = (math.nan, math.nan)
    deploy_time: float = math.nan
    T1_given_T2: float = math.nan
    T2_given_T1: float = math.nan
    given: tuple[float, float] = (math.nan, math.nan)
    frontier: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    furthest_deg: tuple[float, float] = (math.nan, math.nan)
    evaluations: int = 0
    best_run: RunResult | None = None
    notes: list[str] = field(default_factory=list)


class _Evaluator:
    """Cached deployment runs of one case at given constant torques."""

    def __init__(self, spec: CaseSpec):
        self.spec = spec
        self.setup = setup_of(spec)
        t = spec.time
        self.time = TimeSettings(dt=t.dt, t_max=t.t_max, t_end=t.t_max, substeps=t.substeps)
        self.cache: dict[tuple[float, float], RunResult] = {}

    def run(self, T1: float, T2: float) -> RunResult:
        key = (round(T1, 12), round(T2, 12))
        if key not in self.cache:
            integ = self.setup.integrator(with_torques(self.spec, T1, T2))
            self.cache[key] = run(integ, self.setup.backend, self.time, self.setup.coupling)
        return self.cache[key]

    def ok(self, T1: float, T2: float) -> bool:
        r = self.run(T1, T2)
        return r.deployed and r.deploy_time <= self.spec.time.t_max + 1e-12


def _bisect(ok, cap: float, tol: float) -> float | None:
    """Smallest x in [0, cap] with ok(x) (to tol), assuming monotone; None if not ok(cap)."""
    if ok(0.0):
        return 0.0
    if not ok(cap):
        return None
    lo, hi = 0.0, cap
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return hi


def _monotone_check(ok, x: float, label: str, notes: list[str]) -> None:
    for frac in (0.25, 0.5, 0.75):
        if x > 0 and ok(frac * x):
            notes.append(f"non-monotone: {label} = {frac * x:.3g} N*m also deploys "
                         f"(below the bisected {x:.3g})")
            return


def search(spec: CaseSpec, cap: float = 100.0, tol: float = 0.1,
           frontier_points: int = 4) -> MinTorqueResult:
    """Minimum torques of one case (see the module docstring)."""
    ev = _Evaluator(spec)
    d = spec.drive
    given = (getattr(d.axis1, "torque", math.nan), getattr(d.axis2, "torque", math.nan))
    res = MinTorqueResult(name=spec.name, mode=spec.mode, airspeed=spec.airspeed, status="ok",
                          tol=tol, cap=cap, given=given)
    T_star = _bisect(lambda T: ev.ok(T, T), cap, tol)
    if T_star is None:
        r = ev.run(cap, cap)
        res.status = "cannot deploy"
        res.furthest_deg = tuple(float(x) for x in np.degrees(np.nanmax(r.arrays["theta"], 0)))
        res.best_run = r
        res.notes.append(f"not deployed by t_max = {spec.time.t_max:g} s with {cap:g} N*m on "
                         f"both axes; furthest angles {res.furthest_deg[0]:.1f} / "
                         f"{res.furthest_deg[1]:.1f} deg")
        res.evaluations = len(ev.cache)
        return res
    _monotone_check(lambda T: ev.ok(T, T), T_star, "T1 = T2", res.notes)
    res.T_minmax = T_star
    T1_red = _bisect(lambda T: ev.ok(T, T_star), T_star, tol)
    T2_red = _bisect(lambda T: ev.ok(T_star, T), T_star, tol)
    pair = (T1_red, T_star) if T1_red < T2_red else (T_star, T2_red)
    res.pair = pair
    best = ev.run(*pair)
    res.best_run, res.deploy_time = best, best.deploy_time
    if not any(math.isnan(g) for g in given):
        t1 = _bisect(lambda T: ev.ok(T, given[1]), cap, tol)
        t2 = _bisect(lambda T: ev.ok(given[0], T), cap, tol)
        res.T1_given_T2 = math.nan if t1 is None else t1
        res.T2_given_T1 = math.nan if t2 is None else t2
    rows = []
    for T2 in np.linspace(0.0, 2.0 * T_star, frontier_points) if frontier_points else []:
        t1 = _bisect(lambda T, T2=T2: ev.ok(T, T2), cap, tol)
        rows.append((math.nan if t1 is None else t1, float(T2)))
    res.frontier = np.array(rows, dtype=float).reshape(-1, 2)
    if res.notes:
        res.status += "; " + "; ".join(res.notes)
    res.evaluations = len(ev.cache)
    return res


def write_result(f, spec: CaseSpec, res: MinTorqueResult) -> None:
    """Store ``res`` under /mintorque/<name> and its best run under /cases (HDF5 file ``f``)."""
    from ..io.hdf5 import write_case

    g = f.require_group("mintorque")
    if spec.name in g:
        del g[spec.name]
    m = g.create_group(spec.name)
    m.attrs.update({"mode": res.mode, "airspeed": res.airspeed, "status": res.status,
                    "tol": res.tol, "cap": res.cap, "T_minmax": res.T_minmax,
                    "pair": np.array(res.pair), "deploy_time": res.deploy_time,
                    "T1_given_T2": res.T1_given_T2, "T2_given_T1": res.T2_given_T1,
                    "given": np.array(res.given), "furthest_deg": np.array(res.furthest_deg),
                    "evaluations": res.evaluations, "units": "N*m, s, deg"})
    d = m.create_dataset("frontier", data=res.frontier)
    d.attrs["columns"] = "T1_min, T2"
    d.attrs["units"] = "N*m"
    if res.best_run is not None:
        pair = res.pair if res.status.startswith("ok") else (res.cap, res.cap)
        best_spec = with_torques(spec, *pair)
        g_case = write_case(f["cases"], best_spec, res.best_run)
        m.attrs["best_case_id"] = g_case.attrs["case_id"]


def search_task(spec_json: str, cap: float, tol: float, frontier_points: int) -> MinTorqueResult:
    """Worker entry point (picklable arguments)."""
    return search(CaseSpec.model_validate_json(spec_json), cap, tol, frontier_points)

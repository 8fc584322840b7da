"""Damper sizing: the smallest rotary damper on one axis that brings its latch impact energy
under a limit while the wing still deploys by t_max.

The damping coefficient c [N*m*s/rad] of ``joints.axisN.damping`` (or the torque F [N*m] of a
friction brake, ``joints.axisN.friction``) is searched on [0, c_max] on
the co-simulation outcome itself, no model assumed: each round runs ``lanes`` values of c
spread over the current bracket as one batch (:func:`orchestrator.app.batch.run_batch`) and
keeps the sub-interval where the latch energy crosses the limit, so the bracket shrinks by a
factor ``lanes + 1`` per round until it is narrower than ``tol``. The first round spans the
whole range and is the monotonicity check: if the energy rises anywhere with c on that grid,
or crosses the limit more than once, the result says so (``status``) and the smallest
crossing is bracketed, not assumed to be the only one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..io.hdf5 import latch_summary
from ..io.spec import CaseSpec
from .batch import run_batch


@dataclass
class DamperSizing:
    """Result of :func:`size_damper` (c in N*m*s/rad, energies in J, times in s).

    ``damping`` the smallest c found meeting the energy limit (the upper end of the final
    bracket, so it meets the limit; nan if none up to ``c_max``); ``bracket`` (lo, hi) with
    the energy above the limit at lo and within it at hi; ``energy`` and ``deploy_time`` of
    the run at ``damping``; ``deploys`` whether that run deploys by t_max; ``status`` 'ok',
    'no damper needed', 'limit not met up to c_max', 'too slow: ...' (the damper that meets
    the limit no longer deploys by t_max) or 'non-monotone: ...'; ``samples`` every (c,
    energy, deploy_time) run, sorted by c; ``stalled_from`` the smallest c of the first grid
    whose axis did not latch by t_end (nan if none)."""

    axis: int
    limit: float
    damping: float = math.nan
    bracket: tuple[float, float] = (math.nan, math.nan)
    energy: float = math.nan
    deploy_time: float = math.nan
    deploys: bool = False
    status: str = ""
    stalled_from: float = math.nan
    samples: list[tuple[float, float, float]] = field(default_factory=list)


#: what can be sized: the joint field and its unit
DEVICES = {"damping": "N*m*s/rad", "friction": "N*m"}


def _runs(spec: CaseSpec, axis: int, cs: np.ndarray, device: str = "damping"
          ) -> list[tuple[float, float, float]]:
    """(c, latch energy of ``axis`` [J] (inf if it never latched), deploy time [s]) per c."""
    key = f"joints.axis{axis}.{device}"
    specs = [spec.replace(**{key: float(c), "name": spec.name}) for c in cs]
    out = []
    for c, r in zip(cs, run_batch(specs)):
        e = latch_summary(r)["latch_energy"][axis - 1]
        t = r.deploy_time if r.deployed else math.nan
        out.append((float(c), math.inf if math.isnan(e) else float(e), float(t)))
    return out


def size_damper(spec: CaseSpec, axis: int, energy_limit: float, *, c_max: float = 100.0,
                tol: float = 1e-3, lanes: int = 16, device: str = "damping") -> DamperSizing:
    """The smallest damping coefficient (or friction brake torque) on ``axis`` meeting
    ``energy_limit``.

    Parameters
    ----------
    spec : the case (its drives, backend, t_max); its damping on ``axis`` is replaced.
    axis : 1 (non-fixed) or 2 (fixed).
    energy_limit : the largest acceptable latch impact energy of that axis [J].
    c_max : the largest damping coefficient tried [N*m*s/rad].
    tol : width of the final bracket [N*m*s/rad]: the answer is within tol above the
        smallest c meeting the limit (to the co-simulation's own accuracy).
    lanes : runs per round (one batch).
    device : 'damping' (a rotary damper, ``joints.axisN.damping``, c in N*m*s/rad) or
        'friction' (a brake over the whole travel, ``joints.axisN.friction`` in N*m, with the
        joint's ``friction_speed`` regularisation); ``c_max`` and ``tol`` are in its unit.

    Notes
    -----
    Every run goes to the spec's ``time.t_end`` (default t_max). A run whose axis has not
    latched by then counts as infinite energy (too much damping is not a way to meet the
    limit); give the spec a ``t_end`` beyond t_max to tell a damper that meets the limit too
    slowly ('too slow') from one that stalls the axis.
    """
    if axis not in (1, 2):
        raise ValueError(f"axis must be 1 or 2, got {axis}")
    if device not in DEVICES:
        raise ValueError(f"device must be one of {tuple(DEVICES)}, got {device!r}")
    if not (energy_limit > 0 and c_max > 0 and tol > 0 and lanes >= 2):
        raise ValueError("energy_limit, c_max and tol must be > 0, lanes >= 2")
    res = DamperSizing(axis=axis, limit=float(energy_limit))
    seen: dict[float, tuple[float, float, float]] = {}

    def evaluate(cs):
        new = [c for c in cs if float(c) not in seen]
        for s in _runs(spec, axis, np.array(new), device) if new else []:
            seen[s[0]] = s
        return [seen[float(c)] for c in cs]

    grid = evaluate(np.linspace(0.0, c_max, lanes + 1))
    energies = np.array([e for _, e, _ in grid])
    ok = energies <= energy_limit
    notes = []
    finite = np.isfinite(energies)
    if np.any(np.diff(energies[finite]) > 1e-9 * np.nanmax(np.abs(energies[finite]), initial=1)):
        notes.append("latch energy rises with damping somewhere on [0, c_max]")
    if np.count_nonzero(np.diff(ok[finite].astype(int))) > 1:
        notes.append("the energy crosses the limit more than once")
    stalled = res.stalled_from = float(grid[int(np.argmin(finite))][0]) if not finite.all() \
        else math.nan
    if ok[0]:
        res.damping, res.bracket = 0.0, (0.0, 0.0)
        res.status = "no damper needed"
    elif not ok.any():
        res.status = f"limit not met up to c_max = {c_max:g} {DEVICES[device]}"
    else:
        j = int(np.argmax(ok))
        lo, hi = grid[j - 1][0], grid[j][0]
        while hi - lo > tol:
            inner = evaluate(np.linspace(lo, hi, lanes + 2)[1:-1])
            pts = [(lo, False)] + [(c, e <= energy_limit) for c, e, _ in inner] + [(hi, True)]
            k = next(i for i, (_, good) in enumerate(pts) if good)
            lo, hi = pts[k - 1][0], pts[k][0]
        res.damping, res.bracket = hi, (lo, hi)
    if math.isfinite(res.damping):
        _, res.energy, res.deploy_time = seen[float(res.damping)]
        res.deploys = bool(res.deploy_time <= spec.time.t_max + 1e-12)
        if not res.status:
            res.status = "ok" if res.deploys else (
                f"too slow: with {device} {res.damping:.4g} {DEVICES[device]} the wing deploys "
                + ("not at all" if math.isnan(res.deploy_time)
                   else f"in {res.deploy_time:.4g} s > t_max = {spec.time.t_max:g} s"))
    if math.isfinite(stalled) and not res.status.startswith("ok"):
        res.status += f"; the axis does not latch by t_end from c = {stalled:.4g} on"
    if notes:
        res.status = "non-monotone: " + "; ".join(notes) + f"; the sizing itself: {res.status}"
    res.samples = sorted(seen.values())
    return res

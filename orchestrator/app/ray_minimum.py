"""A cheap upper bound of the paper's minimum-torque metric, for many sampled cases.

The paper's metric is the smallest ``T* = max(T1, T2)`` of constant torques that deploy the
wing by t_max. :func:`orchestrator.app.mintorque.search` maps the whole feasible region (a few
hundred runs, ~10 s a case on the panel backend). Here only the rays ``(T1, T2) = T d`` of a few
directions ``d`` (max component 1: ``max(T1, T2) = T`` on each) are searched, all at once as
one batch (:func:`orchestrator.app.outcomes.deploy_outcomes`): ``lanes + 1`` torques from 0 to
the cap on every ray, then the first change from failing to deploying is narrowed by k-section
to ``tol`` (in as many rounds as ``lanes`` runs a ray per round would take, with the fewest
runs that do it: from a grid step of 6.25 N*m to 0.2 N*m, two rounds of 5 runs a ray instead
of 16). The smallest deploying T over the rays is an upper
bound of the paper's T* (exact when its minimum lies on a ray: the paper's Table 3 minima lie
on T2 = 0 or near T1 = T2, which are rays here). More torque can fail (synchronous mode):
the first deploying grid point of each ray is bracketed, not the last failing one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..io.spec import CaseSpec
from .outcomes import deploy_outcomes

#: the ray directions (d1, d2), max component 1: T2 = 0, T2 = T1 / 2, T1 = T2, T1 = T2 / 2
#: (not T1 = 0: axis 1 has to be driven against its own inertia in every mode)
RAYS = ((1.0, 0.0), (1.0, 0.5), (1.0, 1.0), (0.5, 1.0))
#: samples per second of the ray metric over the full feasibility map per sample
#: (``--metric search``), measured by ``python bench/uncertainty.py`` on the paper example
#: (3.84-3.86x in two runs, 2026-12-24, after the k-section's rounds were trimmed; both
#: metrics also gained from the grouped panel kernel): the figure ``foldwing uncertainty
#: --help`` states
SEARCH_SLOWDOWN = 3.9


@dataclass(frozen=True)
class RayMinimum:
    """``T`` [N*m] the smallest max(T1, T2) found (nan: none up to the cap), ``pair`` its
    torques, ``per_ray`` (n_rays,) the smallest deploying T of every ray (nan: none),
    ``runs`` the co-simulations used, ``tol`` the bracket width [N*m]."""

    T: float
    pair: tuple[float, float]
    per_ray: np.ndarray
    runs: int
    tol: float


def _points_per_round(ratio: float, lanes: int) -> int:
    """Interior points per ray of a k-section round for a bracket ``ratio`` times the
    tolerance: the fewest that close it in as many rounds as ``lanes`` points would (each
    round divides the bracket by points + 1), so a round runs no more lanes than it needs."""
    rounds = max(1, math.ceil(math.log(ratio) / math.log(lanes + 1) - 1e-12))
    return max(1, min(lanes, math.ceil(ratio ** (1.0 / rounds) - 1e-12) - 1))


def ray_minimum(spec: CaseSpec, cap: float = 100.0, tol: float = 0.2, lanes: int = 16,
                rays=RAYS, outcomes=deploy_outcomes) -> RayMinimum:
    """The smallest max(T1, T2) [N*m] deploying ``spec`` by t_max along ``rays`` (see the
    module docstring); each answer is within ``tol`` above the first crossing of its ray.
    ``outcomes``: what runs the rounds (the signature of ``deploy_outcomes``; the shared
    batches of several samples, ``shared_batches.together``)."""
    d = np.asarray(rays, dtype=float)

    def ok(T: np.ndarray, rows: np.ndarray) -> np.ndarray:  # T (len(rows), k) on rays rows
        pairs = (T[:, :, None] * d[rows][:, None, :]).reshape(-1, 2)
        o = outcomes(spec, pairs, t_end=spec.time.t_max)
        good = o.deployed & (o.deploy_time <= spec.time.t_max + 1e-12)
        return good.reshape(T.shape)

    grid = np.linspace(0.0, cap, lanes + 1)
    T = np.tile(grid, (len(d), 1))
    good = ok(T, np.arange(len(d)))
    runs = T.size
    lo = np.full(len(d), np.nan)
    hi = np.full(len(d), np.nan)
    for r in range(len(d)):
        if good[r].any():
            j = int(np.argmax(good[r]))
            hi[r] = grid[j]
            lo[r] = grid[j - 1] if j else grid[j]
    while True:
        open_ = np.isfinite(hi) & (hi - lo > tol)
        if not open_.any():
            break
        idx = np.flatnonzero(open_)
        k = _points_per_round(float(np.max(hi[idx] - lo[idx])) / tol, lanes)
        x = np.array([np.linspace(lo[r], hi[r], k + 2)[1:-1] for r in idx])
        g = ok(x, idx)
        runs += x.size
        for row, r in enumerate(idx):
            j = int(np.argmax(g[row])) if g[row].any() else k
            hi[r] = x[row, j] if j < k else hi[r]
            lo[r] = x[row, j - 1] if j > 0 else lo[r]
    if not np.isfinite(hi).any():
        return RayMinimum(math.nan, (math.nan, math.nan), hi, runs, tol)
    best = int(np.nanargmin(hi))
    pair = (float(hi[best] * d[best, 0]), float(hi[best] * d[best, 1]))
    return RayMinimum(float(hi[best]), pair, hi, runs, tol)


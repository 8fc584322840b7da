"""Uncertainty studies: run every sample of a :class:`~orchestrator.uq.design.Design` as a
case, resumably (the sweep machinery: :func:`orchestrator.app.sweep.run_sweep`, on any executor
of :mod:`orchestrator.app.execution`), then read each case's figures of merit back from the
results file and summarise them: their distributions per mode and airspeed, which mode is the
best one at each airspeed in what fraction of the samples, and the Sobol indices of every
output to every input.

Two kinds of task: ``simulate`` runs each sample at its spec's drive laws; ``mintorque_task``
first finds the sample's minimum torque (:func:`~orchestrator.app.ray_minimum.ray_minimum`, or
the full feasibility map of :func:`~orchestrator.app.mintorque.search`) and stores the run at
that torque pair, so the latch energies, lock torques and deployment time are those of the
minimum-torque design of every sample.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import h5py
import numpy as np

from ..io.spec import CaseSpec
from ..uq.design import Design
from ..uq.sensitivity import SobolIndices, sobol_indices
from .sweep import SweepStats, run_sweep

#: metrics of the minimum torque per sample
METRICS = ("rays", "search")
#: samples per minimum-torque task (their searches share batches; a task's samples are kept
#: when it finishes, so this is also the granularity of a resumed study)
GROUP_SAMPLES = 8

#: per-case outputs read from a results file: name -> (unit, description)
OUTPUTS = {
    "deploy_time": ("s", "deployment time (nan: not deployed by t_end)"),
    "latch_energy_1": ("J", "energy absorbed by the axis-1 latch"),
    "latch_energy_2": ("J", "energy absorbed by the axis-2 latch"),
    "lock_torque_1": ("N*m", "peak |lock reaction torque| of axis 1"),
    "lock_torque_2": ("N*m", "peak |lock reaction torque| of axis 2"),
    "drive_torque": ("N*m", "peak |drive torque| of either axis"),
    "min_torque": ("N*m", "smallest max(T1, T2) deploying by t_max (nan: none up to the cap; "
                          "only with a minimum-torque metric)"),
}


def mintorque_task(spec_json: str, metric: str = "rays", cap: float = 100.0,
                   tol: float = 0.2) -> tuple:
    """Worker task: the sample's minimum torque by ``metric`` ('rays' or 'search'), then the
    run at that pair (at (cap, cap) when nothing deploys, so its outcome says so); returns
    ``(case_id, result, backend)`` with the run's spec in ``result.meta['run_spec']``."""
    return mintorque_group_task([spec_json], metric, cap, tol)[0]


def mintorque_group_task(spec_jsons: list[str], metric: str = "rays", cap: float = 100.0,
                         tol: float = 0.2) -> list[tuple]:
    """:func:`mintorque_task` of several samples of one batch key at once: their searches'
    rounds merged into shared batches (``shared_batches.together``) and the runs at their
    minima as one batch (the same numbers as one by one: a lane does not depend on the others
    of its batch)."""
    from .batch import run_batch
    from .mintorque import search
    from .ray_minimum import ray_minimum
    from .shared_batches import together
    from .surfaces import with_torques

    if metric not in METRICS:
        raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")
    specs = [CaseSpec.model_validate_json(j) for j in spec_jsons]
    if metric == "rays":
        found = [(f.T, f.pair, f.runs, "rays") for f in together(
            lambda spec, outcomes: ray_minimum(spec, cap=cap, tol=tol, outcomes=outcomes),
            specs)]
    else:
        found = [(f.T_minmax, f.pair, f.evaluations, f.status) for f in together(
            lambda spec, outcomes: search(spec, cap=cap, tol=tol, outcomes=outcomes), specs)]
    ran = [with_torques(spec, *(pair if np.isfinite(T) else (cap, cap)))
           for spec, (T, pair, _, _) in zip(specs, found)]
    out = []
    for spec, run_spec, result, (T, pair, runs, status) in zip(specs, ran, run_batch(ran),
                                                                found):
        result.meta["run_spec"] = run_spec.canonical_json()
        result.meta["case_attrs"] = {"min_torque": float(T),
                                     "min_pair": np.array(pair, dtype=float), "metric": metric,
                                     "metric_status": status, "metric_runs": int(runs),
                                     "metric_cap": float(cap), "metric_tol": float(tol)}
        out.append((spec.case_id, result, result.meta["backend"]))
    return out


def run_design(design: Design, out: Path, pool: Executor, *, progress: bool = True,
               replace: bool = False, metric: str | None = None, cap: float = 100.0,
               tol: float = 0.2) -> SweepStats:
    """Run every case of ``design`` not yet complete in ``out`` (see ``run_sweep``: each
    finished case is kept at once, a rerun skips it): at its spec's drive laws
    (``metric=None``) or at its minimum torque (``metric`` 'rays' or 'search', resolution
    ``tol`` N*m, torques up to ``cap`` N*m; the samples of one batch key in tasks of
    :data:`GROUP_SAMPLES`, whose searches share their batches). Call with the writer lock of
    ``out`` held."""
    if metric is None:
        return run_sweep(design.all_cases, out, pool, progress=progress, replace=replace)
    if metric not in METRICS:
        raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")
    return run_sweep(design.all_cases, out, pool, progress=progress, replace=replace,
                     task=partial(mintorque_task, metric=metric, cap=cap, tol=tol),
                     group_task=partial(mintorque_group_task, metric=metric, cap=cap,
                                        tol=tol), batch_lanes=GROUP_SAMPLES)


def case_outputs(g: h5py.Group) -> dict[str, float]:
    """The :data:`OUTPUTS` of one stored case group (SI)."""
    le = np.asarray(g.attrs["latch_energy"], dtype=float)
    reaction = np.abs(g["reaction_torque"][()]) if len(g["t"]) else np.full((1, 2), np.nan)
    drive = np.abs(g["torque_drive"][()]) if len(g["t"]) else np.full((1, 2), np.nan)
    lock = np.nanmax(reaction, axis=0)
    return {"deploy_time": float(g.attrs["deploy_time"]),
            "latch_energy_1": float(le[0]), "latch_energy_2": float(le[1]),
            "lock_torque_1": float(lock[0]), "lock_torque_2": float(lock[1]),
            "drive_torque": float(np.nanmax(drive)),
            "min_torque": float(g.attrs.get("min_torque", np.nan))}


def read_outputs(design: Design, out: Path) -> dict[str, np.ndarray]:
    """Each output as an array (n_bases, n_samples), in design order (nan where a case is
    missing from ``out``)."""
    nb, m = len(design.bases), len(design.unit)
    res = {k: np.full((nb, m), np.nan) for k in OUTPUTS}
    with h5py.File(out, "r") as f:
        by_request = {str(g.attrs.get("request_id", cid)): g for cid, g in f["cases"].items()
                      if g.attrs.get("status") == "complete"}
        for b, row in enumerate(design.cases):
            for k, spec in enumerate(row):
                g = by_request.get(spec.case_id)
                if g is None:
                    continue
                for name, v in case_outputs(g).items():
                    res[name][b, k] = v
    return res


@dataclass(frozen=True)
class ModeChoice:
    """At each airspeed (``airspeeds``, m/s), the fraction of the samples in which each of
    ``modes`` has the smallest ``metric`` by more than ``resolution`` (``probability``
    (n_airspeeds, n_modes)); ``tie`` (n_airspeeds,) the fraction in which two or more modes
    are within ``resolution`` of the smallest (the search cannot tell them apart); ``none``
    (n_airspeeds,) the fraction in which no mode deploys. Each row of probability, plus tie
    and none, sums to 1."""

    metric: str
    airspeeds: tuple[float, ...]
    modes: tuple[str, ...]
    probability: np.ndarray
    tie: np.ndarray
    none: np.ndarray
    samples: int
    resolution: float


def mode_choice(design: Design, values: np.ndarray, metric: str, resolution: float = 0.0
                ) -> ModeChoice:
    """Which mode minimises ``values`` (n_bases, n_samples) per airspeed and sample (nan:
    infeasible); modes within ``resolution`` of the smallest value tie."""
    speeds = tuple(sorted({b.airspeed for b in design.bases}))
    modes = tuple(dict.fromkeys(b.mode for b in design.bases))
    m = values.shape[1]
    prob = np.zeros((len(speeds), len(modes)))
    tie, none = np.zeros(len(speeds)), np.zeros(len(speeds))
    for i, v in enumerate(speeds):
        table = np.full((len(modes), m), np.inf)
        for b, base in enumerate(design.bases):
            if base.airspeed == v:
                row = values[b]
                table[modes.index(base.mode)] = np.where(np.isfinite(row), row, np.inf)
        low = table.min(axis=0)
        feasible = np.isfinite(low)
        near = np.sum(table <= low + resolution, axis=0)
        unique = feasible & (near == 1)
        best = np.argmin(table, axis=0)
        for j in range(len(modes)):
            prob[i, j] = np.mean(unique & (best == j))
        tie[i] = np.mean(feasible & (near > 1))
        none[i] = np.mean(~feasible)
    return ModeChoice(metric, speeds, modes, prob, tie, none, m, float(resolution))


def sensitivities(design: Design, values: np.ndarray, *, seed: int = 0
                  ) -> list[SobolIndices | None]:
    """Sobol indices of ``values`` (n_bases, n_samples) to the inputs, per base case (None
    unless the design is a Saltelli one)."""
    if design.uncertain.method != "sobol":
        return [None] * len(design.bases)
    d = len(design.paths)
    return [sobol_indices(row, d, seed=seed) for row in values]


def convergence(design: Design, values: np.ndarray, sizes: tuple[int, ...] | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Total indices from the first ``N'`` base samples of the Saltelli design, for
    ``N' = sizes`` (default powers of two from 2 up to N): (sizes, ST (n_sizes, n_bases, d),
    ST_conf likewise). A Sobol sequence's first 2^k points are balanced, so each prefix is a
    design of its own."""
    u = design.uncertain
    d, n = len(design.paths), u.samples
    if sizes is None:
        sizes = tuple(2 ** k for k in range(1, int(np.log2(n)) + 1))
    ST = np.full((len(sizes), len(design.bases), d), np.nan)
    conf = ST.copy()
    for s, n_sub in enumerate(sizes):
        for b, row in enumerate(values):
            blocks = row.reshape(d + 2, n)[:, :n_sub].ravel()
            r = sobol_indices(blocks, d)
            ST[s, b], conf[s, b] = r.ST, r.ST_conf
    return np.array(sizes), ST, conf

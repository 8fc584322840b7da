"""Feasible-region searches and deployment-time surfaces for many cases, on any executor.

Each case's search (its feasibility map and minima) is one task, or, with ``groups``, the cases
that share a batch key are dealt into that many tasks whose searches run together, their rounds
of runs merged into shared batches (:mod:`orchestrator.app.shared_batches`: the same results,
in far fewer and larger batches). With ``grid`` > 1, when a search finishes, the case's surface
over a regular (T1, T2) grid scaled to its minimum torque is submitted as another task, so
both kinds share the workers.
"""

from __future__ import annotations

import sys
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np

from ..io.hdf5 import write_summary
from ..io.spec import CaseSpec
from .batch import batch_key
from .execution import completed, interruptible
from .mintorque import MinTorqueResult, search_task, write_result
from .shared_batches import groups_of, search_together_task
from .surfaces import surface_task, write_surface


@dataclass
class CaseStudy:
    spec: CaseSpec
    search: MinTorqueResult | None = None
    surface: tuple | None = None     # (T1, T2, deploy_time) arrays


def surface_grid(T_star: float, n: int) -> list[float]:
    """n torques from 0 to a cap that shows the t_max contour (at least 20 N*m)."""
    top = max(20.0, 2.0 * T_star) if np.isfinite(T_star) else 40.0
    return [float(x) for x in np.linspace(0.0, top, n)]


def run_study(specs: list[CaseSpec], pool: Executor, *, cap: float = 100.0, tol: float = 0.1,
              map_grid: int = 11, topology: float = 5.0, grid: int = 0,
              progress: bool = True, desc: str = "study", groups: int | None = None
              ) -> dict[str, CaseStudy]:
    """Searches (and, with ``grid`` > 1, surfaces) of every case; on an interruption the
    cases finished so far (with ``groups``: the tasks finished so far) are returned through
    the exception's ``partial`` attribute. ``groups``: search the cases of one batch key in
    that many tasks (e.g. the number of workers), default one task per case."""
    from tqdm import tqdm

    out = {s.case_id: CaseStudy(s) for s in specs}
    futs = {}
    for task in _search_tasks(specs, groups):
        jsons = [s.canonical_json() for s in task]
        if groups is None:
            futs[pool.submit(search_task, jsons[0], cap, tol, map_grid, topology)] = \
                ("search", task)
        else:
            futs[pool.submit(search_together_task, jsons, cap, tol, map_grid, topology)] = \
                ("searches", task)
    bar = tqdm(total=len(specs) * (2 if grid > 1 else 1), unit="task", disable=not progress,
               desc=desc, file=sys.stderr)
    pending = dict.fromkeys(futs)
    try:
        with interruptible():
            for done in completed(pending):
                kind, task = futs[done]
                if kind == "surface":
                    out[task[0].case_id].surface = done.result()[1:]
                    bar.update(1)
                    continue
                found = [done.result()] if kind == "search" else done.result()
                for spec, res in zip(task, found):
                    out[spec.case_id].search = res
                    if grid > 1:
                        T = surface_grid(res.T_minmax, grid)
                        f = pool.submit(surface_task, spec.canonical_json(), T, T,
                                        1.5 * spec.time.t_max)
                        futs[f] = ("surface", [spec])
                        pending[f] = None
                    bar.update(1)
    except BaseException as exc:
        for f in pending:
            f.cancel()
        for spec, res in getattr(exc, "finished_searches", ()):  # of an in-process group
            out[spec.case_id].search = res
        exc.partial = out  # type: ignore[attr-defined]
        raise
    finally:
        bar.close()
    return out


def _search_tasks(specs: list[CaseSpec], groups: int | None) -> list[list[CaseSpec]]:
    """The cases of each search task: one each, or each batch key's cases in ``groups``."""
    if groups is None:
        return [[s] for s in specs]
    by_key: dict[str, list[CaseSpec]] = {}
    for s in specs:
        by_key.setdefault(batch_key(s), []).append(s)
    return [[same[k] for k in idx] for same in by_key.values()
            for idx in groups_of(len(same), groups)]


def write_study(f, studies: dict[str, CaseStudy]) -> int:
    """Store every finished search and surface; returns how many searches were written."""
    n = 0
    for st in studies.values():
        if st.search is not None:
            write_result(f, st.spec, st.search)
            n += 1
        if st.surface is not None:
            write_surface(f, st.spec, *st.surface)
    write_summary(f)
    return n

"""Feasible-region searches and deployment-time surfaces for many cases, on any executor.

Each case's search (its feasibility map and minima) is one task; with ``grid`` > 1, when it
finishes, the case's surface over a regular (T1, T2) grid scaled to its minimum torque is
submitted as another task, so both kinds share the workers.
"""

from __future__ import annotations

import sys
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np

from ..io.hdf5 import write_summary
from ..io.spec import CaseSpec
from .execution import completed, interruptible
from .mintorque import MinTorqueResult, search_task, write_result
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
              progress: bool = True, desc: str = "study") -> dict[str, CaseStudy]:
    """Searches (and, with ``grid`` > 1, surfaces) of every case; on an interruption the
    cases finished so far are returned through the exception's ``partial`` attribute."""
    from tqdm import tqdm

    out = {s.case_id: CaseStudy(s) for s in specs}
    futs = {pool.submit(search_task, s.canonical_json(), cap, tol, map_grid, topology):
            ("search", s)
            for s in specs}
    bar = tqdm(total=len(specs) * (2 if grid > 1 else 1), unit="task", disable=not progress,
               desc=desc, file=sys.stderr)
    pending = dict.fromkeys(futs)
    try:
        with interruptible():
            for done in completed(pending):
                kind, spec = futs[done]
                if kind == "search":
                    res = done.result()
                    out[spec.case_id].search = res
                    if grid > 1:
                        T = surface_grid(res.T_minmax, grid)
                        f = pool.submit(surface_task, spec.canonical_json(), T, T,
                                        1.5 * spec.time.t_max)
                        futs[f] = ("surface", spec)
                        pending[f] = None
                else:
                    out[spec.case_id].surface = done.result()[1:]
                bar.update(1)
    except BaseException as exc:
        for f in pending:
            f.cancel()
        exc.partial = out  # type: ignore[attr-defined]
        raise
    finally:
        bar.close()
    return out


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

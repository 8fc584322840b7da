"""``foldwing reproduce``: the paper's whole study with the built-in panel backend.

3 modes x 5 airspeeds: minimum-torque search per case, coarse deployment-time surfaces,
``results.h5``, ``table3.csv``/``table3.md`` beside the paper's Table 3, the figures and an
``index.html``, and the Fluent case folders of the 15 paper cases.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import as_completed
from pathlib import Path

import numpy as np

from ..errors import SpecError
from ..io.hdf5 import atomic_h5, write_summary
from ..io.spec import load_case, load_cases
from .execution import executor
from .mintorque import search_task, write_result
from .report import build_report
from .surfaces import surface_task, write_surface

PAPER_DIR = Path(__file__).resolve().parents[2] / "cases" / "paper"


def paper_dir(override: str | None = None) -> Path:
    d = Path(override) if override else PAPER_DIR
    if not (d / "study.yaml").is_file() or not (d / "reference.yaml").is_file():
        raise SpecError(f"--cases: {d} does not hold study.yaml and reference.yaml (the paper's "
                        "cases of the repository); run from a source checkout or pass --cases")
    return d


def surface_grid(T_star: float, n: int) -> list[float]:
    """n torques from 0 to a cap that shows the t_max contour (at least 20 N*m)."""
    top = max(20.0, 2.0 * T_star) if np.isfinite(T_star) else 40.0
    return [float(x) for x in np.linspace(0.0, top, n)]


def reproduce(out: Path, *, workers: int = 2, scheduler: str | None = None,
              cases_dir: str | None = None, cap: float = 100.0, tol: float = 0.1,
              grid: int = 6, progress: bool = True) -> dict:
    from tqdm import tqdm

    d = paper_dir(cases_dir)
    specs = load_cases(d / "study.yaml")
    single = [load_case(p) for p in sorted(d.glob("*_[0-9]*.yaml"))]
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    searches, surfaces = {}, {}
    with executor(workers, scheduler) as pool:
        futs = {pool.submit(search_task, s.canonical_json(), cap, tol, 4): ("search", s)
                for s in specs}
        bar = tqdm(total=2 * len(specs), unit="task", disable=not progress, desc="reproduce",
                   file=sys.stderr)
        pending = set(futs)
        while pending:
            done = next(as_completed(pending))
            pending.discard(done)
            kind, spec = futs[done]
            if kind == "search":
                res = done.result()
                searches[spec.name] = (spec, res)
                grid_T = surface_grid(res.T_minmax, grid)
                f = pool.submit(surface_task, spec.canonical_json(), grid_T, grid_T,
                                1.5 * spec.time.t_max)
                futs[f] = ("surface", spec)
                pending.add(f)
            else:
                surfaces[spec.name] = (spec, done.result())
            bar.update(1)
        bar.close()
    results = out / "results.h5"
    with atomic_h5(results) as f:
        f.attrs["reference_yaml"] = (d / "reference.yaml").read_text()
        f.attrs["study"] = "Wang et al. 2023, Aerospace 10(1) 26: 3 modes x 5 airspeeds"
        for spec in specs:
            write_result(f, spec, searches[spec.name][1])
            _, (_, T1, T2, td) = surfaces[spec.name]
            write_surface(f, spec, T1, T2, td)
        write_summary(f)
    files = build_report(results, out)
    fluent = _fluent_cases(single, out / "fluent")
    return {"results": results, "files": files, "fluent": fluent,
            "seconds": time.perf_counter() - t0, "searches": searches}


def _fluent_cases(cases, target: Path):
    try:
        from ..io.fluent import generate
    except ImportError:  # the generator is an optional part of this build
        return None
    if target.exists():
        import shutil

        shutil.rmtree(target)
    return generate(cases, target)

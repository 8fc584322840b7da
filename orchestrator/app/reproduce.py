"""``foldwing reproduce``: the paper's whole study with the built-in panel backend.

3 modes x 5 airspeeds: the feasibility map and minimum torques of every case (optionally
regular deployment-time surfaces), ``results.h5``, ``table3.csv``/``table3.md`` beside the
paper's Table 3, the figures and an ``index.html``, and the Fluent case folders of the 15
cases at the torques of their stored runs, named as those runs are (:func:`fluent_specs`).
"""

from __future__ import annotations

import time
from pathlib import Path

from ..errors import SpecError
from ..io.hdf5 import atomic_h5
from ..io.spec import load_cases
from .execution import executor
from .report import build_report
from .study import run_study, write_study
from .surfaces import with_torques

#: The paper's cases in a source checkout (``cases/paper``).
REPO_PAPER_DIR = Path(__file__).resolve().parents[2] / "cases" / "paper"
#: The same files shipped in a wheel as the package data ``orchestrator.paper_cases``.
PAPER_PACKAGE = "orchestrator.paper_cases"


def installed_paper_dir() -> Path | None:
    """The folder of the paper's cases installed with the package, or None (an editable
    install or a source tree maps them to ``cases/paper`` instead)."""
    from importlib.resources import files

    try:  # a namespace package: files() is a MultiplexedPath, its entries are real paths
        study = Path(str(files(PAPER_PACKAGE).joinpath("study.yaml")))
    except (ModuleNotFoundError, TypeError, FileNotFoundError):
        return None
    return study.parent if study.is_file() else None


def default_paper_dir() -> Path:
    """``cases/paper`` of the source checkout when there is one, else the installed copy."""
    if (REPO_PAPER_DIR / "study.yaml").is_file():
        return REPO_PAPER_DIR
    return installed_paper_dir() or REPO_PAPER_DIR


PAPER_DIR = default_paper_dir()


def paper_dir(override: str | None = None) -> Path:
    """The folder with the paper's ``study.yaml`` and ``reference.yaml``: ``override``
    (``--cases``) or the default (:func:`default_paper_dir`)."""
    d = Path(override) if override else default_paper_dir()
    if not (d / "study.yaml").is_file() or not (d / "reference.yaml").is_file():
        raise SpecError(f"--cases: {d} does not hold study.yaml and reference.yaml (the paper's "
                        "cases); pass --cases FOLDER")
    return d


def reproduce(out: Path, *, workers: int = 2, scheduler: str | None = None,
              cases_dir: str | None = None, cap: float = 100.0, tol: float = 0.1,
              grid: int = 0, progress: bool = True) -> dict:
    d = paper_dir(cases_dir)
    specs = load_cases(d / "study.yaml")
    t0 = time.perf_counter()
    results = out / "results.h5"

    def save(studies) -> None:
        out.mkdir(parents=True, exist_ok=True)
        with atomic_h5(results) as f:
            f.attrs["reference_yaml"] = (d / "reference.yaml").read_text()
            f.attrs["study"] = "Wang et al. 2023, Aerospace 10(1) 26: 3 modes x 5 airspeeds"
            write_study(f, studies)

    try:
        with executor(workers, scheduler, specs) as pool:
            studies = run_study(specs, pool, cap=cap, tol=tol, grid=grid, progress=progress,
                                desc="reproduce", groups=None if scheduler else workers)
    except BaseException as exc:  # Ctrl-C or a failure: keep the finished searches
        partial = getattr(exc, "partial", None)
        if partial and any(s.search for s in partial.values()):
            save(partial)
        raise
    save(studies)
    # before the report, which links to it
    fluent = _fluent_cases(fluent_specs(studies), out / "fluent")
    files = build_report(results, out, workers=workers)
    return {"results": results, "files": files, "fluent": fluent,
            "seconds": time.perf_counter() - t0, "studies": studies}


def fluent_specs(studies) -> list:
    """The cases to check in Fluent: each study case at the torque pair of the run stored for
    it (its minimum; the cap when it cannot deploy), under the same name, so that
    ``foldwing ingest`` of the Fluent folders and ``foldwing report FLUENT.h5 --compare
    results.h5`` pair every Fluent run with the built-in run at the same torques."""
    out = []
    for st in studies.values():
        res = st.search
        if res is None or res.best_run is None:
            out.append(st.spec)
        else:
            out.append(with_torques(st.spec, *(res.pair if res.found else (res.cap, res.cap))))
    return out


def _fluent_cases(cases, target: Path):
    try:
        from ..io.fluent import generate
    except ImportError:  # the generator is an optional part of this build
        return None
    if target.exists():
        import shutil

        shutil.rmtree(target)
    return generate(cases, target)

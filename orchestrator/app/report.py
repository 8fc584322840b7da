"""Reports from a results file: Table 3 (CSV and Markdown), figures (PNG), an offline index.html.

Every number and curve is read from the HDF5 file, so a report shows exactly what is stored.
Paper values (``cases/paper/reference.yaml``) appear beside ours when the file carries them
(``reproduce`` stores the reference in the root attribute ``reference_yaml``).

This module assembles the report; Table 3 is made in :mod:`orchestrator.app.report_table3`,
the figures in :mod:`orchestrator.app.report_figures`, the comparison of two files in
:mod:`orchestrator.app.report_compare` and the page in :mod:`orchestrator.app.report_html`.
"""

from __future__ import annotations

from pathlib import Path

from ..io.untrusted import output_file
from ..results import Results
from .report_compare import compare_rows, write_compare
from .report_figures import (
    plot_case,
    plot_feasibility,
    plot_modes_vs_airspeed,
    plot_surface,
    plot_two_modes,
)
from .report_table3 import (  # noqa: F401  (re-exported: cli, reproduce, tests)
    CSV_UNITS,
    MODES,
    TABLE3_COLUMNS,
    csv_header,
    mintorque_rows,
    optimal_modes,
    reference_rows,
    write_table3,
)


def check_all(r: Results) -> int:
    """Check everything a report reads from ``r`` (every case, the arrays of complete cases,
    the mintorque, surfaces and feasibility groups, the uncertainty and design studies, the
    OpenFOAM poses) before anything is written; returns the case count."""
    from .feasibility_io import read_map
    from .uq_report import check_studies

    cases = r.cases()
    for c in cases:
        if c.status == "complete":
            for name in ("t", "theta", "omega", "hinge_moment_aero", "torque_drive"):
                r.array(c.case_id, name)
    r.group("mintorque")
    r.group("surfaces")
    maps = r.group("feasibility")
    for name, _ in r.c.members(maps) if maps is not None else []:
        read_map(maps, name)
    check_studies(r.c, r.f)
    r.openfoam()
    return len(cases)

def build_report(results_path: Path, out: Path, compare: str | Path | None = None, *,
                 workers: int = 1) -> list[Path]:
    """Write every table and figure of ``results_path`` into ``out``; returns the files.
    With ``compare``, also overlay the cases of the same name from a second file.

    ``workers`` > 1 draws the figures in that many local processes (each opens the file
    read-only; a figure is a second or so of matplotlib, and a paper study has 32)."""
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    with Results(results_path) as r:
        crows, cnames = None, None
        if compare is not None:
            with Results(compare) as b:
                crows, cnames = compare_rows(r, b), (r.path.name, b.path.name)
                files += write_compare(r, b, crows, out)
        rows = mintorque_rows(r)
        if rows:
            files += write_table3(rows, out)
        figures = _figure_tasks(r, rows, out)
    files += [f for f in _draw(Path(results_path), figures, workers) if f is not None]
    with Results(results_path) as r:
        extra = _uq_figures(r, out)
        files += [fig[0] for fig in extra]
        files.append(write_index(out, files, r, rows=rows, compare=crows,
                                 compare_names=cnames, extra=extra))
    return files


def _figure_tasks(r: Results, rows: list[dict], out: Path) -> list[tuple[str, tuple]]:
    """The figures of a report as (kind, arguments) of :data:`_FIGURES`, in the page's order."""
    tasks: list[tuple[str, tuple]] = []
    if rows:
        tasks.append(("modes", (rows, out / "modes_vs_airspeed.png")))
    for name in sorted(r.group("feasibility") or []):
        tasks.append(("map", (name, out / f"map_{name}.png")))
    for name in sorted(r.group("surfaces") or []):
        tasks.append(("surface", (name, output_file(out, "surface_", name, ".png"))))
    cases = r.cases(status="complete")
    for c in cases if "uncertainty" not in r.f else ():  # a study: hundreds of samples
        tasks.append(("case", (c.case_id, output_file(out, "case_", c.name, ".png"))))
    by_mode: dict = {}
    for c in cases:
        by_mode.setdefault(c.airspeed, {}).setdefault(c.mode, c.case_id)
    if 40.0 in by_mode and {"synchronous", "nonfixed-first"} <= set(by_mode[40.0]):
        ids = [by_mode[40.0]["synchronous"], by_mode[40.0]["nonfixed-first"]]
        tasks.append(("two_modes", (ids, out / "fig26_modes_40.png",
                                    "Deployment angles at 40 m/s (cf. the paper's Fig. 26)")))
    return tasks


def _draw(results_path: Path, tasks: list[tuple[str, tuple]], workers: int) -> list:
    """The figures' paths (None for a chart with nothing to draw), in the tasks' order."""
    from .execution import completed, executor, interruptible

    if workers <= 1 or len(tasks) < 2:
        return [_figure(results_path, kind, args) for kind, args in tasks]
    drawn: list = [None] * len(tasks)
    with interruptible(), executor(min(workers, len(tasks))) as pool:
        index = {pool.submit(_figure, results_path, kind, args): i
                 for i, (kind, args) in enumerate(tasks)}
        for fut in completed(dict(index)):
            drawn[index[fut]] = fut.result()
    return drawn


def _figure(results_path: Path, kind: str, args: tuple):
    """One figure (in a worker process, or here): opens the results file itself."""
    if kind == "modes":
        return plot_modes_vs_airspeed(*args)
    with Results(results_path) as r:
        return _FIGURES[kind](r, *args)


def _map_figure(r: Results, name: str, path: Path) -> Path:
    """The figure of ``/feasibility/<name>`` (checked by :func:`check_all`); values that still
    cannot be drawn (samples on a line for the contours, say) are refused naming the map."""
    from ..errors import SpecError

    try:
        return plot_feasibility(r, name, path)
    except (ValueError, TypeError, IndexError, RuntimeError) as exc:
        raise SpecError(f"{r.path}: /feasibility/{name[:80]}: cannot be drawn "
                        f"({type(exc).__name__}: {str(exc)[:120]})") from None


def _uq_figures(r: Results, out: Path) -> list[tuple]:
    """The uncertainty and design figures (:mod:`orchestrator.app.uq_report`); a malformed
    group is refused naming it."""
    from ..errors import SpecError
    from .uq_report import uq_figures

    try:
        return uq_figures(r.f, out)
    except (KeyError, ValueError, TypeError, IndexError, AttributeError) as exc:
        raise SpecError(f"{r.path}: /uncertainty or /design: not a study written by foldwing "
                        f"({type(exc).__name__}: {str(exc)[:120]})") from None


def write_index(out: Path, files: list[Path], r: Results, *, rows: list[dict] | None = None,
                compare: list[dict] | None = None, compare_names: tuple[str, str] | None = None,
                extra: list[tuple] = ()) -> Path:
    """A single offline page (``templates/report.html.j2``): provenance, Table 3, notes, every
    figure with its caption and the data files, relative links only."""
    from .report_html import render_index

    rows = mintorque_rows(r) if rows is None else rows
    return render_index(out, files, r, rows=rows, optimal=optimal_modes(rows), compare=compare,
                        compare_names=compare_names, extra=extra)


#: the figures drawn from the results file: kind -> function(results, *arguments) -> path
_FIGURES = {"map": _map_figure, "surface": plot_surface, "case": plot_case,
            "two_modes": plot_two_modes}

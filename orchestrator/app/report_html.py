"""The report's ``index.html``, rendered with the Jinja2 template ``templates/report.html.j2``.

The page is self-contained and works offline: inline CSS, no scripts, relative links only.
Every value is HTML-escaped by the template (autoescape). Table 3 is built from the rows of
:func:`orchestrator.app.report.mintorque_rows`, not from the Markdown file.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..io.safe_yaml import dump_yaml
from ..io.untrusted import replaced_atomically
from .report_summary import _law, answer, status_flag
from .separated_laws import committed_error_tables

#: Table 3 columns: (header, unit, cell function of a row). Units are shown under the header.
_DASH = "\u2013"


def _num(x: float, digits: int = 3) -> str:
    """``x`` to ``digits`` significant figures; a dash for a missing value (None or nan)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return _DASH
    return f"{x:.{digits}g}"


def _pair(a: float, b: float, sep: str = " / ") -> str:
    return _DASH if all(v is None or math.isnan(v) for v in (a, b)) else \
        f"{_num(a)}{sep}{_num(b)}"


TABLE3_HTML_COLUMNS: list[tuple[str, str, object]] = [
    ("mode", "", lambda r: r["mode"]),
    ("V", "m/s", lambda r: f"{r['airspeed']:g}"),
    ("t_d", "s", lambda r: _num(r["deploy_time_s"])),
    ("T1", "N\u00b7m", lambda r: _num(r["T1_Nm"])),
    ("T2", "N\u00b7m", lambda r: _num(r["T2_Nm"])),
    ("T1 margin \u2212/+", "N\u00b7m", lambda r: _pair(r["T1_down_Nm"], r["T1_up_Nm"])),
    ("T2 margin \u2212/+", "N\u00b7m", lambda r: _pair(r["T2_down_Nm"], r["T2_up_Nm"])),
    ("robust T1, T2", "N\u00b7m", lambda r: _pair(r["robust_T1_Nm"], r["robust_T2_Nm"], ", ")),
    ("paper t_d", "s", lambda r: _num(r["paper_deploy_time_s"])),
    ("paper T1", "N\u00b7m", lambda r: _num(r["paper_T1_Nm"])),
    ("paper T2", "N\u00b7m", lambda r: _num(r["paper_T2_Nm"])),
    ("latch rate 1 / 2", "rad/s", lambda r: _pair(*r["latch_omega"])),
    ("latch energy 1 / 2", "J", lambda r: _pair(*r["latch_energy"])),
    ("status", "", status_flag),
]

COMPARE_HTML_COLUMNS: list[tuple[str, str, object]] = [
    ("case", "", lambda r: r["name"]),
    ("mode", "", lambda r: r["mode"]),
    ("V", "m/s", lambda r: f"{r['airspeed']:g}"),
    ("t_d A", "s", lambda r: _num(r["deploy_time_a"])),
    ("t_d B", "s", lambda r: _num(r["deploy_time_b"])),
    ("B \u2212 A", "s", lambda r: _num(r["deploy_time_diff"])),
    ("peak Q1 A / B", "N\u00b7m", lambda r: _pair(r["peak_Q1_a"], r["peak_Q1_b"])),
    ("peak Q2 A / B", "N\u00b7m", lambda r: _pair(r["peak_Q2_a"], r["peak_Q2_b"])),
]

_MAP_HOW = ("Each point of the square is a pair of constant drive torques (T1 about the non-fixed "
            "axis 1, T2 about the fixed axis 2). Green: the wing deploys (both axes latch) by "
            "t_max; grey: it does not; hatched: it fails although a smaller pair deploys (more "
            "torque hurts). Thin lines: deployment-time contours inside the green region; black: "
            "the boundary. The star is the minimum of max(T1, T2); the dashed square below it is "
            "its certificate (every sampled pair inside fails); the diamond is the most robust "
            "pair within 10 % of the minimum (largest smallest margin).")


@dataclass
class Figure:
    """One figure of the report: file name, section, title and caption."""

    src: str
    section: str
    title: str
    caption: str
    anchor: str = ""
    number: int = 0


@dataclass
class Table:
    """A table built from row data: ``headers`` are (label, unit) pairs."""

    headers: list[tuple[str, str]]
    rows: list[list[str]] = field(default_factory=list)


def build_table(columns: list[tuple[str, str, object]], rows: list[dict]) -> Table:
    """A :class:`Table` of ``rows`` with ``columns`` of (header, unit, cell function)."""
    return Table(headers=[(h, u) for h, u, _ in columns],
                 rows=[[str(fn(r)) for _, _, fn in columns] for r in rows])


def git_revision(where: Path | None = None) -> str | None:
    """The short git revision of the source tree holding this package (``+dirty`` when it has
    uncommitted changes), or None outside a git checkout or without git."""
    where = where or Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "-C", str(where), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=5)
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(where), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return rev.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def _rows_by_name(rows: list[dict]) -> dict[str, dict]:
    return {row["name"]: row for row in rows}


def figure_for(path: Path, rows: list[dict], cases: dict[str, object]) -> Figure:
    """The section, title and caption of a report figure, from its file name."""
    name, stem = path.name, path.stem
    by_name = _rows_by_name(rows)
    if stem.startswith("map_"):
        case = stem[4:]
        row = by_name.get(case)
        what = (f"Feasibility map of {row['mode']} at {row['airspeed']:g} m/s: which drive torque "
                f"pairs deploy the wing by t_max. Minimum max(T1, T2) = {_num(row['T_max_Nm'])} "
                f"N\u00b7m at ({_num(row['T1_Nm'])}, {_num(row['T2_Nm'])}) N\u00b7m; status: "
                f"{row['status']}. " if row else f"Feasibility map of {case}. ")
        title = f"{row['mode']}, {row['airspeed']:g} m/s" if row else case
        return Figure(name, "maps", title, what + _MAP_HOW)
    if stem == "modes_vs_airspeed":
        return Figure(name, "modes", "Minimum torque per mode against airspeed",
                      "The smallest max(T1, T2) that deploys the wing within t_max, per mode "
                      "(circles, solid: this model; squares, dotted: the paper's Table 3). The "
                      "lowest curve at an airspeed is the optimal mode there; a missing point "
                      "means no deploying pair (or no paper value).")
    if stem.startswith("fig26"):
        return Figure(name, "modes", "Deployment angles at 40 m/s (cf. the paper's Fig. 26)",
                      "Angle of axis 1 (solid) and axis 2 (dashed) against time for the "
                      "synchronous and nonfixed-first cases at 40 m/s, at their stored torques. "
                      "A curve that flattens at 90 deg has latched; the later latch is the "
                      "deployment time.")
    if stem.startswith("surface_"):
        return Figure(name, "surfaces", f"Deployment-time surface: {stem[8:]}",
                      "Deployment time over a regular grid of constant drive torques (T1, T2), "
                      "as a surface (left) and as filled contours (right). Pairs that do not "
                      "deploy by the end of the run are the hatched 'not deployed' area (no "
                      "time is invented for them); the red line is t = t_max where the data "
                      "cross it. Read the smallest torques that deploy in time on the red line.")
    if stem.startswith("case_"):
        c = cases.get(stem[5:])
        head = (f"{c.name}: {c.mode}, {c.airspeed:g} m/s, outcome {c.outcome}. " if c
                else f"{stem[5:]}. ")
        return Figure(name, "cases", f"Time histories: {stem[5:]}", head +
                      "Angle, angular rate, aerodynamic hinge moment (positive when the air "
                      "assists deployment) and drive torque of axis 1 (non-fixed) and axis 2 "
                      "(fixed) against time.")
    if stem.startswith("compare_"):
        return Figure(name, "compare", f"Comparison: {stem[8:]}",
                      "The same case in file A (solid) and file B (dashed): deployment angles "
                      "(left) and aerodynamic hinge moments (right) against time, per axis.")
    return Figure(name, "other", stem, stem)


#: columns of the OpenFOAM section: (label, unit, cell of one pose)
def openfoam_rows(poses) -> Table:
    """The report's table of ingested OpenFOAM static poses (:meth:`Results.openfoam`): per
    pose the CFD's hinge moments (+- standard error when averaged over time) beside the
    panel model's at the same pose, and the relative difference."""
    rows = []
    for case in poses:
        for k in range(len(case.theta)):
            t1, t2 = np.degrees(case.theta[k])
            row = {"case": case.name, "pose": f"{t1:.4g}, {t2:.4g}",
                   "V": f"{case.airspeed[k]:.4g}", "cls": case.pose_class[k],
                   "solver": case.solver[k], "mesh": f"{case.mesh} ({case.cells})",
                   "status": case.status[k].split(":", 1)[0] + (
                       "" if case.converged[k] else ", not converged")}
            for i in (0, 1):
                cfd, se, panel = case.Q[k, i], case.Q_se[k, i], case.Q_panel[k, i]
                row[f"Q{i + 1}"] = _num(cfd, 4) + (f" +- {se:.2g}" if se > 0 else "")
                row[f"P{i + 1}"] = _num(panel, 4)
                row[f"E{i + 1}"] = (f"{100 * (panel / cfd - 1):+.1f} %"
                                    if np.isfinite(cfd) and abs(cfd) > 1e-6 else "-")
            rows.append(row)
    columns = [("case", "", "case"), ("theta1, theta2", "deg", "pose"), ("V", "m/s", "V"),
               ("class", "", "cls"), ("solver", "", "solver"), ("mesh (cells)", "", "mesh"),
               ("Q1 CFD", "N*m", "Q1"), ("Q1 panel", "N*m", "P1"), ("panel - CFD", "", "E1"),
               ("Q2 CFD", "N*m", "Q2"), ("Q2 panel", "N*m", "P2"), ("panel - CFD", "", "E2"),
               ("status", "", "status")]
    return Table([(label, unit) for label, unit, _ in columns],
                 [[r[key] for _, _, key in columns] for r in rows])


def _link(target: Path, out: Path) -> str:
    return Path(os.path.relpath(target.resolve(), out.resolve())).as_posix()


def render_index(out: Path, files: list[Path], results, *, rows: list[dict],
                 optimal: list[dict], compare: list[dict] | None = None,
                 compare_names: tuple[str, str] | None = None, extra: list[tuple] = ()
                 ) -> Path:
    """Render ``out/index.html`` for the report of the open results file ``results``.

    ``files`` are the files written so far (tables and PNG figures), ``rows`` the Table 3 rows,
    ``optimal`` the optimal mode per airspeed, ``compare`` the comparison rows (if any),
    ``extra`` the study figures as (path, title, caption).
    Returns the path of the page.
    """
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("orchestrator.app", "templates"),
                             autoescape=True, undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True)
    cases = results.cases()
    poses = results.openfoam()
    by_name = {c.name: c for c in cases}
    studies = {p.name: Figure(p.name, "uncertainty", title, caption)
               for p, title, caption in extra}
    figures = [studies.get(f.name) or figure_for(f, rows, by_name) for f in files
               if f.suffix == ".png"]
    # the headline chart (which mode, against airspeed) first; numbered in the order shown
    sections = [("modes", "Modes compared"), ("maps", "Feasibility maps"),
                ("surfaces", "Deployment-time surfaces"), ("cases", "Time histories"),
                ("compare", "Comparison figures"),
                ("uncertainty", "Uncertainty and design studies"), ("other", "Other figures")]
    fig_sections = [(key, title, sorted((f for f in figures if f.section == key),
                                        key=lambda f: f.src != "modes_vs_airspeed.png"))
                    for key, title in sections]
    fig_sections = [s for s in fig_sections if s[2]]
    for i, fig in enumerate(f for _, _, figs in fig_sections for f in figs):
        fig.anchor, fig.number = f"fig{i + 1}", i + 1
    data = [(label, _link(p, out)) for label, p in
            (("results (HDF5)", results.path), ("Table 3 (CSV)", out / "table3.csv"),
             ("Table 3 (Markdown)", out / "table3.md"), ("comparison (CSV)", out / "compare.csv"),
             ("comparison (Markdown)", out / "compare.md"),
             ("Fluent case folders", out / "fluent"))
            if p.exists()]
    fluent_dir = out / "fluent"
    fluent = sorted(d.name for d in fluent_dir.iterdir() if d.is_dir()) \
        if fluent_dir.is_dir() else []
    attrs = results.f.attrs
    # the separated-flow laws' errors, where a case ran the panel model and the data is here
    laws = committed_error_tables() if any(_law(c.spec) for c in cases if c.spec) else None
    page = env.get_template("report.html.j2").render(
        title=f"foldwing report: {results.path.name}",
        version=__version__, date=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        revision=git_revision(), results_name=results.path.name,
        results_version=str(attrs.get("tool_version", "")),
        results_created=str(attrs.get("created", "")), study=str(attrs.get("study", "")),
        specs=[(c.name, c.mode, c.airspeed, dump_yaml(c.spec))
               for c in cases if c.spec],
        table3=build_table(TABLE3_HTML_COLUMNS, rows) if rows else None,
        statuses=[(r["mode"], r["airspeed"], r["status"]) for r in rows],
        tol=rows[0]["tol"] if rows else None, optimal=optimal,
        notes=[(r["mode"], r["airspeed"], r["paper_note"]) for r in rows if r["paper_note"]],
        compare=build_table(COMPARE_HTML_COLUMNS, compare) if compare is not None else None,
        compare_names=compare_names, fig_sections=fig_sections, data=data, fluent=fluent,
        laws=laws, num=_num, openfoam=openfoam_rows(poses) if poses else None,
        answer=answer([c.spec for c in cases],
                      {c.source for c in cases} | ({"openfoam"} if poses else set()),
                      rows, optimal))
    path = out / "index.html"
    with replaced_atomically(path) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return path

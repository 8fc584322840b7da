"""The paper wing in OpenFOAM with the qualified settings (``foldwing validate-aero``).

Static poses along the deployment paths of the three modes at 20 m/s on the coarse mesh
(wall functions at y+ 30-100, edge refinement, a far field of 10 spans:
:mod:`orchestrator.io.openfoam_mesh`), each with the solver of its regime (steady simpleFoam
with residualControl when attached, pimpleFoam averaged over shedding periods when separated:
:mod:`orchestrator.io.openfoam_regime`). Beside them:

* two poses again at 40 m/s, where the hinge moments should scale with V^2 (Reynolds effects
  aside);
* two poses on four more mesh levels, two below the study's coarse mesh and two above (one
  refinement ratio for the whole mesh): the grid convergence index (Roache;
  :mod:`orchestrator.uq.gci`) of C_N and Q1 for each three-level set of :data:`TRIPLETS` --
  the coarse mesh as the finest of xxcoarse / xcoarse / coarse (the uncertainty of the
  numbers in the pose table), then xcoarse / coarse / medium and coarse / medium / fine;
* two poses with the wing as a slab of the planform's thickness (20 % of the chord, square
  edges) instead of the zero-thickness baffle, on the study mesh: what the idealisation of
  both models costs;
* the fixed-first path's in-plane poses, where the load is skin friction, against flat-plate
  friction (laminar Blasius and turbulent power law).

Results: ``poses.csv`` (one row per mesh, airspeed and pose: the CFD's mean and standard
error, the panel model, the wall time) and ``meta.json``. The study is resumable: a pose whose
``status.txt`` says finished is collected, never rerun (``--collect`` only collects).
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import SpecError
from ..io.openfoam import mesh_of, pose_flow
from ..io.openfoam_mesh import REFINEMENT_RATIO
from ..io.openfoam_regime import incidence_deg, pose_class
from ..io.untrusted import read_csv_rows, read_regular_text
from ..uq.gci import effective_ratio, grid_convergence
from .cfd import ingest_poses, manifest_runs, run_folder, status_of

#: (theta1, theta2) [deg] along the modes' paths, and two off-path (staggered) poses
PATH_POSES = {"synchronous": ((30.0, 30.0), (60.0, 60.0), (80.0, 80.0)),
              "nonfixed-first": ((20.0, 0.0), (45.0, 0.0), (70.0, 0.0), (90.0, 0.0),
                                 (90.0, 45.0)),
              "fixed-first": ((0.0, 60.0), (60.0, 90.0)),
              "staggered": ((30.0, 60.0), (60.0, 30.0))}
#: the order the poses run in (a study cut short has the most telling ones): the recommended
#: mode's yawed start and the synchronous yawed pose, the attached and in-plane poses
PRIORITY = ((45.0, 0.0), (30.0, 30.0), (80.0, 80.0), (0.0, 60.0), (60.0, 90.0), (90.0, 0.0),
            (20.0, 0.0), (70.0, 0.0), (60.0, 60.0), (90.0, 45.0), (30.0, 60.0), (60.0, 30.0))
AIRSPEED = 20.0
#: poses also run at 40 m/s (the V^2 check)
SCALING_POSES = ((80.0, 80.0), (45.0, 0.0))
SCALING_AIRSPEED = 40.0
#: poses of the grid convergence index (20 m/s): attached, and the recommended mode's path
CONVERGENCE_POSES = ((80.0, 80.0), (45.0, 0.0))
#: the study's mesh levels: every pose on STUDY_LEVEL, the convergence poses on the others
STUDY_LEVEL = "coarse"
LEVELS = ("coarse", "xcoarse", "xxcoarse", "medium", "fine")
#: three-level sets of one ratio (finest first) for the grid convergence index: the study
#: mesh as the finest of three, and the two sets above it
TRIPLETS = (("coarse", "xcoarse", "xxcoarse"), ("medium", "coarse", "xcoarse"),
            ("fine", "medium", "coarse"))
#: poses run again with the wing as a slab (study mesh, 20 m/s)
SLAB_POSES = ((80.0, 80.0), (45.0, 0.0))
PLATES = ("baffle", "slab")
#: the fixed-first path's in-plane poses (zero incidence): skin friction only
FRICTION_POSES = ((0.0, 60.0), (60.0, 90.0))
MAX_ITERATIONS = 3000
AVERAGE_LAST = 100
TIME_LIMIT_MINUTES = 240.0
COLUMNS = ("mesh", "plate", "cells [-]", "airspeed [m/s]", "path", "theta1 [deg]", "theta2 [deg]",
           "incidence [deg]", "class", "solver", "status", "steps [-]", "window [s]",
           "frequency [Hz]", "Q1 cfd [N*m]", "Q1 se [N*m]", "Q1 panel [N*m]", "Q2 cfd [N*m]",
           "Q2 se [N*m]", "Q2 panel [N*m]", "CN cfd [-]", "CN se [-]", "CN panel [-]",
           "friction [N]", "y+ min [-]", "y+ max [-]", "y+ mean [-]", "wall [s]")
MAX_CSV_BYTES = 4 << 20


def path_of(t1: float, t2: float) -> str:
    return next(k for k, v in PATH_POSES.items() if (t1, t2) in v)


def study_specs(ranks: int):
    """The study's cases: ``paper_coarse`` (every pose at 20 m/s, the scaling poses at
    40 m/s: one case, so one mesh designed at 20 m/s), then ``paper_<level>`` with the
    convergence poses for the other :data:`LEVELS` (cheapest first)."""
    from ..io.spec import load_case
    from .reproduce import default_paper_dir

    base = load_case(default_paper_dir() / "synchronous_40.yaml").replace(airspeed=AIRSPEED)
    common = {"iterations": MAX_ITERATIONS, "average_last": AVERAGE_LAST, "ranks": ranks,
              "time_limit_minutes": TIME_LIMIT_MINUTES}
    order = {pose: i for i, pose in enumerate(PRIORITY)}
    poses = [{"theta1_deg": t1, "theta2_deg": t2} for t1, t2 in sorted(
        (pose for path in PATH_POSES.values() for pose in path),
        key=lambda pose: order.get(pose, len(order)))]
    poses += [{"theta1_deg": t1, "theta2_deg": t2, "airspeed": SCALING_AIRSPEED}
              for t1, t2 in SCALING_POSES]
    specs = [base.replace(name=f"paper_{STUDY_LEVEL}",
                          openfoam={"mesh": STUDY_LEVEL, "poses": poses, **common})]
    conv = [{"theta1_deg": t1, "theta2_deg": t2} for t1, t2 in CONVERGENCE_POSES]
    for level in LEVELS[1:]:
        specs.append(base.replace(name=f"paper_{level}",
                                  openfoam={"mesh": level, "poses": conv, **common}))
    slab = [{"theta1_deg": t1, "theta2_deg": t2} for t1, t2 in SLAB_POSES]
    # transient at every pose: the slab's blunt edges shed even where the plate's flow is
    # attached (simpleFoam at (80, 80) deg stalled at residuals of 1e-3 after 1000 iterations)
    specs.insert(3, base.replace(name=f"paper_{STUDY_LEVEL}_slab", openfoam={
        "mesh": STUDY_LEVEL, "plate": "slab", "regime": "transient", "poses": slab,
        **common}))
    return specs


def _wall_seconds(status: str) -> str:
    m = re.search(r" in ([0-9]+) s( |$)", status)
    return m.group(1) if m else ""


def run_study(out: Path, ranks: int = 2,
              progress: Callable[[int, int, str], None] | None = None,
              run: bool = True) -> Path:
    """Generate (once), run (resumably; ``run=False``: only collect what has finished) and
    tabulate the study into ``out``; returns ``poses.csv``."""
    import h5py

    from .validate_aero import _tree

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SpecError(f"--out {out}: exists and is not a folder (validate-aero writes a "
                        "study folder there)")
    specs = study_specs(ranks)
    cases = out / "cases"
    _tree(specs, cases)
    status = run_folder(cases, progress=progress) if run else [
        f"{r.folder}: {status_of(cases / r.folder) or 'not run'}" for r in manifest_runs(cases)]
    rows = []
    with h5py.File(out / "validation.h5", "w") as f:
        ingest_poses(cases, f)
        for spec in specs:
            rows += _rows(spec, f["openfoam"][spec.name])
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    (out / "poses.csv").write_text(buf.getvalue())
    log = next(iter(sorted(cases.glob("*/pose*/log.*Foam"))), None)
    build = ""
    if log is not None:
        m = re.search(r"^Build\s*:\s*(.+)$", read_regular_text(log, 1 << 26), re.M)
        build = m.group(1).strip() if m else ""
    meta = {"openfoam_build": build, "turbulence_model": "k-omega SST, wall functions",
            "ranks": ranks, "refinement_ratio": REFINEMENT_RATIO,
            "cells": {s.name: mesh_of(s).cells for s in specs},
            "first_cell_m": {s.name: mesh_of(s).first_cell for s in specs},
            "status": status}
    (out / "meta.json").write_text(json.dumps(meta, indent=1) + "\n")
    return out / "poses.csv"


def _rows(spec, g) -> list[dict[str, str]]:
    p = spec.wing.planform
    area = p.span * p.root_chord
    rows = []
    for k, pose in enumerate(spec.openfoam.poses):
        flow = pose_flow(spec, pose.theta1_deg, pose.theta2_deg, pose.airspeed)
        q_area = 0.5 * spec.air.density * flow.airspeed ** 2 * area
        st = g["status"].asstr()[k]
        finished = st.startswith("finished")
        Q, Qse, Qp = g["Q"][k], g["Q_se"][k], g["Q_panel"][k]
        F, Fse = g["F_w"][k], g["F_se"][k]
        u = flow.U_w / np.linalg.norm(flow.U_w)
        # the in-plane force along the air: skin friction on a plate at zero incidence
        friction = float(F @ u) if incidence_deg(flow.U_w) < 1e-6 else math.nan

        def num(x, fmt=".4g", finished=finished):
            return f"{x:{fmt}}" if finished and math.isfinite(x) else ""

        rows.append({
            "mesh": spec.openfoam.mesh, "plate": spec.openfoam.plate,
            "cells [-]": str(mesh_of(spec).cells),
            "airspeed [m/s]": f"{flow.airspeed:g}",
            "path": path_of(pose.theta1_deg, pose.theta2_deg),
            "theta1 [deg]": f"{pose.theta1_deg:g}", "theta2 [deg]": f"{pose.theta2_deg:g}",
            "incidence [deg]": f"{incidence_deg(flow.U_w):.1f}",
            "class": pose_class(flow.U_w, p.span / p.root_chord),
            "solver": g["solver"].asstr()[k],
            "status": ("not converged" if finished and not g["converged"][k]
                       else st.split(":")[0] or "not run"),
            "steps [-]": str(int(g["iterations"][k])),
            "window [s]": (f"{g['window'][k][0]:.4g}-{g['window'][k][1]:.4g}"
                           if finished and g["solver"].asstr()[k] == "pimpleFoam" else ""),
            "frequency [Hz]": num(float(g["frequency"][k])),
            "Q1 cfd [N*m]": num(float(Q[0])), "Q1 se [N*m]": num(float(Qse[0]), ".2g"),
            "Q1 panel [N*m]": f"{Qp[0]:.4g}", "Q2 cfd [N*m]": num(float(Q[1])),
            "Q2 se [N*m]": num(float(Qse[1]), ".2g"), "Q2 panel [N*m]": f"{Qp[1]:.4g}",
            "CN cfd [-]": num(abs(float(F[1])) / q_area),
            "CN se [-]": num(float(Fse[1]) / q_area, ".2g"),
            "CN panel [-]": f"{abs(g['F_panel_w'][k][1]) / q_area:.4g}",
            "friction [N]": num(friction),
            **{f"y+ {what} [-]": num(float(v), ".3g")
               for what, v in zip(("min", "max", "mean"), g["y_plus"][k])},
            "wall [s]": _wall_seconds(st)})
    return rows


def read_rows(csv_path: Path) -> list[dict[str, str]]:
    """The rows of a study ``poses.csv`` (header and text columns checked)."""
    rows = read_csv_rows(Path(csv_path), MAX_CSV_BYTES)
    if not rows or tuple(rows[0]) != COLUMNS:
        raise SpecError(f"{csv_path}: not a validate-aero poses.csv (columns differ)")
    for line, r in enumerate(rows, start=2):
        for c, allowed in (("mesh", LEVELS), ("plate", PLATES)):
            if r[c] not in allowed:
                raise SpecError(f"{csv_path} line {line}: {c} must be one of "
                                f"{', '.join(allowed)}, got {str(r[c])[:40]!r}")
        for c in COLUMNS:
            if c in ("mesh", "plate", "path", "class", "solver", "status", "window [s]"):
                continue
            try:
                float(r[c]) if r[c] else None
            except ValueError:
                raise SpecError(f"{csv_path} line {line}: {c} must be a number, got "
                                f"{str(r[c])[:40]!r}") from None
    return rows


def friction_estimate(spec, flow) -> tuple[float, float]:
    """(laminar, turbulent) skin-friction drag [N] of both sides of the plate in the in-plane
    air ``flow``: Blasius C_F = 1.328 / sqrt(Re_L) and the power law 0.074 Re_L^-0.2 (White,
    Viscous Fluid Flow, eqs. 4-58 and 6-78), on the mean streamwise run L = c b / w, w the
    plate's width across the air."""
    p = spec.wing.planform
    u = flow.U_w / np.linalg.norm(flow.U_w)
    width = p.root_chord * abs(u[2]) + p.span * abs(u[0])
    run = p.root_chord * p.span / width
    nu = spec.air.viscosity / spec.air.density
    re = flow.airspeed * run / nu
    q2s = 0.5 * spec.air.density * flow.airspeed ** 2 * 2.0 * p.root_chord * p.span
    return q2s * 1.328 / math.sqrt(re), q2s * 0.074 * re ** -0.2


def study_table(csv_path: Path) -> str:
    """Markdown tables of a study ``poses.csv``: panel vs CFD per pose (coarse), the V^2
    check, the grid convergence index, the baffle against the slab, the friction check."""
    every = read_rows(csv_path)
    rows = [r for r in every if r["plate"] == "baffle"]
    # finished runs with loads (a finished run whose loads are not finite has blank cells)
    done = [r for r in rows if r["status"] == "finished" and r["CN cfd [-]"]
            and r["Q1 cfd [N*m]"]]
    study = study_specs(1)[0]
    tables = (_pose_table(rows), _scaling_table(done), _gci_table(done),
              _slab_table(every, study), _friction_table(done, study))
    return "\n\n".join("\n".join(table) for table in tables) + "\n"


def _pose_table(rows: list[dict]) -> list[str]:
    """Panel against CFD at every pose of the study level."""
    out = ["| path | theta1, theta2 [deg] | incidence [deg] | class | V [m/s] | solver | "
           "Q1 CFD +- se / panel [N*m] | Q2 CFD +- se / panel [N*m] | C_N CFD / panel | "
           "y+ min-max (mean) | wall [s] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["mesh"] != STUDY_LEVEL:
            continue
        se1 = f" +- {r['Q1 se [N*m]']}" if r["Q1 se [N*m]"] else ""
        se2 = f" +- {r['Q2 se [N*m]']}" if r["Q2 se [N*m]"] else ""
        yp = (f"{r['y+ min [-]']}-{r['y+ max [-]']} ({r['y+ mean [-]']})"
              if r["y+ mean [-]"] else "-")
        out.append(f"| {r['path']} | {r['theta1 [deg]']}, {r['theta2 [deg]']} | "
                   f"{r['incidence [deg]']} | {r['class']} | {r['airspeed [m/s]']} | "
                   f"{r['solver']} | "
                   f"{r['Q1 cfd [N*m]'] or '-'}{se1} / {r['Q1 panel [N*m]']} | "
                   f"{r['Q2 cfd [N*m]'] or '-'}{se2} / {r['Q2 panel [N*m]']} | "
                   f"{r['CN cfd [-]'] or '-'} / {r['CN panel [-]']} | {yp} | "
                   f"{r['wall [s]'] or r['status']} |")
    return out


def _scaling_table(done: list[dict]) -> list[str]:
    """The V^2 scaling check: the loads at 40 against 20 m/s."""
    out = ["| pose [deg] | Q1 at 40 / 20 m/s (V^2: 4) | C_N at 40 / 20 m/s (1) |",
            "|---|---|---|"]
    for t1, t2 in SCALING_POSES:
        sel = {r["airspeed [m/s]"]: r for r in done if r["mesh"] == STUDY_LEVEL
               and (float(r["theta1 [deg]"]), float(r["theta2 [deg]"])) == (t1, t2)}
        if {"20", "40"} <= set(sel) and float(sel["20"]["Q1 cfd [N*m]"]) != 0 \
                and float(sel["20"]["CN cfd [-]"]) != 0:
            q = float(sel["40"]["Q1 cfd [N*m]"]) / float(sel["20"]["Q1 cfd [N*m]"])
            c = float(sel["40"]["CN cfd [-]"]) / float(sel["20"]["CN cfd [-]"])
            out.append(f"| {t1:g}, {t2:g} | {q:.3f} | {c:.3f} |")
        else:
            out.append(f"| {t1:g}, {t2:g} | not run | not run |")
    return out


def _gci_table(done: list[dict]) -> list[str]:
    """The grid convergence index of C_N and Q1 at the mesh-study poses."""
    out = ["| pose [deg] | quantity | levels (finest first) | values | cells | order | "
            "extrapolated | GCI of the finest |", "|---|---|---|---|---|---|---|---|"]
    for t1, t2 in CONVERGENCE_POSES:
        sel = {r["mesh"]: r for r in done if r["airspeed [m/s]"] == "20"
               and (float(r["theta1 [deg]"]), float(r["theta2 [deg]"])) == (t1, t2)}
        for levels in TRIPLETS:
            for quantity in ("CN cfd [-]", "Q1 cfd [N*m]"):
                vals = " / ".join(sel[lv][quantity] if lv in sel else "-" for lv in levels)
                cells = " / ".join(sel[lv]["cells [-]"] if lv in sel else "-" for lv in levels)
                note = "| - | - | needs all three levels |"
                if all(lv in sel for lv in levels):
                    f = [float(sel[lv][quantity]) for lv in levels]
                    n = [float(sel[lv]["cells [-]"]) for lv in levels]
                    g = grid_convergence(f[0], f[1], f[2], effective_ratio(n[0], n[1]),
                                         effective_ratio(n[1], n[2]))
                    note = (f"| {g.p:.2f} | {g.extrapolated:.4g} | {100 * g.gci_fine:.1f} % |"
                            if g.kind == "monotone" else f"| - | - | {g.kind} |")
                out.append(f"| {t1:g}, {t2:g} | {quantity.split(' ')[0]} | "
                           f"{' / '.join(levels)} | {vals} | {cells} {note}")
    return out


def _slab_table(every: list[dict], study) -> list[str]:
    """The zero-thickness baffle against the slab of the planform's thickness."""
    t_c = study.wing.planform.thickness / study.wing.planform.root_chord
    out = [f"| pose [deg] | quantity | baffle | slab (t/c {t_c:.2g}) | slab / baffle |",
           "|---|---|---|---|---|"]
    for t1, t2 in SLAB_POSES:
        sel = {r["plate"]: r for r in every if r["mesh"] == STUDY_LEVEL
               and r["airspeed [m/s]"] == "20" and r["status"] == "finished"
               and (float(r["theta1 [deg]"]), float(r["theta2 [deg]"])) == (t1, t2)}
        for quantity in ("CN cfd [-]", "Q1 cfd [N*m]", "Q2 cfd [N*m]"):
            vals = [sel[pl][quantity] if pl in sel and sel[pl][quantity] else ""
                    for pl in PLATES]
            ratio = (f"{float(vals[1]) / float(vals[0]):.3f}"
                     if all(vals) and float(vals[0]) != 0 else "-")
            out.append(f"| {t1:g}, {t2:g} | {quantity.split(' ')[0]} | {vals[0] or 'not run'} "
                       f"| {vals[1] or 'not run'} | {ratio} |")
    return out


def _friction_table(done: list[dict], study) -> list[str]:
    """In-plane poses: the CFD friction force against flat-plate estimates."""
    out = ["| pose [deg] | friction CFD [N] | laminar (Blasius) [N] | turbulent [N] | "
            "CFD / laminar | CFD / turbulent |", "|---|---|---|---|---|---|"]
    for t1, t2 in FRICTION_POSES:
        r = next((r for r in done if r["mesh"] == STUDY_LEVEL and r["airspeed [m/s]"] == "20"
                  and (float(r["theta1 [deg]"]), float(r["theta2 [deg]"])) == (t1, t2)), None)
        flow = pose_flow(study, t1, t2, AIRSPEED)
        lam, turb = friction_estimate(study, flow)
        if r and r["friction [N]"]:
            f = float(r["friction [N]"])
            out.append(f"| {t1:g}, {t2:g} | {f:.4g} | {lam:.4g} | {turb:.4g} | "
                       f"{f / lam:.3f} | {f / turb:.3f} |")
        else:
            out.append(f"| {t1:g}, {t2:g} | not run | {lam:.4g} | {turb:.4g} | - | - |")
    return out

"""The panel model against OpenFOAM at static poses of the paper wing (``foldwing validate-aero``).

Poses along the deployment paths of the three modes (the wing held still, the freestream at
the pose's incidence), at 20 and 40 m/s, steady k-omega SST on the coarse mesh; at two of them
(attached, 10 deg, and face-on) also the medium and fine meshes, for a mesh-convergence check
and a Richardson estimate of the fine-mesh error (refinement ratio 1.5). Results: one row per
(mesh, airspeed, pose) in ``poses.csv`` (hinge moments and normal-force coefficients of both
models, the spread of the CFD over its averaging window, wall time) and ``meta.json``
(OpenFOAM build, settings, cell counts). :func:`error_table` renders the README's table from
``poses.csv``.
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
from ..io.openfoam import generate, mesh_of, pose_flow
from ..io.untrusted import read_regular_text
from .cfd import ingest_poses, run_folder

#: (theta1, theta2) [deg] along the paths: synchronous, non-fixed-first, fixed-first
PATH_POSES = {"synchronous": ((30.0, 30.0), (60.0, 60.0), (80.0, 80.0)),
              "nonfixed-first": ((45.0, 0.0), (90.0, 0.0), (90.0, 45.0)),
              "fixed-first": ((0.0, 60.0), (60.0, 90.0))}
AIRSPEEDS = (20.0, 40.0)
#: poses of the mesh-convergence check (40 m/s): attached at ~10 deg, and face-on
CONVERGENCE_POSES = ((80.0, 80.0), (90.0, 0.0))
LEVELS = ("coarse", "medium", "fine")
REFINEMENT = 1.5
ITERATIONS = 300
AVERAGE_LAST = 100
COLUMNS = ("mesh", "cells", "airspeed [m/s]", "path", "theta1 [deg]", "theta2 [deg]",
           "incidence [deg]", "status", "iterations", "Q1 cfd [N*m]", "Q1 spread [N*m]",
           "Q1 panel [N*m]", "Q2 cfd [N*m]", "Q2 spread [N*m]", "Q2 panel [N*m]",
           "CN cfd", "CN panel", "wall [s]")
MAX_CSV_BYTES = 1 << 20


def _study_specs(ranks: int):
    from ..io.spec import load_case
    from .reproduce import default_paper_dir

    base = load_case(default_paper_dir() / "synchronous_40.yaml")
    poses = [{"theta1_deg": t1, "theta2_deg": t2, "airspeed": v}
             for v in AIRSPEEDS for path in PATH_POSES.values() for t1, t2 in path]
    common = {"iterations": ITERATIONS, "average_last": AVERAGE_LAST, "ranks": ranks}
    specs = [base.replace(name="paper_coarse", openfoam={"mesh": "coarse", "poses": poses,
                                                         **common})]
    conv = [{"theta1_deg": t1, "theta2_deg": t2, "airspeed": 40.0}
            for t1, t2 in CONVERGENCE_POSES]
    for level in LEVELS[1:]:
        specs.append(base.replace(name=f"paper_{level}",
                                  openfoam={"mesh": level, "poses": conv, **common}))
    return specs


def _path_of(t1: float, t2: float) -> str:
    return next(k for k, v in PATH_POSES.items() if (t1, t2) in v)


def _incidence(U_w: np.ndarray) -> float:
    return math.degrees(math.asin(min(1.0, abs(U_w[1]) / float(np.linalg.norm(U_w)))))


def _wall_seconds(status: str) -> str:
    m = re.search(r" in ([0-9]+) s$", status)
    return m.group(1) if m else ""


def run_study(out: Path, ranks: int = 1,
              progress: Callable[[int, int, str], None] | None = None) -> Path:
    """Generate (once), run (resumably) and ingest the study into ``out``; returns the CSV."""
    import h5py

    out = Path(out)
    specs = _study_specs(ranks)
    cases = out / "cases"
    if not cases.exists():
        out.mkdir(parents=True, exist_ok=True)
        generate(specs, cases)
    status = run_folder(cases, progress=progress)
    with h5py.File(out / "validation.h5", "w") as f:
        ingest_poses(cases, f)
        rows = []
        for spec in specs:
            g = f["openfoam"][spec.name]
            area = spec.wing.planform.span * spec.wing.planform.root_chord
            for k, pose in enumerate(spec.openfoam.poses):
                flow = pose_flow(spec, pose.theta1_deg, pose.theta2_deg, pose.airspeed)
                q_area = 0.5 * spec.air.density * flow.airspeed ** 2 * area
                st = g["status"].asstr()[k]
                Q, Qs, Qp = g["Q"][k], g["Q_range"][k], g["Q_panel"][k]
                rows.append({
                    "mesh": spec.openfoam.mesh, "cells": str(mesh_of(spec).cells),
                    "airspeed [m/s]": f"{flow.airspeed:g}",
                    "path": _path_of(pose.theta1_deg, pose.theta2_deg),
                    "theta1 [deg]": f"{pose.theta1_deg:g}", "theta2 [deg]": f"{pose.theta2_deg:g}",
                    "incidence [deg]": f"{_incidence(flow.U_w):.1f}",
                    "status": st.split(":")[0], "iterations": str(int(g["iterations"][k])),
                    "Q1 cfd [N*m]": f"{Q[0]:.4g}", "Q1 spread [N*m]": f"{Qs[0]:.3g}",
                    "Q1 panel [N*m]": f"{Qp[0]:.4g}", "Q2 cfd [N*m]": f"{Q[1]:.4g}",
                    "Q2 spread [N*m]": f"{Qs[1]:.3g}", "Q2 panel [N*m]": f"{Qp[1]:.4g}",
                    "CN cfd": f"{abs(g['F_w'][k][1]) / q_area:.4g}",
                    "CN panel": f"{abs(g['F_panel_w'][k][1]) / q_area:.4g}",
                    "wall [s]": _wall_seconds(st)})
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    (out / "poses.csv").write_text(buf.getvalue())
    log = next(iter(sorted(cases.glob("*/pose*/log.simpleFoam"))), None)
    build = ""
    if log is not None:
        m = re.search(r"^Build\s*:\s*(.+)$", read_regular_text(log, 1 << 24), re.M)
        build = m.group(1).strip() if m else ""
    meta = {"openfoam_build": build, "solver": "simpleFoam (steady)",
            "turbulence_model": "k-omega SST", "iterations": ITERATIONS,
            "average_last": AVERAGE_LAST, "ranks": ranks,
            "cells": {s.openfoam.mesh: mesh_of(s).cells for s in specs},
            "refinement_ratio": REFINEMENT, "status": status}
    (out / "meta.json").write_text(json.dumps(meta, indent=1) + "\n")
    return out / "poses.csv"


def read_rows(csv_path: Path) -> list[dict[str, str]]:
    """The rows of a ``poses.csv`` (checked header)."""
    rows = list(csv.DictReader(io.StringIO(read_regular_text(csv_path, MAX_CSV_BYTES))))
    if not rows or tuple(rows[0]) != COLUMNS:
        raise SpecError(f"{csv_path}: not a validate-aero poses.csv (columns differ)")
    return rows


def richardson(fine: float, medium: float, coarse: float, r: float = REFINEMENT
               ) -> tuple[float, float] | None:
    """(observed order p, estimated error of ``fine``, i.e. fine - exact) from three meshes
    refined by ``r``, or None when the differences do not shrink monotonically (no asymptotic
    range)."""
    d1, d2 = medium - coarse, fine - medium
    if d1 == 0 or d2 == 0 or d2 / d1 <= 0 or abs(d2) >= abs(d1):
        return None
    p = math.log(abs(d1 / d2)) / math.log(r)
    return p, -d2 / (r ** p - 1.0)


def error_table(csv_path: Path) -> str:
    """The README's markdown tables from ``poses.csv``: panel vs CFD per pose (coarse mesh),
    then the mesh convergence at the check poses."""
    rows = read_rows(csv_path)
    out = ["| path | theta1, theta2 [deg] | incidence [deg] | V [m/s] | Q1 CFD / panel [N*m] "
           "| Q2 CFD / panel [N*m] | C_N CFD / panel |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["mesh"] != "coarse":
            continue
        out.append(f"| {r['path']} | {r['theta1 [deg]']}, {r['theta2 [deg]']} | "
                   f"{r['incidence [deg]']} | {r['airspeed [m/s]']} | "
                   f"{r['Q1 cfd [N*m]']} ± {r['Q1 spread [N*m]']} / {r['Q1 panel [N*m]']} | "
                   f"{r['Q2 cfd [N*m]']} ± {r['Q2 spread [N*m]']} / {r['Q2 panel [N*m]']} | "
                   f"{r['CN cfd']} / {r['CN panel']} |")
    out += ["", "| pose [deg] | mesh | cells | Q1 CFD [N*m] | C_N CFD | Richardson (Q1) |",
            "|---|---|---|---|---|---|"]
    for t1, t2 in CONVERGENCE_POSES:
        sel = {r["mesh"]: r for r in rows if r["airspeed [m/s]"] == "40"
               and (float(r["theta1 [deg]"]), float(r["theta2 [deg]"])) == (t1, t2)}
        est = None
        if all(level in sel for level in LEVELS):
            q = [float(sel[level]["Q1 cfd [N*m]"]) for level in LEVELS]
            est = richardson(q[2], q[1], q[0])
        for level in LEVELS:
            if level not in sel:
                continue
            r = sel[level]
            note = ""
            if level == "fine":
                note = ("no monotone convergence" if est is None
                        else f"order {est[0]:.2f}, fine-mesh error {est[1]:.3g} N*m")
            out.append(f"| {t1:g}, {t2:g} | {level} | {r['cells']} | {r['Q1 cfd [N*m]']} | "
                       f"{r['CN cfd']} | {note} |")
    return "\n".join(out) + "\n"

"""The panel model's separated-flow laws against flat-plate data and the OpenFOAM poses.

Everything here is computed from committed data: ``validation/plates/*.csv`` (published plate
measurements) and ``validation/openfoam/qualified/poses.csv`` (the qualified OpenFOAM study:
graded meshes, steady or time-averaged URANS by regime; its finished poses). :func:`error_table`
writes the per-pose-class table of the README (``python -m orchestrator.app.separated_laws``).

Coefficients are on the whole dynamic pressure ``0.5 rho V^2`` and the plate area; hinge moments
[N*m] as in ``poses.csv`` (:func:`~orchestrator.io.openfoam.pose_flow`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..physics.aero import PanelModel, Planform
from ..physics.aero.separated import cd90_finite_ar
from ..physics.aero.yawed import SEPARATED_LAWS

ROOT = Path(__file__).resolve().parents[2]
PLATES = ROOT / "validation" / "plates"
POSES = ROOT / "validation" / "openfoam" / "qualified" / "poses.csv"
#: model-error classes of a pose, in table order (:func:`error_class`)
ERROR_CLASSES = ("attached", "stall", "yawed", "face-on", "in-plane")
#: largest true incidence of the attached class [deg] (the CFD's steady regime)
ATTACHED_MAX_DEG = 12.0
#: smallest angle of the in-plane flow off the chord of the yawed class [deg]
YAWED_MIN_DEG = 45.0


def error_class(u_w: np.ndarray) -> str:
    """The model-error class of a pose from its air velocity in the wing frame ``u_w`` (W axes):
    ``in-plane`` (no incidence), ``face-on`` (90 deg), ``attached`` (true incidence <=
    :data:`ATTACHED_MAX_DEG`), ``yawed`` (in-plane flow more than :data:`YAWED_MIN_DEG` off the
    chord), else ``stall``."""
    u = np.asarray(u_w, dtype=float)
    incidence = math.degrees(math.asin(min(1.0, abs(u[1]) / float(np.linalg.norm(u)))))
    if incidence < 0.5:
        return "in-plane"
    if incidence > 89.5:
        return "face-on"
    if incidence <= ATTACHED_MAX_DEG:
        return "attached"
    return "yawed" if math.degrees(math.atan2(abs(u[2]), abs(u[0]))) > YAWED_MIN_DEG else "stall"


#: test air and speed of the plate comparisons (any: the coefficients do not depend on them)
_RHO, _MU, _SPEED = 1.205, 1.8e-5, 20.0
#: incidence of the lift-slope comparison [rad] (the cross-flow term is 2 % of the slope there)
SLOPE_INCIDENCE = math.radians(1.0)


def read_csv(path: Path) -> list[dict[str, str]]:
    """Rows of a CSV file whose leading ``#`` lines are comments (the sources)."""
    with open(path, newline="") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def _plate(aspect_ratio: float, chord: float = 0.25) -> Planform:
    return Planform(span=aspect_ratio * chord, root_chord=chord, tip_chord=chord, thickness=0.0,
                    root_le=(0.0, 0.0, 0.0))


def _cn(model: PanelModel, v_air_w: np.ndarray) -> float:
    loads = model.evaluate(v_air_w, np.zeros(3), _RHO, _MU)
    return abs(float(loads.force_w[1])) / (0.5 * _RHO * float(v_air_w @ v_air_w)
                                           * model.planform.area)


@dataclass(frozen=True)
class Comparison:
    """One reference value and the model's: ``kind`` (what is compared), ``case`` (the row),
    ``reference``, ``model``, ``source``."""

    kind: str
    case: str
    reference: float
    model: float
    source: str

    @property
    def error(self) -> float:
        """Relative error of the model (model / reference - 1)."""
        return self.model / self.reference - 1.0


def face_on_comparisons(law: str) -> list[Comparison]:
    """C_N90 of a rectangular plate face-on, model against every row of ``face_on.csv``
    (the 2-D row against the C_D90 law's own limit)."""
    out = []
    for r in read_csv(PLATES / "face_on.csv"):
        ar = float(r["aspect_ratio [-]"])
        if math.isinf(ar):
            model = cd90_finite_ar(ar)
        else:
            m = PanelModel(_plate(ar), 4, 16, separated=law)
            model = _cn(m, np.array([0.0, -_SPEED, 0.0]))
        out.append(Comparison("CN90", f"AR {r['aspect_ratio [-]']}", float(r["CN90 [-]"]),
                              model, r["source"]))
    return out


def low_ar_comparisons(law: str) -> list[Comparison]:
    """Normal-force slope dC_N/da at 1 deg of a plate of seen aspect ratio A (every row of
    ``low_ar_lift.csv``) against the measured K_p: the plate ``1/A`` wide along the span with the
    flow along it (the wing's nonfixed-first start), and the plate of aspect ratio A in
    chordwise flow."""
    a = SLOPE_INCIDENCE
    out = []
    for r in read_csv(PLATES / "low_ar_lift.csv"):
        ar = float(r["aspect_ratio [-]"])
        kp = float(r["Kp [1/rad]"])
        along = PanelModel(_plate(1.0 / ar), 4, 16, separated=law)
        flow = _SPEED * np.array([0.0, math.sin(a), -math.cos(a)])
        out.append(Comparison("Kp spanwise", f"AR {ar:g} seen (plate {1 / ar:.3g}, flow "
                              "along the span)", kp, _cn(along, flow) / a, r["source"]))
        chord = PanelModel(_plate(ar), 4, 16, separated=law)
        flow = _SPEED * np.array([-math.cos(a), math.sin(a), 0.0])
        out.append(Comparison("Kp chordwise", f"AR {ar:g}", kp, _cn(chord, flow) / a,
                              r["source"]))
    return out


def low_ar_normal_comparisons(law: str) -> list[Comparison]:
    """C_N of a low-aspect-ratio plate in chordwise flow at every row of ``low_ar_normal.csv``
    (incidences past the plate's angle of most lift)."""
    out = []
    for r in read_csv(PLATES / "low_ar_normal.csv"):
        ar, a = float(r["aspect_ratio [-]"]), math.radians(float(r["alpha [deg]"]))
        m = PanelModel(_plate(ar), 4, 16, separated=law)
        flow = _SPEED * np.array([-math.cos(a), math.sin(a), 0.0])
        out.append(Comparison("CN low AR", f"AR {ar:g} at {r['alpha [deg]']} deg",
                              float(r["CN [-]"]), _cn(m, flow), r["source"]))
    return out


def pose_comparisons(law: str, mesh: str = "coarse") -> list[Comparison]:
    """C_N, Q1 and Q2 of the paper's wing at every finished pose of ``poses.csv`` on ``mesh``
    with the wing as a zero-thickness plate, as in the panel model (the slab's rows are the
    thickness check, not compared), model (``backend.separated: law``) against the CFD;
    ``case`` is "class path (t1, t2) V"."""
    from ..cosim.panel_backend import PanelBackend
    from ..io.build import chain_of
    from ..io.openfoam import pose_flow
    from ..io.spec import load_case
    from .reproduce import default_paper_dir

    spec = load_case(default_paper_dir() / "synchronous_40.yaml").replace(
        **{"backend.separated": law})
    model = PanelBackend.from_spec(spec, chain_of(spec)).model
    p = spec.wing.planform
    area = p.span * p.root_chord
    out = []
    for r in read_csv(POSES):
        if r["mesh"] != mesh or r["plate"] != "baffle" or r["status"] != "finished":
            continue
        t1, t2, v = (float(r[k]) for k in ("theta1 [deg]", "theta2 [deg]", "airspeed [m/s]"))
        flow = pose_flow(spec, t1, t2, v)
        loads = model.evaluate(flow.U_w, np.zeros(3), spec.air.density, spec.air.viscosity)
        q1, q2 = flow.hinge_moments(loads.force_w, loads.moment_w)
        case = f"{error_class(flow.U_w)} {r['path']} ({t1:g}, {t2:g}) {v:g} m/s"
        cn = abs(float(loads.force_w[1])) / (0.5 * spec.air.density * v * v * area)
        for kind, ref, val in (("CN", r["CN cfd [-]"], cn), ("Q1", r["Q1 cfd [N*m]"], q1),
                               ("Q2", r["Q2 cfd [N*m]"], q2)):
            out.append(Comparison(kind, case, float(ref), float(val), "openfoam"))
    return out


def _pct(x: float) -> str:
    return f"{100 * x:+.0f} %"


def error_tables(airspeed: float = 20.0) -> list[tuple[list[str], list[list[str]]]]:
    """(header, rows) of two tables: the old (``independence``) and new (``planform``) laws'
    relative errors, first against the plate data (the largest |error| over the rows of each
    kind), then against the CFD at every pose of ``poses.csv`` at ``airspeed`` [m/s], by pose
    class (in-plane poses: Q2 only, their normal force and Q1 vanish)."""
    old, new = SEPARATED_LAWS
    plate_rows = []
    plate = {law: face_on_comparisons(law) + low_ar_comparisons(law) for law in (old, new)}
    plate = {law: rows + low_ar_normal_comparisons(law) for law, rows in plate.items()}
    for kind in ("CN90", "Kp chordwise", "Kp spanwise", "CN low AR"):
        worst = [max((c for c in plate[law] if c.kind == kind), key=lambda c: abs(c.error))
                 for law in (old, new)]
        n = sum(c.kind == kind for c in plate[old])
        plate_rows.append([kind, str(n), f"{worst[0].case} / {worst[1].case}",
                           _pct(worst[0].error), _pct(worst[1].error)])
    poses = {law: [c for c in pose_comparisons(law) if c.case.endswith(f" {airspeed:g} m/s")]
             for law in (old, new)}
    order = {c: i for i, c in enumerate(ERROR_CLASSES)}
    for law in poses:   # by class, then in the study's order
        triples = [poses[law][i:i + 3] for i in range(0, len(poses[law]), 3)]
        triples.sort(key=lambda t: order[t[0].case.split(" ", 1)[0]])
        poses[law] = [c for t in triples for c in t]
    pose_rows = []
    for i in range(0, len(poses[old]), 3):
        cls, path, pose = poses[old][i].case.split(" ", 2)
        cells = [cls, f"{path} {pose.rsplit(' ', 2)[0]}"]
        for j in range(3):
            a, b = poses[old][i + j], poses[new][i + j]
            if cls == "in-plane" and a.kind != "Q2":
                cells += ["0", "-"]
                continue
            cells += [f"{a.reference:.3g}", f"{_pct(a.error)}, {_pct(b.error)}"]
        pose_rows.append(cells)
    return [(["plate data", "rows", "worst row (old / new)", old, new], plate_rows),
            (["pose class", "pose (theta1, theta2)", "CN cfd", "CN old, new", "Q1 cfd [N*m]",
              "Q1 old, new", "Q2 cfd [N*m]", "Q2 old, new"], pose_rows)]


def error_table(airspeed: float = 20.0) -> str:
    """Markdown of :func:`error_tables` (the README's error table)."""
    blocks = []
    for header, rows in error_tables(airspeed):
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def committed_error_tables() -> list[tuple[list[str], list[list[str]]]] | None:
    """:func:`error_tables` from the repository's validation data, or None where the data is
    not there (an installed package without the repository)."""
    if not (POSES.is_file() and PLATES.is_dir()):
        return None
    return error_tables()


if __name__ == "__main__":
    print(error_table())

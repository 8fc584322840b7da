"""OpenFOAM case generation: static poses of the wing from validated case specs.

``generate(cases, out_dir)`` writes, for every case and every pose of its ``openfoam.poses``,
``out_dir/<case name>/<poseNN>/``, a complete OpenFOAM (v1912, ESI) case:

* ``system/``: ``blockMeshDict`` (a box of 18 hex blocks around the plate,
  :mod:`.openfoam_mesh`), ``topoSetDict`` + ``createBafflesDict`` (the plate's faces become the
  walls ``wing_master``/``wing_slave``; with ``openfoam.plate: slab`` the wing is instead the
  wall ``wing``, the faces of a hole the plate's thickness deep in a box of 26 blocks),
  ``controlDict`` (steady simpleFoam and the ``forces`` function object about P1, W axes,
  every iteration), ``fvSchemes``, ``fvSolution``,
  ``decomposeParDict``;
* ``constant/``: ``transportProperties`` (nu from the spec's air), ``turbulenceProperties``;
* ``0.orig/``: U, p (and k, omega, nut with k-omega SST): freestream on every outer face;
* ``Allrun``: meshes once, runs on N ranks, continues from the newest written iteration,
  writes ``status.txt`` (one line: ``finished: ...`` or ``failed: <reason>``).

The mesh is in wing axes W (origin P1, x toward the LE, y thickness, z span): a pose
(theta1, theta2) is set by the freestream direction, ``U_w = R_W(q)^T (-V, 0, 0)``, the air
velocity the panel backend sees at that pose with the wing held still. The fixed plate is not
modelled (an isolated wing; the panel backend neglects the plate's loads too).

Beside the case folders: ``<case>/case.yaml`` (the resolved spec, read back by ingest),
``manifest.csv`` (one row per pose: angles, airspeed, mesh level, cells) and ``submit.sh`` (a
SLURM array over the pose folders). Everything is rendered in memory, then written to a
temporary sibling folder renamed to ``out_dir``: on any error ``out_dir`` is untouched.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .. import __version__
from ..cosim.loop import step_count
from ..errors import SpecError
from .build import chain_of
from .fluent_format import integer, number, safe_version, shown
from .generated import check_cases, check_out_dir, template_environment, write_tree
from .openfoam_mesh import (
    LEVELS,
    WALL_Y_PLUS,
    BlockLayout,
    Segment,
    block_layout,
    first_cell_height,
    wall_y_plus,
)
from .openfoam_motion import Trajectory, motion_table, stowed_rotation, trajectory_of
from .openfoam_regime import RESIDUALS, UnsteadyWindow, regime_of, unsteady_window
from .spec import CaseSpec, OpenFoamSpec

SOLVER = "simpleFoam"
TRANSIENT_SOLVER = "pimpleFoam"
#: freestream turbulence: intensity and eddy-viscosity length as a fraction of the chord
TURBULENCE_INTENSITY = 0.001
MIXING_LENGTH_CHORDS = 0.1
BETA_STAR = 0.09


@dataclass(frozen=True)
class PoseFlow:
    """A static pose in wing axes W: the freestream and the hinge axes.

    ``U_w`` [m/s] air velocity relative to the wing; ``a1_w``, ``a2_w`` unit axes 1 and 2;
    ``r_p1_w`` [m] P1 - P2. Hinge moments from the loads about P1 (``F_w`` [N], ``M_w``
    [N*m]): ``Q1 = M_w . a1_w``, ``Q2 = (M_w + r_p1_w x F_w) . a2_w``.
    """

    theta1: float
    theta2: float
    airspeed: float
    U_w: np.ndarray
    a1_w: np.ndarray
    a2_w: np.ndarray
    r_p1_w: np.ndarray

    def hinge_moments(self, F_w: np.ndarray, M_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q1, Q2) [N*m] from loads about P1 in W axes (arrays of shape (..., 3))."""
        F_w, M_w = np.asarray(F_w, float), np.asarray(M_w, float)
        return M_w @ self.a1_w, (M_w + np.cross(self.r_p1_w, F_w)) @ self.a2_w


def pose_flow(spec: CaseSpec, theta1_deg: float, theta2_deg: float,
              airspeed: float | None = None) -> PoseFlow:
    """The flow and axes of ``spec``'s wing held at (theta1, theta2) [deg] (W axes)."""
    chain = chain_of(spec)
    q = np.radians([theta1_deg, theta2_deg])
    pose = chain.pose(q)
    RT = pose.R_W.T
    v = spec.airspeed if airspeed is None else airspeed
    return PoseFlow(theta1=float(q[0]), theta2=float(q[1]), airspeed=float(v),
                    U_w=RT @ np.array([-v, 0.0, 0.0]), a1_w=RT @ pose.a1_b,
                    a2_w=RT @ chain.a2_b, r_p1_w=RT @ (pose.P1_b - chain.P2_b))


def mesh_of(spec: CaseSpec, level: str | None = None) -> BlockLayout:
    """The block layout of ``spec``'s plate at a mesh level (default: the spec's)."""
    p = spec.wing.planform
    if p.root_chord != p.tip_chord:
        raise SpecError(f"wing.planform: the OpenFOAM generator meshes rectangular plates only "
                        f"(root_chord == tip_chord), got {p.root_chord} and {p.tip_chord} m")
    if p.root_le[1] != 0.0:
        raise SpecError(f"wing.planform.root_le: the OpenFOAM plate lies in the W plane y = 0, "
                        f"got y = {p.root_le[1]} m")
    of = spec.openfoam or OpenFoamSpec()
    x_le, _, z_root = p.root_le
    speed = float(number(design_airspeed(spec), "airspeed"))
    wall = first_cell_height(WALL_Y_PLUS, speed, p.root_chord,
                             spec.air.viscosity / spec.air.density)
    return block_layout(x_le - p.root_chord, x_le, z_root, z_root + p.span,
                        first_cell=wall, power=LEVELS[level or of.mesh],
                        thickness=p.thickness if of.plate == "slab" else 0.0)


def design_airspeed(spec: CaseSpec) -> float:
    """The airspeed [m/s] the wall cells are sized for: the lowest a run of ``spec`` sees
    (its poses', or the case's for a motion); faster runs have a larger y+."""
    of = spec.openfoam or OpenFoamSpec()
    speeds = [p.airspeed or spec.airspeed for p in of.poses]
    if of.motion is not None or not speeds:
        speeds.append(spec.airspeed)
    return min(speeds)


def window_of(spec: CaseSpec, U_w: np.ndarray) -> UnsteadyWindow:
    """The flow-time window of a transient static pose of ``spec`` in air ``U_w`` (its
    ``openfoam`` settings, its plate and mesh: :func:`.openfoam_regime.unsteady_window`)."""
    of = spec.openfoam or OpenFoamSpec()
    p = spec.wing.planform
    return unsteady_window(U_w, p.root_chord, p.span, mesh_of(spec).edge_cell,
                           courant=of.courant, settle_transits=of.settle_transits,
                           average_periods=of.average_periods)


def _grading(seg: Segment, field: str) -> str:
    """blockMesh grading of one block edge: an expansion ratio, or multi-grading sections
    (length, cells, expansion), which blockMesh normalises."""
    if len(seg.sections) == 1:
        return number(seg.sections[0].expansion, field)
    return "(" + " ".join(f"({number(s.length, field)} {integer(s.cells, field, 1)} "
                          f"{number(s.expansion, field)})" for s in seg.sections) + ")"


def _vec(v, field: str) -> list[str]:
    return [number(float(x), f"{field}[{i}]") for i, x in enumerate(v)]


def _fields(U_w: np.ndarray, chord: float, turbulence: str,
            moving: bool = False) -> dict[str, dict]:
    u = "(" + " ".join(_vec(U_w, "U")) + ")"
    fields = {
        "U": {"cls": "volVectorField", "dimensions": "[0 1 -1 0 0 0 0]", "value": u,
              "far": ["type freestreamVelocity;", f"freestreamValue uniform {u};"],
              "wall": ["type movingWallVelocity;", "value uniform (0 0 0);"] if moving
              else ["type noSlip;"]},
        "p": {"cls": "volScalarField", "dimensions": "[0 2 -2 0 0 0 0]", "value": "0",
              "far": ["type freestreamPressure;", "freestreamValue uniform 0;"],
              "wall": ["type zeroGradient;"]},
    }
    if turbulence == "k-omega-sst":
        speed = float(np.linalg.norm(U_w))
        k = 1.5 * (speed * TURBULENCE_INTENSITY) ** 2
        omega = math.sqrt(k) / (BETA_STAR ** 0.25 * MIXING_LENGTH_CHORDS * chord)
        ks, ws = number(k, "k"), number(omega, "omega")
        fields["k"] = {"cls": "volScalarField", "dimensions": "[0 2 -2 0 0 0 0]", "value": ks,
                       "far": ["type inletOutlet;", f"inletValue uniform {ks};",
                               f"value uniform {ks};"],
                       "wall": ["type kqRWallFunction;", f"value uniform {ks};"]}
        fields["omega"] = {"cls": "volScalarField", "dimensions": "[0 0 -1 0 0 0 0]",
                           "value": ws,
                           "far": ["type inletOutlet;", f"inletValue uniform {ws};",
                                   f"value uniform {ws};"],
                           "wall": ["type omegaWallFunction;", f"value uniform {ws};"]}
        fields["nut"] = {"cls": "volScalarField", "dimensions": "[0 2 -1 0 0 0 0]",
                         "value": "0", "far": ["type calculated;", "value uniform 0;"],
                         "wall": ["type nutkWallFunction;", "value uniform 0;"]}
    return fields


class _TimeControl(NamedTuple):
    """A run's time control as the templates write it: its steps, end time, step (or 1 for
    iterations), largest step, write interval, progress line, stowed rotation (motion only)
    and the manifest's step."""

    steps: int
    end_time: str
    delta_t: str
    max_delta_t: str
    write_every: str
    progress_text: str
    stowed: str
    step: str


def _time_control(spec: CaseSpec, of: OpenFoamSpec, U: np.ndarray, kind: str) -> _TimeControl:
    """The time control of a run of ``kind``: the prescribed motion (``moving``), a transient
    pose averaged over its window, or steady iterations."""
    stowed = max_delta_t = ""
    if kind == "moving":
        m = of.motion
        dt = spec.time.dt / m.substeps
        steps = step_count(m.t_end, dt)
        end_time, delta_t = number(steps * dt, "openfoam.motion.t_end"), number(dt, "time.dt")
        write_every = str(min(steps, max(1, int(round(0.05 / dt)))))
        progress_text = f"{steps} time steps of {delta_t} s"
        axis, angle = stowed_rotation(spec)
        stowed = f"(({' '.join(_vec(axis, 'stowed axis'))}) {number(angle, 'stowed angle')})"
        step = delta_t
    elif kind == "transient":
        w = window_of(spec, U)
        steps = w.steps
        end_time, delta_t = number(w.end_time, "end time"), number(w.delta_t, "delta t")
        max_delta_t = number(w.max_delta_t, "max delta t")
        write_every = str(max(1, steps // 10))
        progress_text = (f"{shown(w.end_time, 'end time')} s of flow time (Courant "
                         f"{shown(of.courant, 'courant')}, the first "
                         f"{shown(w.settle, 'settle')} s discarded)")
        step = number(w.end_time / steps, "step")
    else:
        end_time = integer(of.iterations, "openfoam.iterations", 1, 100000)
        delta_t = "1"
        steps = of.iterations
        write_every = str(max(1, min(of.iterations, 100)))
        progress_text = f"{of.iterations} iterations"
        step = "1"
    return _TimeControl(steps, end_time, delta_t, max_delta_t, write_every, progress_text,
                        stowed, step)


def _render_run(env, spec: CaseSpec, version: str, run_name: str, U: np.ndarray, *,
                kind: str, what: str) -> tuple[dict[str, str], int, str]:
    """The files of one OpenFOAM run folder, its step count and manifest step [s]: a static
    pose (``kind`` ``steady`` or ``transient``) or the prescribed motion (``moving``)."""
    of = spec.openfoam or OpenFoamSpec()
    mesh = mesh_of(spec)
    chord = spec.wing.planform.root_chord
    nu = spec.air.viscosity / spec.air.density
    common = {"version": version, "case_name": spec.name, "case_id": spec.case_id,
              "pose_name": run_name}
    far = mesh.y[2] + 1.0
    transient = kind != "steady"
    tc = _time_control(spec, of, U, kind)
    context = dict(
        common,
        mesh=mesh,
        mesh_level=of.mesh,
        cells=str(mesh.cells),
        vertices=[_vec(v, "mesh.vertex") for v in mesh.vertices()],
        blocks=[(list(map(str, h)), list(map(str, n)),
                 [_grading(g, "mesh.grading") for g in gr]) for h, n, gr in mesh.blocks()],
        plate_x=_vec(mesh.x[1:3], "plate.x"),
        plate_z=_vec(mesh.z[1:3], "plate.z"),
        slab_faces=[list(map(str, f)) for f in mesh.slab_faces()],
        slab_y=_vec(mesh.y[1:3], "slab.y") if mesh.slab else [],
        plate_min=_vec(mesh.plate_min, "plate"),
        plate_max=_vec(mesh.plate_max, "plate"),
        upper_min=_vec((mesh.x[0] - 1.0, mesh.y[1], mesh.z[0] - 1.0), "box"),
        upper_max=_vec((mesh.x[3] + 1.0, far, mesh.z[3] + 1.0), "box"),
        transient=transient,
        moving=kind == "moving",
        solver=TRANSIENT_SOLVER if transient else SOLVER,
        end_time=tc.end_time,
        delta_t=tc.delta_t,
        max_delta_t=tc.max_delta_t,
        courant=number(of.courant, "openfoam.courant"),
        write_interval=tc.write_every,
        outer_correctors="3",
        residuals={k: number(v, "residual") for k, v in RESIDUALS.items()
                   if of.turbulence_model != "laminar" or k in ("p", "U")},
        progress_text=tc.progress_text,
        density=number(spec.air.density, "air.density"),
        viscosity=number(spec.air.viscosity, "air.viscosity"),
        nu=number(nu, "air.viscosity / air.density"),
        turbulence=of.turbulence_model,
        ranks=integer(of.ranks, "openfoam.ranks", 1, 4096),
        stowed_rotation=tc.stowed,
    )
    files: dict[str, str] = {}
    baffle = [] if mesh.slab else [("system", "topoSetDict"), ("system", "createBafflesDict")]
    names = [("system", "blockMeshDict"), *baffle, ("system", "controlDict"),
             ("system", "fvSchemes"), ("system", "fvSolution"),
             ("system", "decomposeParDict"), ("constant", "transportProperties"),
             ("constant", "turbulenceProperties")]
    if kind == "moving":
        names.append(("constant", "dynamicMeshDict"))
    for sub, name in names:
        files[f"{sub}/{name}"] = env.get_template(f"openfoam/{name}.j2").render(
            **context, foam_class="dictionary", foam_object=name)
    for name, field in _fields(U, chord, of.turbulence_model, kind == "moving").items():
        files[f"0.orig/{name}"] = env.get_template("openfoam/field.j2").render(
            **common, foam_class=field["cls"], foam_object=name, field=field)
    files["Allrun"] = env.get_template("openfoam/Allrun.j2").render(
        **context, plate_faces=str(mesh.plate_faces), what=what,
        airspeed=shown(float(np.linalg.norm(U)), "airspeed"),
        limit_seconds=integer(int(math.ceil(of.time_limit_minutes * 60)),
                              "openfoam.time_limit_minutes * 60", 1, 10080 * 60),
        limit_minutes=number(of.time_limit_minutes, "openfoam.time_limit_minutes"))
    return files, tc.steps, tc.step


def _row(spec: CaseSpec, run_name: str, pose, airspeed: float, steps: int, step: str,
         solver: str, version: str) -> dict[str, str]:
    of = spec.openfoam or OpenFoamSpec()
    mesh = mesh_of(spec)
    chord = spec.wing.planform.root_chord
    nu = spec.air.viscosity / spec.air.density
    return {"case_name": spec.name, "case_id": spec.case_id, "pose": run_name,
            "theta1 [deg]": "" if pose is None else number(pose.theta1_deg, "pose.theta1_deg"),
            "theta2 [deg]": "" if pose is None else number(pose.theta2_deg, "pose.theta2_deg"),
            "airspeed [m/s]": number(airspeed, "pose.airspeed"),
            "mesh": of.mesh, "cells [-]": str(mesh.cells),
            "refinement [-]": number(mesh.ratio, "mesh ratio"),
            "first cell [m]": number(mesh.first_cell, "mesh first cell"),
            "edge cell [m]": number(mesh.edge_cell, "mesh edge cell"),
            "y+ min [-]": number(round(wall_y_plus(mesh, airspeed, chord, nu), 2), "y+"),
            "y+ max [-]": number(round(wall_y_plus(mesh, airspeed, chord, nu, 0.1 * chord),
                                       2), "y+"),
            "solver": solver,
            "iterations [-]": str(steps), "step [s]": step,
            "average_last [-]": "" if pose is None or solver != SOLVER
            else str(of.average_last),
            "turbulence_model": of.turbulence_model,
            "folder": f"{spec.name}/{run_name}", "tool_version": version}


def _render_case(env, spec: CaseSpec, version: str) -> tuple[dict[str, str], list[dict]]:
    """Every run folder of one case: its poses, and its prescribed motion when set."""
    of = spec.openfoam or OpenFoamSpec()
    files: dict[str, str] = {}
    rows = []
    for k, pose in enumerate(of.poses):
        flow = pose_flow(spec, pose.theta1_deg, pose.theta2_deg, pose.airspeed)
        name = f"pose{k:02d}"
        what = (f"static pose theta1 {number(pose.theta1_deg, 'pose.theta1_deg')} deg, "
                f"theta2 {number(pose.theta2_deg, 'pose.theta2_deg')} deg")
        kind = regime_of(of.regime, flow.U_w)
        run_files, steps, step = _render_run(env, spec, version, name, flow.U_w, kind=kind,
                                             what=what)
        files.update({f"{name}/{f}": t for f, t in run_files.items()})
        rows.append(_row(spec, name, pose, flow.airspeed, steps, step,
                         SOLVER if kind == "steady" else TRANSIENT_SOLVER, version))
    if of.motion is not None:
        run_files, steps = motion_run_files(spec, trajectory_of(spec), env, version)
        step = number(spec.time.dt / of.motion.substeps, "time.dt")
        files.update({f"motion/{f}": t for f, t in run_files.items()})
        rows.append(_row(spec, "motion", None, spec.airspeed, steps, step, TRANSIENT_SOLVER,
                         version))
    return files, rows


def motion_run_files(spec: CaseSpec, traj: Trajectory, env=None,
                     version: str | None = None, what: str | None = None
                     ) -> tuple[dict[str, str], int]:
    """The files of a moving-mesh pimpleFoam run folder of ``spec`` (``openfoam.motion`` set:
    its ``t_end`` and ``substeps``) whose mesh follows ``traj`` (``constant/6DoF.dat``), as
    relative path -> text, and its number of time steps. The prescribed-motion folder of
    :func:`generate` and the coupled backend's case (:mod:`.openfoam_coupled`) are both this."""
    env = env or template_environment()
    version = version or safe_version(__version__)
    m = spec.openfoam.motion
    what = what or (f"prescribed motion ({m.kind}) to t = "
                    f"{number(m.t_end, 'openfoam.motion.t_end')} s")
    run_files, steps, _ = _render_run(env, spec, version, "motion",
                                      np.array([-spec.airspeed, 0.0, 0.0]), kind="moving",
                                      what=what)
    run_files["constant/6DoF.dat"] = motion_table(traj)
    return run_files, steps


def generate(cases: list[CaseSpec], out_dir: Path) -> Path:
    """Write the OpenFOAM case folders of ``cases`` (every pose) into ``out_dir``.

    Returns the manifest path. Raises :class:`SpecError` (nothing written) on any invalid
    name, number or setting; ``out_dir`` must not exist or be an empty folder.
    """
    cases = check_cases(cases)
    version = safe_version(__version__)
    out = Path(out_dir)
    check_out_dir(out)
    env = template_environment()
    tree: dict[str, str] = {}
    rows = []
    for c in cases:
        tree[f"{c.name}/case.yaml"] = (f"# Resolved case spec of {c.name}: foldwing-cosim "
                                       f"{version}\n# case_id: {c.case_id}\n" + c.to_yaml())
        files, case_rows = _render_case(env, c, version)
        tree.update({f"{c.name}/{rel}": text for rel, text in files.items()})
        rows += case_rows
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=["task [-]", *rows[0]], lineterminator="\n")
    writer.writeheader()
    for i, r in enumerate(rows):
        writer.writerow({"task [-]": str(i), **r})
    ranks = max((c.openfoam or OpenFoamSpec()).ranks for c in cases)
    hours = max((c.openfoam or OpenFoamSpec()).time_limit_minutes for c in cases) / 60.0
    batch_id = hashlib.sha256("\n".join(r["case_id"] + r["pose"] for r in rows)
                              .encode()).hexdigest()[:16]
    submit = env.get_template("openfoam/submit.sh.j2").render(
        version=version, n_runs=len(rows), batch_id=batch_id, last_task=len(rows) - 1,
        ranks=str(ranks), hours=str(max(1, math.ceil(hours))),
        folders=[r["folder"] for r in rows])
    tree.update({"manifest.csv": buf.getvalue(), "submit.sh": submit})
    write_tree(out, tree, [rel for rel in tree if rel.endswith("/Allrun")] + ["submit.sh"])
    return out / "manifest.csv"

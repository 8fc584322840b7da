"""Case specs: YAML -> validated pydantic model (unknown keys rejected, all numbers finite).

Units in a spec: SI, except angles in degrees (fields ending ``_deg``) and inertia in the unit
stated next to it (``kg*m^2`` or ``kg*mm^2``, the paper's). :mod:`orchestrator.io.build`
converts once to the SI objects the physics uses.

A spec file holds one case, optionally a ``sweep`` (dotted field paths -> value lists, expanded
as a cartesian product) and a ``base`` (a YAML file in the same folder whose content the file
overrides key by key). See README "Spec reference".

Validation is strict: a number is a YAML number (not ``true``, not the string ``"40"``), an
integer field takes an integer, and every physical field has a plausibility bound that the
error message states (a UAV wing is not 1e308 kg). A sweep is checked as a whole before any
case is: its size (``max_cases``), its derived case names (sanitized, hashed when needed,
unique), then every swept value once, and only then each case, so a refused sweep of 100,000
cases is refused in milliseconds.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import math
import re
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from ..errors import SpecError
from .backend_registry import BACKENDS, spec_union
from .backend_specs import (  # noqa: F401  (re-exported: part of orchestrator.io.spec)
    MAX_PANEL_BYTES,
    PANEL_BYTES_PER_PAIR,
    AnalyticBackendSpec,
    ExternalBackendSpec,
    PanelBackendSpec,
    VacuumBackendSpec,
)
from .safe_yaml import load_yaml_file
from .spec_base import (  # noqa: F401  (re-exported: part of orchestrator.io.spec)
    NAME_PATTERN,
    Coord,
    Dir3,
    InertiaEntry,
    Length,
    Mass,
    Moment,
    Name,
    NonNegative,
    Positive,
    Row3,
    Seconds,
    Vec3,
    _Strict,
)

log = logging.getLogger(__name__)
SCHEMA_VERSION = 1
DEFAULT_MAX_CASES = 10_000
MAX_CASES = 100_000
MAX_SHOWN = 80                       # characters of a value shown in a message

PAPER_R0 = ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (1.0, 0.0, 0.0))
MAX_INERTIA_SI = 1e4                 # kg*m^2: a UAV wing or plate
# Words of the Fluent TUI: at a prompt they act as commands, so they never name a zone.
TUI_WORDS = frozenset({"q", "quit", "exit", "yes", "no", "y", "n", "ok", "cancel", "help",
                       "default", "file", "define", "solve", "mesh", "report", "display",
                       "surface", "parallel", "plot", "views", "server", "adapt", "results",
                       "setup", "solution", "preferences", "close-fluent", "exit-fluent"})


class Inertia(_Strict):
    """Centroidal inertia tensor of a body in its own axes. ``xy, xz, yz`` are the off-diagonal
    tensor entries (J_xy = -integral of x y dm), or give the whole symmetric ``matrix``."""

    unit: Literal["kg*m^2", "kg*mm^2"] = "kg*m^2"
    frame: Literal["wing", "plate"] | None = None   # None: the owning body's own axes
    xx: InertiaEntry | None = None
    yy: InertiaEntry | None = None
    zz: InertiaEntry | None = None
    xy: InertiaEntry = 0.0
    xz: InertiaEntry = 0.0
    yz: InertiaEntry = 0.0
    matrix: tuple[tuple[InertiaEntry, InertiaEntry, InertiaEntry],
                  tuple[InertiaEntry, InertiaEntry, InertiaEntry],
                  tuple[InertiaEntry, InertiaEntry, InertiaEntry]] | None = None

    @model_validator(mode="after")
    def _physical(self) -> Inertia:
        if self.matrix is not None:
            if any(v is not None for v in (self.xx, self.yy, self.zz)):
                raise ValueError("give either matrix or xx/yy/zz components, not both")
            J = np.array(self.matrix)
            if not np.allclose(J, J.T, rtol=1e-9, atol=1e-12 * np.abs(J).max()):
                raise ValueError("matrix must be symmetric, got "
                                 f"{J.tolist()}")
        elif any(v is None for v in (self.xx, self.yy, self.zz)):
            raise ValueError("xx, yy and zz are required (or give matrix)")
        per_si = 1e6 if self.unit == "kg*mm^2" else 1.0
        biggest = float(np.abs(self.tensor_in_unit()).max())
        if biggest > MAX_INERTIA_SI * per_si:
            raise ValueError(f"entries must be <= {MAX_INERTIA_SI * per_si:g} {self.unit} in "
                             f"magnitude (a UAV wing or plate), got {biggest:.4g}")
        lam = np.linalg.eigvalsh(self.tensor_in_unit())
        if lam[0] <= 0:
            raise ValueError(f"must be positive definite, got principal moments {lam.tolist()}")
        if lam[0] + lam[1] < lam[2] * (1 - 1e-9):
            raise ValueError("principal moments violate the triangle inequality "
                             f"(I1 + I2 >= I3), got {lam.tolist()}")
        return self

    def tensor_in_unit(self) -> np.ndarray:
        if self.matrix is not None:
            return np.array(self.matrix, dtype=float)
        return np.array([[self.xx, self.xy, self.xz], [self.xy, self.yy, self.yz],
                         [self.xz, self.yz, self.zz]], dtype=float)

    def tensor_si(self) -> np.ndarray:
        """The tensor in kg*m^2."""
        scale = 1e-6 if self.unit == "kg*mm^2" else 1.0
        return self.tensor_in_unit() * scale


class Planform(_Strict):
    """Wing planform in wing CAD axes W (x toward the LE, y thickness, z span toward the tip),
    lengths in m. LE unswept at x = root_le.x; ``root_le`` relative to the axis-1 point P1."""

    span: Length
    root_chord: Length
    tip_chord: Length
    thickness: Annotated[float, Field(gt=0, le=10)]
    root_le: Vec3 = (0.0, 0.0, 0.0)


def _rotation_matrix(m) -> tuple:
    R = np.array(m, dtype=float)
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError("must be a proper rotation matrix (orthonormal, det +1), "
                         f"got {R.tolist()}")
    return m


def _check_frame(inertia: Inertia, body: str) -> Inertia:
    if inertia.frame not in (None, body):
        raise ValueError(f"frame must be '{body}' (the {body}'s own axes), got "
                         f"'{inertia.frame}'")
    return inertia


class Wing(_Strict):
    """The wing: ``cg`` [m] relative to P1 in the joint-1 frame (plate axes at theta1 = 0);
    ``stowed_attitude`` maps wing CAD axes to the joint-1 frame (default: the paper's)."""

    mass: Mass
    inertia: Inertia
    cg: Vec3
    planform: Planform
    stowed_attitude: tuple[Row3, Row3, Row3] = PAPER_R0

    @field_validator("stowed_attitude")
    @classmethod
    def _proper_rotation(cls, v):
        return _rotation_matrix(v)

    @field_validator("inertia")
    @classmethod
    def _wing_axes(cls, v: Inertia) -> Inertia:
        return _check_frame(v, "wing")


class Plate(_Strict):
    """The wing fixed plate: ``cg`` [m] relative to P2 in plate axes; inertia in plate axes."""

    mass: Mass
    inertia: Inertia
    cg: Vec3 = (0.0, 0.0, 0.0)

    @field_validator("inertia")
    @classmethod
    def _plate_axes(cls, v: Inertia) -> Inertia:
        return _check_frame(v, "plate")


class Joint(_Strict):
    """One revolute joint. ``axis``: unit direction (normalised on load); axis 2 in body axes,
    axis 1 in plate axes. ``point``: P2 in body axes (axis 2), or P1 - P2 in plate axes (axis 1)."""

    axis: Dir3
    point: Vec3 = (0.0, 0.0, 0.0)
    stowed_deg: Annotated[float, Field(ge=-360, le=360)] = 0.0
    deployed_deg: Annotated[float, Field(ge=-360, le=360)] = 90.0
    latch: bool = True
    damping: Moment = 0.0
    friction: Moment = 0.0
    friction_speed: Annotated[float, Field(gt=0, le=1e3)] = 0.1

    @field_validator("axis")
    @classmethod
    def _unit(cls, v: Dir3) -> Dir3:
        n = math.hypot(*v)
        if n < 1e-9:
            raise ValueError(f"must be a non-zero direction, got {list(v)}")
        return tuple(x / n for x in v)

    @model_validator(mode="after")
    def _range(self) -> Joint:
        if self.deployed_deg <= self.stowed_deg:
            raise ValueError(f"deployed_deg must be > stowed_deg, got {self.deployed_deg} <= "
                             f"{self.stowed_deg}")
        return self


class Joints(_Strict):
    axis1: Joint = Joint(axis=(0.0, 0.0, 1.0))   # non-fixed axis, plate z
    axis2: Joint = Joint(axis=(0.0, 1.0, 0.0))   # fixed axis, body y


class ConstantDrive(_Strict):
    """Constant torque [N*m] while the axis is driven (the paper's drive)."""

    law: Literal["constant"] = "constant"
    torque: Annotated[float, Field(ge=-1e4, le=1e4)]


class DcMotorDrive(_Strict):
    """DC motor line tau = stall_torque (1 - omega / free_speed): [N*m], [rad/s]."""

    law: Literal["dc_motor"]
    stall_torque: Annotated[float, Field(gt=0, le=1e4)]
    free_speed: Annotated[float, Field(gt=0, le=1e4)]


Drive = Annotated[ConstantDrive | DcMotorDrive, Field(discriminator="law")]


class Drives(_Strict):
    axis1: Drive
    axis2: Drive


class Air(_Strict):
    """Density [kg/m^3] and dynamic viscosity [Pa*s]; defaults: the paper's Table 2."""

    density: Annotated[float, Field(gt=0, le=100)] = 1.205
    viscosity: Annotated[float, Field(gt=0, le=1)] = 2.593e-5


class TimeSpec(_Strict):
    """Coupling step ``dt`` [s], deployment time limit ``t_max`` [s], end of the run ``t_end``
    [s] (default t_max), dynamics sub-steps per coupling step."""

    dt: Annotated[float, Field(gt=0, le=10)] = 0.002
    t_max: Seconds = 1.0
    t_end: Seconds | None = None
    substeps: Annotated[int, Field(ge=1, le=1000)] = 1

    @model_validator(mode="after")
    def _consistent(self) -> TimeSpec:
        if self.dt > self.t_max:
            raise ValueError(f"dt must be <= t_max ({self.t_max}), got {self.dt}")
        if self.end < self.dt:
            raise ValueError(f"t_end must be >= dt ({self.dt}), got {self.end}")
        if self.end / self.dt > 2_000_000:
            raise ValueError(f"t_end / dt must be <= 2e6 steps, got {self.end / self.dt:.3g}")
        if self.end / self.dt * self.substeps > 20_000_000:
            raise ValueError(f"t_end / dt * substeps must be <= 2e7 dynamics steps, got "
                             f"{self.end / self.dt * self.substeps:.3g}")
        return self

    @property
    def end(self) -> float:
        return self.t_max if self.t_end is None else self.t_end


# every registered backend kind (orchestrator.io.backend_registry), told apart by ``kind``
BackendSpec = spec_union()


class CouplingSpec(_Strict):
    scheme: Literal["explicit", "implicit"] = "explicit"
    relaxation: Literal["aitken", "constant"] = "aitken"
    omega: Annotated[float, Field(gt=0, le=1)] = 0.5
    rtol: Annotated[float, Field(gt=0, lt=1)] = 1e-8
    atol: Annotated[float, Field(ge=0, le=1e4)] = 1e-10
    max_iterations: Annotated[int, Field(ge=1, le=1000)] = 50


class FluentSpec(_Strict):
    """Settings of the generated Fluent case (journal, UDF, cluster scripts)."""

    release: Annotated[str, Field(pattern=r"^[0-9]{2,4}(\.[0-9]+)*(R[0-9])?$")] = "2023R2"
    case_file: Annotated[str, Field(
        pattern=r"^[A-Za-z0-9_][A-Za-z0-9_-]{0,63}(\.[A-Za-z0-9]{1,8}){0,2}$")] \
        = "folding_wing.cas.h5"
    wing_zone: Name = "wing"
    plate_zone: Name = "plate"
    inlet_zone: Name = "inlet"
    outlet_zone: Name = "outlet"
    turbulence_model: Literal["k-epsilon", "k-omega-sst", "laminar"] = "k-epsilon"
    iterations_per_step: Annotated[int, Field(ge=1, le=1000)] = 20
    cores: Annotated[int, Field(ge=1, le=100000)] = 32
    licenses: Annotated[int, Field(ge=1, le=100000)] = 1
    throttle: Annotated[int, Field(ge=1, le=10000)] = 4
    partition: Name = "compute"
    time_limit_hours: Annotated[int, Field(ge=1, le=720)] = 24
    autosave_every: Annotated[int, Field(ge=1, le=100000)] = 50
    # For the journal: further stationary no-slip walls of the mesh, the SLURM
    # licence name, and the remeshing length scales [m] and skewness of the mesh.
    wall_zones: Annotated[tuple[Name, ...], Field(max_length=32)] = ()
    license_name: Name = "fluent"
    remesh_length_min: Annotated[float, Field(gt=0, le=100)] = 0.005
    remesh_length_max: Annotated[float, Field(gt=0, le=100)] = 0.5
    remesh_cell_skew_max: Annotated[float, Field(gt=0, lt=1)] = 0.7
    # The cluster launch: nodes of one run (cores = nodes x tasks per node), Fluent's MPI,
    # an optional HPC licence feature and count for SLURM, and how many times a run that hit
    # its wall time is requeued to continue from its newest autosave.
    nodes: Annotated[int, Field(ge=1, le=1000)] = 1
    mpi: Literal["intel", "openmpi"] = "intel"
    hpc_license_name: Name = "anshpc"
    hpc_licenses: Annotated[int, Field(ge=0, le=100000)] = 0
    max_requeue: Annotated[int, Field(ge=0, le=20)] = 2

    @model_validator(mode="after")
    def _fluent_consistent(self) -> FluentSpec:
        if self.cores % self.nodes:
            raise ValueError(f"cores ({self.cores}) must be a multiple of nodes "
                             f"({self.nodes}): every node runs cores / nodes processes")
        if self.remesh_length_min >= self.remesh_length_max:
            raise ValueError(f"remesh_length_min must be < remesh_length_max "
                             f"({self.remesh_length_max}), got {self.remesh_length_min}")
        zones = [self.wing_zone, self.plate_zone, self.inlet_zone, self.outlet_zone,
                 *self.wall_zones]
        tui = [z for z in zones if z.lower() in TUI_WORDS]
        if tui:
            raise ValueError(f"zone name {tui[0]!r} is a Fluent TUI command word; a journal "
                             "would run it: rename the zone")
        dup = sorted({z for z in zones if zones.count(z) > 1})
        if dup:
            raise ValueError(f"zone names must be distinct, got {dup[0]!r} twice")
        return self


class StaticPose(_Strict):
    """One static pose of an OpenFOAM case: joint angles [deg] (the wing held still) and the
    airspeed [m/s] (None: the case's)."""

    theta1_deg: Annotated[float, Field(ge=-360, le=360)]
    theta2_deg: Annotated[float, Field(ge=-360, le=360)]
    airspeed: Annotated[float, Field(gt=0, le=400)] | None = None


class OpenFoamMotion(_Strict):
    """A prescribed-motion OpenFOAM run: the wing moved as a solid body along theta(t) from
    the stowed pose, time-accurate pimpleFoam at ``time.dt / substeps``, to ``t_end`` [s].

    ``kind``: ``cosim`` follows this case's own built-in co-simulation (its spec's backend),
    ``ramp`` a cosine ramp from 0 to ``theta_end_deg`` [deg] over ``duration`` [s], then held.
    """

    kind: Literal["cosim", "ramp"] = "cosim"
    t_end: Annotated[float, Field(gt=0, le=10)] = 0.5
    substeps: Annotated[int, Field(ge=1, le=100)] = 1
    duration: Annotated[float, Field(gt=0, le=10)] = 0.5
    theta_end_deg: tuple[Annotated[float, Field(ge=-360, le=360)],
                         Annotated[float, Field(ge=-360, le=360)]] = (90.0, 90.0)


class OpenFoamSpec(_Strict):
    """Settings of generated OpenFOAM cases (``foldwing generate --solver openfoam``).

    ``mesh``: block-structured box around the plate (a zero-thickness baffle), cells per chord
    tiny 4 (smoke tests only), coarse 8, medium 12, fine 18; ``iterations`` of steady
    simpleFoam, forces averaged over the last ``average_last`` of them; ``ranks`` MPI
    processes; ``time_limit_minutes`` per run (the run is stopped and reported after it);
    ``motion``: also a prescribed-motion run (:class:`OpenFoamMotion`).
    """

    mesh: Literal["tiny", "coarse", "medium", "fine"] = "coarse"
    poses: Annotated[tuple[StaticPose, ...], Field(max_length=64)] = (
        StaticPose(theta1_deg=0.0, theta2_deg=0.0),)
    iterations: Annotated[int, Field(ge=1, le=100000)] = 500
    average_last: Annotated[int, Field(ge=1, le=100000)] = 100
    turbulence_model: Literal["k-omega-sst", "laminar"] = "k-omega-sst"
    ranks: Annotated[int, Field(ge=1, le=4096)] = 2
    time_limit_minutes: Annotated[float, Field(gt=0, le=10080)] = 120.0
    motion: OpenFoamMotion | None = None

    @model_validator(mode="after")
    def _window(self) -> OpenFoamSpec:
        if not self.poses and self.motion is None:
            raise ValueError("needs at least one pose (poses) or a prescribed motion (motion)")
        if self.average_last > self.iterations:
            raise ValueError(f"average_last must be <= iterations ({self.iterations}), got "
                             f"{self.average_last}")
        return self


class CaseSpec(_Strict):
    """One co-simulation case (one mode, one airspeed, one pair of drive laws)."""

    schema_version: Literal[1] = 1
    name: Name
    description: Annotated[str, Field(max_length=2000)] = ""
    mode: Literal["synchronous", "nonfixed-first", "fixed-first"]
    airspeed: Annotated[float, Field(gt=0, le=400)]
    gravity: Annotated[float, Field(ge=0, le=100)] = 9.80665
    air: Air = Air()
    wing: Wing
    plate: Plate
    joints: Joints = Joints()
    drive: Drives
    time: TimeSpec = TimeSpec()
    dynamics: Literal["full", "paper"] = "full"
    backend: BackendSpec = PanelBackendSpec()
    coupling: CouplingSpec = CouplingSpec()
    fluent: FluentSpec = FluentSpec()
    #: OpenFOAM case settings; not part of ``case_id`` while absent
    openfoam: OpenFoamSpec | None = None
    assumptions: dict[Annotated[str, Field(max_length=200)],
                      Annotated[str, Field(max_length=2000)]] = {}

    def data(self) -> dict:
        """The spec as JSON-able data (``openfoam`` left out while absent)."""
        return self.model_dump(mode="json",
                               exclude={"openfoam"} if self.openfoam is None else None)

    def canonical_json(self) -> str:
        return json.dumps(self.data(), sort_keys=True, separators=(",", ":"))

    @property
    def case_id(self) -> str:
        """Deterministic id: hash of the canonical resolved spec and the schema version."""
        h = hashlib.sha256(f"foldwing-schema-{SCHEMA_VERSION}\n".encode())
        h.update(self.canonical_json().encode())
        return h.hexdigest()[:16]

    def with_backend(self, kind: str | None) -> CaseSpec:
        """This case with another backend kind (its defaults); part of the case identity."""
        if kind is None or kind == self.backend.kind:
            return self
        data = self.data()
        data["backend"] = {"kind": kind}
        return CaseSpec.model_validate(data)

    def to_yaml(self) -> str:
        import yaml

        return yaml.safe_dump(self.data(), sort_keys=False)

    def resolved(self) -> dict:
        """The values a run uses, every default explicit: inertia tensors in kg*m^2 (all six
        entries, in the body's own axes), ``time.t_end`` [s], the panel mesh and its face-on
        coefficient ``cd90`` when the spec leaves them to the solver. Lengths, masses, speeds,
        torques and times are SI; angles stay in degrees (the ``*_deg`` fields). Still a
        valid spec of the same case (its ``case_id`` differs where the units were rewritten).
        """
        data = self.data()
        for body in ("wing", "plate"):
            inertia = getattr(self, body).inertia
            J = [[float(f"{x:.12g}") for x in row] for row in inertia.tensor_si()]
            data[body]["inertia"] = {
                "unit": "kg*m^2", "frame": inertia.frame or body,
                "xx": J[0][0], "yy": J[1][1], "zz": J[2][2],
                "xy": J[0][1], "xz": J[0][2], "yz": J[1][2]}
        data["time"]["t_end"] = self.time.end
        b = self.backend
        if b.kind == "panel":
            from ..physics.aero.panel import DEFAULT_N_CHORD, DEFAULT_N_SPAN
            from ..physics.aero.separated import cd90_finite_ar

            p = self.wing.planform
            aspect = p.span ** 2 / (0.5 * p.span * (p.root_chord + p.tip_chord))
            data["backend"].update(n_chord=b.n_chord or DEFAULT_N_CHORD,
                                   n_span=b.n_span or DEFAULT_N_SPAN,
                                   cd90=float(cd90_finite_ar(aspect)) if b.cd90 is None
                                   else b.cd90)
        return data

    def resolved_yaml(self) -> str:
        """:meth:`resolved` as YAML, in the order of the spec reference."""
        import yaml

        return yaml.safe_dump(self.resolved(), sort_keys=False)

    def replace(self, **changes) -> CaseSpec:
        """This case with fields changed by dotted path, validated like a spec file, and
        renamed after the changes (unless ``name`` is among them)::

            spec.replace(airspeed=30.0)                      # synchronous_40 -> ..._40-v30
            spec.replace(**{"drive.axis1.torque": 12.0})     # or drive__axis1__torque=12.0

        A name that carries the old value's label (``paper-synchronous-v40``, as sweeps name
        their cases) gets it replaced (``paper-synchronous-v30``); otherwise the new labels are
        appended, as a sweep would. Raises :class:`SpecError` naming the field and the range
        for a bad value (``airspeed=-30``) or an unknown field.
        """
        if not changes:
            return self
        data = self.data()
        edits = [(key.replace("__", "."), value) for key, value in changes.items()]
        for key, value in edits:
            node = data
            for k in key.split(".")[:-1]:
                if isinstance(node, list) and k.isdigit() and int(k) < len(node):
                    node = node[int(k)]
                else:
                    node = node.get(k) if isinstance(node, dict) else None
                if not isinstance(node, (dict, list)):
                    raise SpecError(f"replace: {key}: no such field")
            if isinstance(node, list) and not (key.rsplit(".", 1)[-1].isdigit()
                                               and int(key.rsplit(".", 1)[-1]) < len(node)):
                raise SpecError(f"replace: {key}: no such field (index 0-{len(node) - 1})")
            data = _set_path(data, key, value)
        if "name" not in dict(edits):
            data["name"] = _renamed(self, edits)
        return validate_case(data, f"{self.name} (replace)")


# ---------------------------------------------------------------------------------------------
# Loading: base merge, sweep expansion, error messages
# ---------------------------------------------------------------------------------------------
_TAGS = {"constant", "dc_motor", *BACKENDS}   # union tags, left out of a field path
_FILE_KEYS = {"base", "sweep"}


def _fmt_value(v) -> str:
    """A value for a message, cut to :data:`MAX_SHOWN` characters."""
    if isinstance(v, str):
        text = repr(v[:MAX_SHOWN + 1])
    elif isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        text = str(int(v))
    elif isinstance(v, (list, dict)):
        try:
            text = json.dumps(v)[:MAX_SHOWN + 1]
        except (TypeError, ValueError):
            text = type(v).__name__
    elif isinstance(v, bool) or v is None:
        text = json.dumps(v)
    else:
        text = str(v)[:MAX_SHOWN + 1]
    return text if len(text) <= MAX_SHOWN else text[:MAX_SHOWN - 3] + "..."


def _describe(err: dict) -> str:
    t, ctx, got = err["type"], err.get("ctx", {}), err.get("input")
    if t in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op, key = {"greater_than": (">", "gt"), "greater_than_equal": (">=", "ge"),
                   "less_than": ("<", "lt"), "less_than_equal": ("<=", "le")}[t]
        return f"must be {op} {_fmt_value(ctx[key])}, got {_fmt_value(got)}"
    if t == "extra_forbidden":
        return "unknown key"
    if t == "missing":
        return "required field is missing"
    if t == "literal_error":
        return f"must be one of {ctx.get('expected')}, got {_fmt_value(got)}"
    if t == "finite_number":
        return f"must be a finite number, got {_fmt_value(got)}"
    if t in ("float_parsing", "float_type", "int_parsing", "int_type", "int_from_float"):
        kind = "an integer" if t.startswith("int") else "a number"
        return f"must be {kind}, got {_fmt_value(got)}"
    kinds = {"bool_type": "true or false", "string_type": "a string", "tuple_type": "a list",
             "list_type": "a list", "dict_type": "a mapping", "model_type": "a mapping",
             "model_attributes_type": "a mapping"}
    if t in kinds:
        return f"must be {kinds[t]}, got {_fmt_value(got)}"
    if t == "string_pattern_mismatch":
        return f"must match {ctx.get('pattern')}, got {_fmt_value(got)}"
    if t in ("union_tag_invalid", "union_tag_not_found"):
        return f"must have {ctx.get('discriminator')} one of {ctx.get('expected_tags')}, " \
               f"got {_fmt_value(ctx.get('tag'))}"
    msg = err["msg"]
    return msg[len("Value error, "):] if msg.startswith("Value error, ") else msg


def _loc(err: dict) -> str:
    parts = []
    for p in err["loc"]:
        if isinstance(p, str) and p in _TAGS:
            continue
        parts.append(f"[{p}]" if isinstance(p, int) else p)
    return ".".join(parts).replace(".[", "[") or "(top level)"


def format_validation_error(exc: ValidationError, prefix: str = "") -> list[str]:
    """One line per problem: ``<prefix>field.path: must be > 0, got -1.5``."""
    return [f"{prefix}{_loc(e)}: {_describe(e)}" for e in exc.errors()]


def _plain(data, path: str = "", depth: int = 0) -> None:
    """Refuse anything a JSON document could not hold (validation is strict JSON)."""
    if depth > 32:
        raise SpecError(f"{path or '(top level)'}: nested too deeply")
    if isinstance(data, dict):
        for k, v in data.items():
            if not isinstance(k, str):
                raise SpecError(f"{path + '.' if path else ''}{_fmt_value(k)}: a key must be a "
                                "string")
            _plain(v, f"{path}.{k}" if path else k, depth + 1)
    elif isinstance(data, (list, tuple)):
        for i, v in enumerate(data):
            _plain(v, f"{path}[{i}]", depth + 1)
    elif isinstance(data, int) and not isinstance(data, bool) and abs(data) > 10 ** 18:
        raise SpecError(f"{path}: integer {_fmt_value(data)} is too large")
    elif not (data is None or isinstance(data, (str, int, float, bool))):
        raise SpecError(f"{path}: must be plain data, got {type(data).__name__}")


def _as_json(data) -> str:
    return json.dumps(data, allow_nan=True, default=lambda o: o.item()
                      if isinstance(o, np.generic) else str(o))


def validate_case(data: dict, source: str = "spec") -> CaseSpec:
    """Validate one case mapping (strictly: no bool or string as a number); raises SpecError
    listing every problem (one per line)."""
    try:
        _plain(data)
        return CaseSpec.model_validate_json(_as_json(data), strict=True)
    except SpecError as exc:
        raise SpecError(f"{source}: {exc}") from None
    except ValidationError as exc:
        raise SpecError("\n".join(format_validation_error(exc, f"{source}: "))) from None


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read_with_base(path: Path, depth: int = 0) -> dict:
    data = load_yaml_file(path)
    base = data.pop("base", None)
    if base is None:
        return data
    if depth >= 3:
        raise SpecError(f"{path}: base: chain is deeper than 3 files")
    if not isinstance(base, str) or not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,63}\.ya?ml",
                                                     base):
        raise SpecError(f"{path}: base: must be a YAML file name in the same folder "
                        f"([A-Za-z0-9_-].yaml), got {_fmt_value(base)}")
    folder = path.parent.resolve()
    target = (path.parent / base).resolve()
    if target.parent != folder:
        raise SpecError(f"{path}: base: {base} resolves to {str(target)[:MAX_SHOWN]} "
                        "outside the spec's folder (a symlink?); copy the file here")
    merged = _merge(_read_with_base(target, depth + 1), data)
    if "sweep" in merged and "sweep" not in data:
        merged.pop("sweep")  # a base's sweep does not apply to a file that extends it
    return merged


def _set_path(data: dict, dotted: str, value) -> dict:
    """A copy of ``data`` with the field at ``dotted`` set; a numeric segment indexes a list
    (``wing.cg.0``: the x of the CG)."""
    keys = dotted.split(".")
    out = _merge(data, {})
    node = out
    for k, nxt in zip(keys[:-1], keys[1:]):
        child = node[int(k)] if isinstance(node, list) else node.get(k)
        if isinstance(child, dict):
            child = dict(child)
        elif isinstance(child, (list, tuple)) and nxt.isdigit() and int(nxt) < len(child):
            child = list(child)
        else:
            child = {}
        node[int(k) if isinstance(node, list) else k] = child
        node = child
    last = keys[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return out


_SHORT = {"airspeed": "v", "drive.axis1.torque": "T1-", "drive.axis2.torque": "T2-"}
_UNSAFE = re.compile(r"[^A-Za-z0-9_-]")


def _label(dotted: str, value) -> tuple[str, bool]:
    """The name part for one swept value, and whether it is exact (an unsafe character was
    replaced: the name then gets a hash)."""
    if isinstance(value, str):
        text = value
    else:
        if isinstance(value, float):
            text = f"{value:g}".replace("+", "")
        elif isinstance(value, (list, dict)):
            text = _as_json(value)
        else:
            text = str(value)
        text = _SHORT.get(dotted, dotted.split(".")[-1] + "-") \
            + text.replace(".", "p").replace("-", "m")
    safe = _UNSAFE.sub("_", text)
    return safe, safe == text


def case_name(base_name: str, labels: list[tuple[str, bool]], values: tuple) -> str:
    """``<base>-<label>-<label>...``: valid, at most 64 characters; a hash of the values is
    appended when a label was sanitized or the name cut."""
    full = "-".join([base_name] + [t for t, _ in labels])
    if all(exact for _, exact in labels) and len(full) <= 64:
        return full
    digest = hashlib.sha256(_as_json(list(values)).encode()).hexdigest()[:8]
    return f"{full[:55]}-{digest}"


def _old_value(spec: CaseSpec, dotted: str):
    node = spec.model_dump(mode="json")
    for k in dotted.split("."):
        if not isinstance(node, dict) or k not in node:
            return None
        node = node[k]
    return node


def _renamed(spec: CaseSpec, edits: list[tuple[str, object]]) -> str:
    """The name of ``spec`` after ``edits`` (dotted path, value): each old value's label in
    the name replaced by the new one, else the new labels appended (see :func:`case_name`)."""
    name, appended = spec.name, []
    for key, value in edits:
        old = _old_value(spec, key)
        if old == value:
            continue
        old_label, new_label = _label(key, old)[0], _label(key, value)
        pattern = rf"(?<![A-Za-z0-9]){re.escape(old_label)}(?![A-Za-z0-9])"
        if old is not None and new_label[1] and re.search(pattern, name):
            name = re.sub(pattern, new_label[0], name, count=1)
        else:
            appended.append((key, value, new_label))
    if not appended and len(name) <= 64:
        return name
    return case_name(name, [lab for _, _, lab in appended], tuple(v for _, v, _ in appended))


def _sweep_axes(sweep, source: str, max_cases: int) -> list[tuple[str, list]]:
    if not isinstance(sweep, dict) or not sweep:
        raise SpecError(f"{source}: sweep: must be a mapping of field paths to value lists")
    axes = []
    for key, values in sweep.items():
        if not isinstance(key, str) or not re.fullmatch(r"[a-z0-9_]+(\.[a-z0-9_]+){0,7}", key) \
                or key.split(".")[0] in ("name", "sweep", "base", "schema_version"):
            shown = key[:MAX_SHOWN] if isinstance(key, str) else _fmt_value(key)
            raise SpecError(f"{source}: sweep.{shown}: not a sweepable field path")
        if not isinstance(values, list) or not values or len(values) > 10000:
            raise SpecError(f"{source}: sweep.{key}: must be a non-empty list of values "
                            "(at most 10000)")
        axes.append((key, values))
    total = math.prod(len(v) for _, v in axes)
    if total > max_cases:
        raise SpecError(f"{source}: sweep: must expand to <= {max_cases} cases (--max-cases), "
                        f"got {total}")
    for key, values in axes:
        seen: set[str] = set()
        for v in values:
            k = _as_json(v)
            if k in seen:
                raise SpecError(f"{source}: sweep.{key}: lists {_fmt_value(v)} twice")
            seen.add(k)
    return axes


def _sweep_names(base_name, axes: list[tuple[str, list]], source: str) -> list | None:
    """The derived case names of every combination (valid, unique: checked here)."""
    if not isinstance(base_name, str):
        return None  # the name field itself is refused by validation
    labels = [[_label(k, v) for v in values] for k, values in axes]
    names: list[str] = []
    seen: set[str] = set()
    for idx in itertools.product(*(range(len(v)) for _, v in axes)):
        name = case_name(base_name, [labels[a][i] for a, i in enumerate(idx)],
                         tuple(axes[a][1][i] for a, i in enumerate(idx)))
        if name in seen:
            raise SpecError(f"{source}: sweep: case names are not unique ({name} twice); "
                            "shorten the base name")
        seen.add(name)
        names.append(name)
    return names


def _expand(data: dict, axes: list[tuple[str, list]], names: list | None) -> list[dict]:
    cases = []
    for k, values in enumerate(itertools.product(*(v for _, v in axes))):
        case = data
        for (key, _), value in zip(axes, values):
            case = _set_path(case, key, value)
        if names is not None:
            case["name"] = names[k]
        cases.append(case)
    return cases


def expand_sweep(data: dict, source: str, max_cases: int = DEFAULT_MAX_CASES) -> list[dict]:
    """The cartesian product of ``data['sweep']`` as case mappings with derived names (valid
    and unique, checked before any case is built)."""
    sweep = data.pop("sweep", None)
    if sweep is None:
        return [data]
    axes = _sweep_axes(sweep, source, min(max_cases, MAX_CASES))
    return _expand(data, axes, _sweep_names(data.get("name", "case"), axes, source))


def _probe(data: dict, axes: list[tuple[str, list]], source: str, folder: Path) -> None:
    """Every swept value once, with the first value of the other axes: a bad value is refused
    after sum(len(values)) validations, not after the whole product."""
    first = data
    for key, values in axes:
        first = _set_path(first, key, values[0])
    probes = [(first, f"{source} [sweep: first values]")]
    probes += [(_set_path(first, key, v), f"{source} [sweep.{key} = {_fmt_value(v)}]")
               for key, values in axes for v in values[1:]]
    _validate_all([(_resolve_backend_file(case, folder), src) for case, src in probes])


def _validate_all(cases: list[tuple[dict, str]]) -> list[CaseSpec]:
    """Validate (case, source) pairs; raises SpecError with the first five problems."""
    out, errors = [], []
    for case, src in cases:
        try:
            out.append(validate_case(case, src))
        except SpecError as exc:
            errors.append(str(exc))
            if len(errors) >= 5:
                break
    if errors:
        raise SpecError("\n".join(errors))
    return out


def _resolve_backend_file(case: dict, folder: Path) -> dict:
    """A relative ``backend.file`` (surrogate) is relative to the spec's folder: make it
    absolute, so the case runs the same from any working directory or worker process."""
    b = case.get("backend")
    if isinstance(b, dict) and b.get("kind") == "surrogate" and isinstance(b.get("file"), str) \
            and b["file"] and "\x00" not in b["file"]:
        f = Path(b["file"]).expanduser()
        case = {**case, "backend": {**b, "file": str(f if f.is_absolute()
                                                      else (folder / f).absolute())}}
    return case


def load_cases(path: str | Path, max_cases: int = DEFAULT_MAX_CASES) -> list[CaseSpec]:
    """All cases of a spec file (one, or the expansion of its sweep, at most ``max_cases``),
    validated."""
    p = Path(path)
    if not 1 <= max_cases <= MAX_CASES:
        raise SpecError(f"--max-cases: must be in [1, {MAX_CASES}], got {max_cases}")
    data = _read_with_base(p)
    for key, command in (("uncertain", "uncertainty"), ("limits", "design")):
        if key in data:
            raise SpecError(f"{p}: {key}: a study section, not part of a case; run "
                            f"`foldwing {command} {p}`")
    return cases_of(data, p, max_cases)


def read_spec_file(path: str | Path) -> dict:
    """The mapping of a spec file with its ``base`` merged (nothing validated yet)."""
    return _read_with_base(Path(path))


def cases_of(data: dict, p: Path, max_cases: int = DEFAULT_MAX_CASES) -> list[CaseSpec]:
    """All cases of the mapping ``data`` read from the spec file ``p`` (see
    :func:`load_cases`)."""
    sweep = data.pop("sweep", None)
    if sweep is None:
        raw = [data]
    else:  # size, names, each value once: all before any case is validated
        axes = _sweep_axes(sweep, str(p), max_cases)
        names = _sweep_names(data.get("name", "case"), axes, str(p))
        _probe(data, axes, str(p), p.parent)
        raw = _expand(data, axes, names)
    raw = [_resolve_backend_file(c, p.parent) for c in raw]
    log.debug("%s: %d case(s)", p, len(raw))
    return _validate_all([(c, str(p) if len(raw) == 1 else
                           f"{p} [case {_fmt_value(c.get('name', i))}]")
                          for i, c in enumerate(raw)])


def load_case(path: str | Path) -> CaseSpec:
    """The single case of a spec file (a sweep file is refused with a hint)."""
    cases = load_cases(path)
    if len(cases) != 1:
        raise SpecError(f"{path}: holds a sweep of {len(cases)} cases; use `foldwing sweep` "
                        "or a single-case file")
    return cases[0]

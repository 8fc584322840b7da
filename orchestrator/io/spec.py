"""Case specs: YAML -> validated pydantic model (unknown keys rejected, all numbers finite).

Units in a spec: SI, except angles in degrees (fields ending ``_deg``) and inertia in the unit
stated next to it (``kg*m^2`` or ``kg*mm^2``, the paper's). :mod:`orchestrator.io.build`
converts once to the SI objects the physics uses.

A spec file holds one case, optionally a ``sweep`` (dotted field paths -> value lists, expanded
as a cartesian product) and a ``base`` (a YAML file in the same folder whose content the file
overrides key by key). See README "Spec reference".
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..errors import SpecError
from .safe_yaml import load_yaml_file

SCHEMA_VERSION = 1
NAME_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"

Name = Annotated[str, Field(pattern=NAME_PATTERN)]
Vec3 = tuple[float, float, float]
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
PAPER_R0 = ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (1.0, 0.0, 0.0))


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class Inertia(_Strict):
    """Centroidal inertia tensor of a body in its own axes. ``xy, xz, yz`` are the off-diagonal
    tensor entries (J_xy = -integral of x y dm), or give the whole symmetric ``matrix``."""

    unit: Literal["kg*m^2", "kg*mm^2"] = "kg*m^2"
    frame: Literal["wing", "plate"] | None = None   # None: the owning body's own axes
    xx: float | None = None
    yy: float | None = None
    zz: float | None = None
    xy: float = 0.0
    xz: float = 0.0
    yz: float = 0.0
    matrix: tuple[Vec3, Vec3, Vec3] | None = None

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

    span: Positive
    root_chord: Positive
    tip_chord: Positive
    thickness: Positive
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

    mass: Positive
    inertia: Inertia
    cg: Vec3
    planform: Planform
    stowed_attitude: tuple[Vec3, Vec3, Vec3] = PAPER_R0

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

    mass: Positive
    inertia: Inertia
    cg: Vec3 = (0.0, 0.0, 0.0)

    @field_validator("inertia")
    @classmethod
    def _plate_axes(cls, v: Inertia) -> Inertia:
        return _check_frame(v, "plate")


class Joint(_Strict):
    """One revolute joint. ``axis``: unit direction (normalised on load); axis 2 in body axes,
    axis 1 in plate axes. ``point``: P2 in body axes (axis 2), or P1 - P2 in plate axes (axis 1)."""

    axis: Vec3
    point: Vec3 = (0.0, 0.0, 0.0)
    stowed_deg: Annotated[float, Field(ge=-360, le=360)] = 0.0
    deployed_deg: Annotated[float, Field(ge=-360, le=360)] = 90.0
    latch: bool = True
    damping: NonNegative = 0.0
    friction: NonNegative = 0.0
    friction_speed: Positive = 0.1

    @field_validator("axis")
    @classmethod
    def _unit(cls, v: Vec3) -> Vec3:
        n = math.sqrt(sum(x * x for x in v))
        if n < 1e-12:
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

    dt: Positive = 0.002
    t_max: Positive = 1.0
    t_end: Positive | None = None
    substeps: Annotated[int, Field(ge=1, le=1000)] = 1

    @model_validator(mode="after")
    def _consistent(self) -> TimeSpec:
        if self.dt > self.t_max:
            raise ValueError(f"dt must be <= t_max ({self.t_max}), got {self.dt}")
        if self.end < self.dt:
            raise ValueError(f"t_end must be >= dt ({self.dt}), got {self.end}")
        if self.end / self.dt > 2_000_000:
            raise ValueError(f"t_end / dt must be <= 2e6 steps, got {self.end / self.dt:.3g}")
        return self

    @property
    def end(self) -> float:
        return self.t_max if self.t_end is None else self.t_end


class VacuumBackendSpec(_Strict):
    kind: Literal["vacuum"]


class AnalyticBackendSpec(_Strict):
    """Linear spring [N*m/rad] and damper [N*m*s/rad] per hinge about neutral angles [deg]."""

    kind: Literal["analytic"]
    stiffness: tuple[NonNegative, NonNegative] = (0.0, 0.0)
    damping: tuple[NonNegative, NonNegative] = (0.0, 0.0)
    neutral_deg: tuple[float, float] = (0.0, 0.0)


class PanelBackendSpec(_Strict):
    """Built-in quasi-steady panel solver; ``n_chord``/``n_span`` = 0 -> the solver's default
    mesh; ``cd90``: face-on normal-force coefficient (None -> finite-aspect-ratio value);
    ``added_mass``: the wing's added fluid inertia in the dynamics (5 % of its own about axis 1)."""

    kind: Literal["panel"] = "panel"
    n_chord: Annotated[int, Field(ge=0, le=64)] = 0
    n_span: Annotated[int, Field(ge=0, le=256)] = 0
    cd90: Annotated[float, Field(gt=0, le=3)] | None = None
    added_mass: bool = True


class SurrogateBackendSpec(_Strict):
    """Hinge-moment surrogate written by ``foldwing surrogate build`` (package ``surrogate``).
    ``file``: the HDF5 file, a path relative to the spec's folder (made absolute when the spec
    file is loaded) or absolute; checked when the backend is built (exists, schema, wing hash).
    ``out_of_range``: a state outside the sampled range fails the run (``refuse``) or is
    clamped to it and counted (``clamp``). ``added_mass``: as for ``panel``."""

    kind: Literal["surrogate"]
    file: Annotated[str, Field(min_length=1, max_length=4096, pattern=r"^[^\x00]*$")]
    out_of_range: Literal["refuse", "clamp"] = "refuse"
    added_mass: bool = True


BackendSpec = Annotated[VacuumBackendSpec | AnalyticBackendSpec | PanelBackendSpec
                        | SurrogateBackendSpec, Field(discriminator="kind")]


class CouplingSpec(_Strict):
    scheme: Literal["explicit", "implicit"] = "explicit"
    relaxation: Literal["aitken", "constant"] = "aitken"
    omega: Annotated[float, Field(gt=0, le=1)] = 0.5
    rtol: Annotated[float, Field(gt=0, lt=1)] = 1e-8
    atol: NonNegative = 1e-10
    max_iterations: Annotated[int, Field(ge=1, le=1000)] = 50


class FluentSpec(_Strict):
    """Settings of the generated Fluent case (journal, UDF, cluster scripts)."""

    release: Annotated[str, Field(pattern=r"^[0-9]{2,4}(\.[0-9]+)*(R[0-9])?$")] = "2023R2"
    case_file: Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]{1,64}(\.[A-Za-z0-9]{1,8}){0,2}$")] \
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
    # Added for the journal (issue 5): further stationary no-slip walls of the mesh, the SLURM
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
        dup = sorted({z for z in zones if zones.count(z) > 1})
        if dup:
            raise ValueError(f"zone names must be distinct, got {dup[0]!r} twice")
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
    assumptions: dict[Annotated[str, Field(max_length=200)],
                      Annotated[str, Field(max_length=2000)]] = {}

    def canonical_json(self) -> str:
        return json.dumps(self.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))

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
        data = self.model_dump(mode="json")
        data["backend"] = {"kind": kind}
        return CaseSpec.model_validate(data)

    def to_yaml(self) -> str:
        import yaml

        return yaml.safe_dump(self.model_dump(mode="json"), sort_keys=False)


# ---------------------------------------------------------------------------------------------
# Loading: base merge, sweep expansion, error messages
# ---------------------------------------------------------------------------------------------
_TAGS = {"constant", "dc_motor", "vacuum", "analytic", "panel", "surrogate"}
_FILE_KEYS = {"base", "sweep"}


def _fmt_value(v) -> str:
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return json.dumps(v) if isinstance(v, (list, dict)) else str(v)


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


def validate_case(data: dict, source: str = "spec") -> CaseSpec:
    """Validate one case mapping; raises SpecError listing every problem (one per line)."""
    try:
        return CaseSpec.model_validate(data)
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
    if not isinstance(base, str) or not re.fullmatch(r"[A-Za-z0-9_-]{1,64}\.ya?ml", base):
        raise SpecError(f"{path}: base: must be a YAML file name in the same folder "
                        f"([A-Za-z0-9_-].yaml), got {_fmt_value(base)}")
    merged = _merge(_read_with_base(path.parent / base, depth + 1), data)
    if "sweep" in merged and "sweep" not in data:
        merged.pop("sweep")  # a base's sweep does not apply to a file that extends it
    return merged


def _set_path(data: dict, dotted: str, value) -> dict:
    keys = dotted.split(".")
    out = _merge(data, {})
    node = out
    for k in keys[:-1]:
        child = node.get(k)
        node[k] = dict(child) if isinstance(child, dict) else {}
        node = node[k]
    node[keys[-1]] = value
    return out


def _label(dotted: str, value) -> str:
    if isinstance(value, str):
        return value
    text = f"{value:g}" if isinstance(value, float) else str(value)
    short = {"airspeed": "v", "drive.axis1.torque": "T1-", "drive.axis2.torque": "T2-"}.get(
        dotted, dotted.split(".")[-1] + "-")
    return short + text.replace(".", "p").replace("-", "m")


def expand_sweep(data: dict, source: str) -> list[dict]:
    """The cartesian product of ``data['sweep']`` as case mappings with derived names."""
    sweep = data.pop("sweep", None)
    if sweep is None:
        return [data]
    if not isinstance(sweep, dict) or not sweep:
        raise SpecError(f"{source}: sweep: must be a mapping of field paths to value lists")
    axes = []
    for key, values in sweep.items():
        if not isinstance(key, str) or not re.fullmatch(r"[a-z0-9_]+(\.[a-z0-9_]+)*", key) \
                or key.split(".")[0] in ("name", "sweep", "base", "schema_version"):
            raise SpecError(f"{source}: sweep.{key}: not a sweepable field path")
        if not isinstance(values, list) or not values or len(values) > 10000:
            raise SpecError(f"{source}: sweep.{key}: must be a non-empty list of values "
                            "(at most 10000)")
        axes.append((key, values))
    total = math.prod(len(v) for _, v in axes)
    if total > 100000:
        raise SpecError(f"{source}: sweep: must expand to <= 100000 cases, got {total}")
    base_name = data.get("name", "case")
    cases = []
    for combo in itertools.product(*(v for _, v in axes)):
        case = data
        for (key, _), value in zip(axes, combo):
            case = _set_path(case, key, value)
        labels = "-".join(_label(k, v) for (k, _), v in zip(axes, combo))
        case["name"] = f"{base_name}-{labels}"[:64] if isinstance(base_name, str) else base_name
        cases.append(case)
    return cases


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


def load_cases(path: str | Path) -> list[CaseSpec]:
    """All cases of a spec file (one, or the expansion of its sweep), validated."""
    p = Path(path)
    data = _read_with_base(p)
    cases, errors = [], []
    raw = [_resolve_backend_file(c, p.parent) for c in expand_sweep(data, str(p))]
    for i, case in enumerate(raw):
        src = str(p) if len(raw) == 1 else f"{p} [case {case.get('name', i)}]"
        try:
            cases.append(validate_case(case, src))
        except SpecError as exc:
            errors.append(str(exc))
            if len(errors) >= 5:
                break
    if errors:
        raise SpecError("\n".join(errors))
    names = [c.name for c in cases]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise SpecError(f"{p}: sweep: case names are not unique (e.g. {dup}); "
                        "shorten the base name")
    return cases


def load_case(path: str | Path) -> CaseSpec:
    """The single case of a spec file (a sweep file is refused with a hint)."""
    cases = load_cases(path)
    if len(cases) != 1:
        raise SpecError(f"{path}: holds a sweep of {len(cases)} cases; use `foldwing sweep` "
                        "or a single-case file")
    return cases[0]


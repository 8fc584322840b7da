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

This module holds the case itself (:class:`CaseSpec`), validation, base files and sweeps; the
parts of a case live by job in :mod:`.model_specs` (bodies, joints, drives, air, time,
coupling), :mod:`.backend_specs` (the built-in backend kinds; every kind is registered in
:mod:`.backend_registry`), :mod:`.solver_specs` (Fluent, OpenFOAM), the shared vocabulary in
:mod:`.spec_base` and the one-line messages in :mod:`.spec_messages`. Everything is importable
from here as before.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import logging
import math
import re
from pathlib import Path
from typing import Annotated, Literal, NamedTuple

from pydantic import Field, ValidationError, model_validator

from ..cosim.sequences import SEQUENCES
from ..errors import SpecError
from .backend_registry import spec_union
from .backend_specs import (  # noqa: F401  (re-exported: part of orchestrator.io.spec)
    MAX_PANEL_BYTES,
    PANEL_BYTES_PER_PAIR,
    AnalyticBackendSpec,
    ExternalBackendSpec,
    PanelBackendSpec,
    VacuumBackendSpec,
)
from .model_specs import (  # noqa: F401  (re-exported: part of orchestrator.io.spec)
    MAX_INERTIA_SI,
    PAPER_R0,
    Air,
    ConstantDrive,
    CouplingSpec,
    DcMotorDrive,
    Drives,
    Inertia,
    Joint,
    Joints,
    Planform,
    Plate,
    TimeSpec,
    Wing,
)
from .safe_yaml import dump_yaml, load_yaml_file
from .solver_specs import (  # noqa: F401  (re-exported: part of orchestrator.io.spec)
    TUI_WORDS,
    FluentSpec,
    OpenFoamMotion,
    OpenFoamSpec,
    StaticPose,
)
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
from .spec_messages import (  # noqa: F401  (re-exported: part of orchestrator.io.spec)
    MAX_SHOWN,
    _as_json,
    _describe,
    _fmt_value,
    _loc,
    _plain,
    format_validation_error,
)

log = logging.getLogger(__name__)
SCHEMA_VERSION = 1
#: generation of the built-in models, part of every case_id: 2 since ``backend.separated``
#: defaults to ``planform`` (a case's id never names a result of another law, so a rerun into
#: a results file written before recomputes rather than skips)
MODEL_GENERATION = 2
DEFAULT_MAX_CASES = 10_000
MAX_CASES = 100_000
#: the deployment modes (the sequence table) and the case parameters their sequences name
ModeName = Literal[tuple(SEQUENCES)]
MODE_PARAMS = {p.name: p for s in SEQUENCES.values() for p in s.params}


def mode_param(name: str):
    """The type of the spec field of sequence parameter ``name``: a number in the table's open
    range, or absent."""
    p = MODE_PARAMS[name]
    return Annotated[float, Field(gt=p.low, lt=p.high)] | None

# every registered backend kind (orchestrator.io.backend_registry), told apart by ``kind``
BackendSpec = spec_union()


#: fields added after the first release, with the default that keeps the case_id of every case
#: written before them (left out of :meth:`CaseSpec.data` when at it)
LATER_DEFAULTS: tuple[tuple[tuple[str, ...], object], ...] = (
    (("backend", "answer_timeout"), 3600.0),
    (("openfoam", "regime"), "auto"),
    (("openfoam", "courant"), 3.0),
    (("openfoam", "settle_transits"), 10.0),
    (("openfoam", "average_periods"), 10.0),
    (("openfoam", "plate"), "baffle"),
)


class CaseSpec(_Strict):
    """One co-simulation case (one mode, one airspeed, one pair of drive laws)."""

    schema_version: Literal[1] = 1
    name: Name
    description: Annotated[str, Field(max_length=2000)] = ""
    mode: ModeName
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
    #: parameters of the modes' sequences (range: the sequence table); not part of ``case_id``
    #: while absent
    stagger_fraction: mode_param("stagger_fraction") = None
    #: OpenFOAM case settings; not part of ``case_id`` while absent
    openfoam: OpenFoamSpec | None = None
    assumptions: dict[Annotated[str, Field(max_length=200)],
                      Annotated[str, Field(max_length=2000)]] = {}

    @model_validator(mode="after")
    def _mode_params(self) -> CaseSpec:
        """A mode's sequence parameters are given, and no other mode's."""
        wanted = {p.name for p in SEQUENCES[self.mode].params}
        for name, p in MODE_PARAMS.items():
            if (getattr(self, name) is None) != (name in wanted):
                continue
            if name in wanted:
                raise ValueError(f"{name}: required for mode {self.mode}, a number in "
                                 f"({p.low:g}, {p.high:g})")
            users = [s.name for s in SEQUENCES.values() if p in s.params]
            raise ValueError(f"{name}: only for mode {' or '.join(users)}, not {self.mode}")
        return self

    def data(self) -> dict:
        """The spec as JSON-able data (``openfoam``, absent sequence parameters and the
        fields of :data:`LATER_DEFAULTS` at their defaults left out)."""
        absent = {name for name in ("openfoam", *MODE_PARAMS) if getattr(self, name) is None}
        d = self.model_dump(mode="json", exclude=absent or None)
        for path, default in LATER_DEFAULTS:
            *head, last = path
            parent = functools.reduce(lambda node, key: node.get(key, {}), head, d)
            if isinstance(parent, dict) and parent.get(last, object()) == default:
                del parent[last]
        return d

    def canonical_json(self) -> str:
        return json.dumps(self.data(), sort_keys=True, separators=(",", ":"))

    @property
    def case_id(self) -> str:
        """Deterministic id: hash of the canonical resolved spec and the schema version."""
        h = hashlib.sha256(f"foldwing-schema-{SCHEMA_VERSION}\nmodels-{MODEL_GENERATION}\n"
                           .encode())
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
        return dump_yaml(self.data())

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
        resolve = getattr(self.backend, "resolved_fields", None)
        if resolve is not None:   # a backend kind's own defaults (the panel mesh and cd90)
            data["backend"].update(resolve(self.wing.planform))
        return data

    def resolved_yaml(self) -> str:
        """:meth:`resolved` as YAML, in the order of the spec reference."""
        return dump_yaml(self.resolved())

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
_FILE_KEYS = {"base", "sweep"}


def validate_case(data: dict, source: str = "spec", *, plain: bool = False) -> CaseSpec:
    """Validate one case mapping (strictly: no bool or string as a number); raises SpecError
    listing every problem (one per line). ``plain``: the caller has checked already that
    ``data`` is plain JSON-able data (:func:`_plain`)."""
    try:
        if not plain:
            _plain(data)
        return CaseSpec.model_validate_json(_as_json(data), strict=True)
    except SpecError as exc:
        raise SpecError(f"{source}: {exc}") from None
    except ValidationError as exc:
        raise SpecError("\n".join(format_validation_error(exc, f"{source}: ",
                                                           CaseSpec))) from None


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
    if not target.exists():
        raise SpecError(f"{path}: base: {base}: no such file in the spec's folder "
                        f"({str(folder)[:MAX_SHOWN]}); copy the base file there")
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


class _Axis(NamedTuple):
    """One sweep axis: the field ``key`` takes each of ``values``; the fields ``also`` take
    the same value with it (``{values: [...], also: [...]}``: e.g. the tip chord with the
    root chord, so a chord sweep keeps the wing rectangular)."""

    key: str
    values: list
    also: tuple[str, ...] = ()


_SWEEP_PATH = re.compile(r"[a-z0-9_]+(\.[a-z0-9_]+){0,7}")


def _sweep_path(key, where: str, source: str) -> str:
    if not isinstance(key, str) or not _SWEEP_PATH.fullmatch(key) \
            or key.split(".")[0] in ("name", "sweep", "base", "schema_version"):
        shown = key[:MAX_SHOWN] if isinstance(key, str) else _fmt_value(key)
        raise SpecError(f"{source}: {where or 'sweep.' + shown}: not a sweepable field path"
                        + (f" ({shown})" if where else ""))
    return key


def _sweep_axes(sweep, source: str, max_cases: int) -> list[_Axis]:
    if not isinstance(sweep, dict) or not sweep:
        raise SpecError(f"{source}: sweep: must be a mapping of field paths to value lists")
    axes = []
    taken: set[str] = set()
    for key, values in sweep.items():
        key = _sweep_path(key, "", source)
        also: list[str] = []
        if isinstance(values, dict):
            extra = sorted(set(values) - {"values", "also"}, key=str)
            if extra:
                raise SpecError(f"{source}: sweep.{key}.{str(extra[0])[:MAX_SHOWN]}: unknown "
                                "key (a linked axis has values and also)")
            also = values.get("also", [])
            if not isinstance(also, list) or not also or len(also) > 8:
                raise SpecError(f"{source}: sweep.{key}.also: must be a list of 1-8 field "
                                "paths that take the axis's value with it")
            also = [_sweep_path(a, f"sweep.{key}.also", source) for a in also]
            values = values.get("values")
        for path_ in (key, *also):
            if any(path_ == t or path_.startswith(t + ".") or t.startswith(path_ + ".")
                   for t in taken):
                raise SpecError(f"{source}: sweep.{key}: {path_} is swept twice (or inside "
                                "another swept field)")
            taken.add(path_)
        if not isinstance(values, list) or not values or len(values) > 10000:
            raise SpecError(f"{source}: sweep.{key}: must be a non-empty list of values "
                            "(at most 10000)")
        axes.append(_Axis(key, values, tuple(also)))
    total = math.prod(len(a.values) for a in axes)
    if total > max_cases:
        raise SpecError(f"{source}: sweep: must expand to <= {max_cases} cases (--max-cases), "
                        f"got {total}")
    for key, values, _ in axes:
        seen: set[str] = set()
        for v in values:
            k = _as_json(v)
            if k in seen:
                raise SpecError(f"{source}: sweep.{key}: lists {_fmt_value(v)} twice")
            seen.add(k)
    return axes


def _set_axis(case: dict, axis: _Axis, value) -> dict:
    """``case`` with the axis's field and its linked fields set to ``value``."""
    for path_ in (axis.key, *axis.also):
        case = _set_path(case, path_, value)
    return case


def _sweep_names(base_name, axes: list[_Axis], source: str) -> list | None:
    """The derived case names of every combination (valid, unique: checked here; a linked
    axis is named by its own field)."""
    if not isinstance(base_name, str):
        return None  # the name field itself is refused by validation
    labels = [[_label(k, v) for v in values] for k, values, _ in axes]
    names: list[str] = []
    seen: set[str] = set()
    for idx in itertools.product(*(range(len(v)) for v in (a.values for a in axes))):
        name = case_name(base_name, [labels[a][i] for a, i in enumerate(idx)],
                         tuple(axes[a][1][i] for a, i in enumerate(idx)))
        if name in seen:
            raise SpecError(f"{source}: sweep: case names are not unique ({name} twice); "
                            "shorten the base name")
        seen.add(name)
        names.append(name)
    return names


def _fit_mode_params(case: dict, axes: list[_Axis]) -> dict:
    """In a sweep over ``mode``, each case keeps only its own mode's sequence parameters, so
    one file can compare staggered (with its ``stagger_fraction``) with the other modes."""
    mode = case.get("mode")
    if "mode" not in (a.key for a in axes) or not isinstance(mode, str) \
            or mode not in SEQUENCES:
        return case
    own = {p.name for p in SEQUENCES[mode].params}
    return {k: v for k, v in case.items() if k not in MODE_PARAMS or k in own}


def _expand(data: dict, axes: list[_Axis], names: list | None) -> list[dict]:
    cases = []
    for k, values in enumerate(itertools.product(*(a.values for a in axes))):
        case = data
        for axis, value in zip(axes, values):
            case = _set_axis(case, axis, value)
        case = _fit_mode_params(case, axes)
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


def _probe(data: dict, axes: list[_Axis], source: str, folder: Path) -> None:
    """Every swept value once, with the first value of the other axes: a bad value is refused
    after sum(len(values)) validations, not after the whole product."""
    first = data
    for axis in axes:
        first = _set_axis(first, axis, axis.values[0])
    probes = [(_fit_mode_params(first, axes), f"{source} [sweep: first values]")]
    probes += [(_fit_mode_params(_set_axis(first, axis, v), axes),
                f"{source} [sweep.{axis.key} = {_fmt_value(v)}]")
               for axis in axes for v in axis.values[1:]]
    # plain data: the first case once and every value once, not every probe's whole mapping
    try:
        _plain(probes[0][0])
        for key, values, _ in axes:
            for v in values:
                _plain(v, f"sweep.{key}")
    except SpecError as exc:
        raise SpecError(f"{source}: {exc}") from None
    _validate_all([(_resolve_backend_file(case, folder), src) for case, src in probes],
                  plain=True)


def _validate_all(cases: list[tuple[dict, str]], plain: bool = False) -> list[CaseSpec]:
    """Validate (case, source) pairs; raises SpecError with the first five problems."""
    out, errors = [], []
    for case, src in cases:
        try:
            out.append(validate_case(case, src, plain=plain))
        except SpecError as exc:
            errors.append(str(exc))
            if len(errors) >= 5:
                break
    if errors:
        raise SpecError("\n".join(errors))
    return out


def _resolve_backend_file(case: dict, folder: Path) -> dict:
    """A relative path in ``backend:`` (the kind's ``path_fields``, e.g. a surrogate's
    ``file``) is relative to the spec's folder: make it absolute, so the case runs the same
    from any working directory or worker process."""
    from .backend_registry import path_fields

    b = case.get("backend")
    if not isinstance(b, dict):
        return case
    for key in path_fields(str(b.get("kind"))):
        value = b.get(key)
        if isinstance(value, str) and value and "\x00" not in value:
            f = Path(value).expanduser()
            b = {**b, key: str(f if f.is_absolute() else (folder / f).absolute())}
    return {**case, "backend": b}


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
    else:  # size, each value once, names: all before any case is validated (the values
        # first: a bad one is refused without building every case's name)
        axes = _sweep_axes(sweep, str(p), max_cases)
        _probe(data, axes, str(p), p.parent)
        names = _sweep_names(data.get("name", "case"), axes, str(p))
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

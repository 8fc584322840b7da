"""A results file checked against the schema (:mod:`orchestrator.io.schema`).

:func:`check_file` lists every way a file differs from what the schema declares: a member
(attribute, dataset, table column) the schema does not declare, a member it requires that is
missing, a value of the wrong kind, shape or dtype, a dataset without its declared ``units``.
Groups the schema does not describe (``/uncertainty``, ``/design``, ``/openfoam``) and the
``fluent_reports`` of an ingested case are not checked. Lengths named by a letter (``n``,
``m``) must agree within a group; in a case group ``n`` is the rows of ``t``.
"""

from __future__ import annotations

import h5py
import numpy as np

from ..errors import SpecError
from .h5read import MAX_TEXT, Checked
from .safe_yaml import load_yaml_text
from .schema import (
    CASE,
    GROUPS,
    READABLE_MAJORS,
    ROOT,
    SCHEMA_NAME,
    SCHEMA_VERSION,
    SUMMARY_GROUP,
    Group,
    Item,
    major_of,
)

_UNCHECKED_CASE_MEMBERS = ("fluent_reports",)   # free-form: Fluent's own report columns
_SCALE_ATTRS = ("DIMENSION_LIST", "REFERENCE_LIST", "CLASS", "NAME")
_DATASET_ATTRS = ("units", "note", "columns", "values", "long_name")


def check_results_root(f: h5py.File, c: Checked, path) -> int:
    """The schema major of the results file ``f`` (read through ``c``, named ``path`` in
    messages) after checking what every reader and writer relies on: a foldwing results file
    of a readable schema version, ``/cases`` a group where present, and ``reference_yaml``
    (the paper's Table 3) well formed. Anything else is a :class:`SpecError`."""
    name = c.text(f, "schema_name", None, 64)
    version = c.text(f, "schema_version", "", 32)
    if name != SCHEMA_NAME:
        raise SpecError(f"{path}: not a foldwing results file (schema_name {name!r})")
    major = major_of(version)
    if major not in READABLE_MAJORS:
        readable = ", ".join(f"{m}.x" for m in READABLE_MAJORS)
        shown = f"schema version {version}" if version else "no schema_version attribute"
        raise SpecError(f"{path}: {shown} is not readable by this version of foldwing "
                        f"(reads {readable}; writes {SCHEMA_VERSION})")
    if "cases" in f:
        c.member(f, "cases")
    ref = c.text(f, "reference_yaml", "", MAX_TEXT)
    if ref:
        where = f"{path}: / attribute 'reference_yaml'"
        _check_reference(load_yaml_text(ref, where), where)
    return major


def _check_reference(ref: dict, where: str) -> None:
    """``reference_yaml``'s ``table3``: rows of mode, airspeed and optional numbers."""
    rows = ref.get("table3", [])
    if not isinstance(rows, list):
        raise SpecError(f"{where}: table3: must be a list")
    for i, row in enumerate(rows):
        ok = isinstance(row, dict) and isinstance(row.get("mode"), str) \
            and _is_number(row.get("airspeed")) \
            and all(row.get(k) is None or _is_number(row.get(k))
                    for k in ("deploy_time", "T1", "T2")) \
            and isinstance(row.get("note", ""), str)
        if not ok:
            raise SpecError(f"{where}: table3[{i}]: must have mode (text), airspeed and "
                            "optional deploy_time, T1, T2 (numbers), note (text)")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_file(f: h5py.File) -> list[str]:
    """Every difference between ``f`` and the schema, one line each (empty: it conforms)."""
    out = _attrs(f, ROOT, "/")
    for name, table in SUMMARY_GROUP.tables:
        if name.name in f:
            out += _table(f[name.name], table)
    for name in f:
        if name in ("cases", "summary"):
            continue
        if name in GROUPS:
            for member in f[name].values():
                out += check_group(member, GROUPS[name])
    for g in f.get("cases", {}).values():
        out += check_group(g, CASE)
    return out


def check_group(g: h5py.Group, schema: Group) -> list[str]:
    """Differences between one group (a case, a mintorque result, ...) and ``schema``."""
    out = _attrs(g, schema, g.name)
    lengths: dict[str, int] = {}
    if "t" in g and isinstance(g["t"], h5py.Dataset):
        lengths["n"] = len(g["t"])
    declared = {d.name.split("/")[0] for d in schema.datasets} | {t.name for t, _ in
                                                                   schema.tables}
    for name in g:
        if name not in declared and name not in _UNCHECKED_CASE_MEMBERS:
            out.append(f"{g.name}/{name}: not in the schema of {schema.path}")
    for item in schema.datasets:
        head, _, tail = item.name.partition("/")
        if head not in g:
            out.append(f"{g.name}/{head}: missing")
        elif tail:   # a group of datasets, one per <k>
            for d in g[head].values():
                out += _dataset(d, item, dict(lengths))
        else:
            out += _dataset(g[head], item, lengths)
    for item, columns in schema.tables:
        if item.name in g:
            out += _table(g[item.name], columns)
        else:
            out.append(f"{g.name}/{item.name}: missing")
    return out


def _attrs(obj, schema: Group, where: str) -> list[str]:
    out = []
    known = {a.name: a for a in schema.attrs}
    for key in obj.attrs:
        if key not in known:
            out.append(f"{where} attribute {key!r}: not in the schema of {schema.path}")
    for a in schema.attrs:
        if a.name in obj.attrs:
            problem = _kind_problem(obj.attrs[a.name], a)
            if problem:
                out.append(f"{where} attribute {a.name!r}: {problem}")
        elif not a.when:
            out.append(f"{where} attribute {a.name!r}: missing")
    return out


def _kind_problem(v, item: Item) -> str:
    a = np.asarray(v)
    if item.kind == "text":
        return "" if isinstance(v, str) else f"must be a text, got {type(v).__name__}"
    if item.kind in ("number", "integer"):
        ok = a.shape == () and a.dtype.kind in ("iu" if item.kind == "integer" else "fiu")
        return "" if ok else f"must be {'an integer' if item.kind == 'integer' else 'a number'}"
    return _shape_problem(a, item, {})


def _shape_problem(a: np.ndarray, item: Item, lengths: dict[str, int]) -> str:
    dims = item.dims
    if a.dtype.kind not in "fiub" or len(a.shape) != len(dims):
        return f"must be a numeric array of shape {item.kind}, got {a.dtype} {a.shape}"
    for d, n in zip(dims, a.shape):
        want = lengths.setdefault(d, n) if isinstance(d, str) else d
        if n != want:
            bound = f" ({d} = {want})" if isinstance(d, str) else ""
            return f"must have shape {item.kind}{bound}, got {a.shape}"
    return ""


def _dataset(d, item: Item, lengths: dict[str, int]) -> list[str]:
    if not isinstance(d, h5py.Dataset):
        return [f"{d.name}: must be a dataset"]
    out = []
    problem = _shape_problem(np.empty(d.shape, dtype=d.dtype), item, lengths)
    if problem:
        out.append(f"{d.name}: {problem}")
    if np.dtype(item.dtype) != d.dtype:
        out.append(f"{d.name}: dtype must be {np.dtype(item.dtype)}, got {d.dtype}")
    if item.units_attr and d.attrs.get("units") != item.units:
        out.append(f"{d.name}: units must be {item.units!r}, got {d.attrs.get('units')!r}")
    out += [f"{d.name} attribute {k!r}: not in the schema" for k in d.attrs
            if k not in _SCALE_ATTRS + _DATASET_ATTRS]
    return out


def _table(d, columns: tuple[Item, ...]) -> list[str]:
    if not isinstance(d, h5py.Dataset) or d.dtype.names is None:
        return [f"{d.name}: must be a table"]
    want = np.dtype([(c.name, c.dtype_of) for c in columns])
    return [] if d.dtype == want else [f"{d.name}: columns must be {want}, got {d.dtype}"]

"""One-line messages of spec validation: a pydantic error as ``field.path: must be > 0, got
-1.5``, and the check that spec data is plain JSON (no bool or string as a number)."""

from __future__ import annotations

import difflib
import json
import re
import types
import typing

import annotated_types
import numpy as np
from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

from ..errors import SpecError
from .backend_registry import BACKENDS

MAX_SHOWN = 80                       # characters of a value shown in a message
_TAGS = {"constant", "dc_motor", *BACKENDS}   # union tags, left out of a field path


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
    if t in ("too_short", "too_long"):
        n = ctx.get("min_length" if t == "too_short" else "max_length")
        return (f"must have at {'least' if t == 'too_short' else 'most'} {n} "
                f"entr{'y' if n == 1 else 'ies'}, got {ctx.get('actual_length')}")
    if t == "finite_number":
        return f"must be a finite number, got {_fmt_value(got)}"
    if t in ("float_parsing", "float_type", "int_parsing", "int_type", "int_from_float"):
        if t.startswith("int"):   # 6.0 is no integer here: show it as written
            return f"must be an integer, got {got!r}" if isinstance(got, float) else \
                f"must be an integer, got {_fmt_value(got)}"
        return f"must be a number, got {_fmt_value(got)}"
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
    for i, p in enumerate(err["loc"]):
        # a union's tag follows its field (backend.openfoam...); a top-level key is no tag
        if i > 0 and isinstance(p, str) and p in _TAGS:
            continue
        parts.append(f"[{p}]" if isinstance(p, int) else p)
    return ".".join(parts).replace(".[", "[") or "(top level)"


def _strip(ann, meta: list):
    """``ann`` without Annotated (its constraints added to ``meta``) and without an Optional
    around a single type."""
    while True:
        origin = typing.get_origin(ann)
        if origin is typing.Annotated:
            ann, *extra = typing.get_args(ann)
            for m in extra:
                meta = meta + (list(m.metadata) if isinstance(m, FieldInfo) else [m])
        elif origin in (typing.Union, types.UnionType):
            members = [a for a in typing.get_args(ann) if a is not type(None)]
            if len(members) != 1:
                return ann, meta
            ann = members[0]
        else:
            return ann, meta


def _tagged(union, tag) -> type | None:
    """The member model of a tagged union whose Literal field is ``tag``."""
    for m in typing.get_args(union):
        if isinstance(m, type) and issubclass(m, BaseModel) and any(
                typing.get_origin(f.annotation) is typing.Literal
                and tag in typing.get_args(f.annotation) for f in m.model_fields.values()):
            return m
    return None


def _annotation_at(model: type[BaseModel], loc: tuple):
    """(annotation, constraints) of the field at ``loc`` (a pydantic error location) in
    ``model``; None when the path cannot be followed."""
    ann, meta = model, []
    for part in loc:
        ann, meta = _strip(ann, meta)
        if typing.get_origin(ann) in (typing.Union, types.UnionType):
            ann, meta = _tagged(ann, part), []
            if ann is None:
                return None
            continue
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            field = ann.model_fields.get(part) if isinstance(part, str) else None
            if field is None:
                return None
            ann, meta = field.annotation, list(field.metadata)
        elif typing.get_origin(ann) is tuple and isinstance(part, int):
            args = typing.get_args(ann)
            ann = args[0] if len(args) == 2 and args[1] is Ellipsis else args[part]
            meta = []
        else:
            return None
    return _strip(ann, meta)


def field_constraints(model: type[BaseModel], loc: tuple) -> list:
    """The constraints (``annotated_types`` Gt, Ge, Lt, Le, ...) of the field at ``loc`` (a
    pydantic error location) in ``model``; [] when the path cannot be followed."""
    found = _annotation_at(model, loc)
    return [] if found is None else found[1]


def _known_keys(model: type[BaseModel] | None, loc: tuple) -> str:
    """For an unknown key at ``loc``: `` (did you mean 'x'?)`` when a key of its mapping is
    close, else `` (known: a, b, ...)`` for a mapping of a few keys; ``''`` when the mapping's
    model cannot be found."""
    if model is None or not loc or not isinstance(loc[-1], str):
        return ""
    try:
        found = _annotation_at(model, loc[:-1])
    except (TypeError, IndexError, AttributeError):
        return ""
    ann = None if found is None else found[0]
    if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
        return ""
    keys = [k for k in ann.model_fields if k != "kind"]
    close = difflib.get_close_matches(loc[-1], keys, n=1, cutoff=0.6)
    if close:
        return f" (did you mean {close[0]!r}?)"
    return f" (known: {', '.join(keys)})" if 0 < len(keys) <= 12 else ""


def _allowed_range(model: type[BaseModel] | None, loc: tuple) -> str:
    """`` (allowed: (0, 1))`` for a field bounded on both sides, else ``''``."""
    if model is None:
        return ""
    try:
        meta = field_constraints(model, loc)
    except (TypeError, IndexError, AttributeError):
        return ""
    lo = [(m.gt, "(") for m in meta if isinstance(m, annotated_types.Gt)] + \
        [(m.ge, "[") for m in meta if isinstance(m, annotated_types.Ge)]
    hi = [(m.lt, ")") for m in meta if isinstance(m, annotated_types.Lt)] + \
        [(m.le, "]") for m in meta if isinstance(m, annotated_types.Le)]
    if not (lo and hi):
        return ""
    return (f" (allowed: {lo[0][1]}{_fmt_value(lo[0][0])}, {_fmt_value(hi[0][0])}"
            f"{hi[0][1]})")


_BOUNDS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}


def format_validation_error(exc: ValidationError, prefix: str = "",
                            model: type[BaseModel] | None = None) -> list[str]:
    """One line per problem: ``<prefix>field.path: must be > 0, got -1.5`` (a whole-case check
    whose message starts with the field it names gets no ``(top level)``); with ``model`` (the
    validated model), a bound error also states the field's whole range, ``(allowed: (0,
    1000])``."""
    lines = []
    for e in exc.errors():
        text = _describe(e)
        if e["type"] in _BOUNDS:
            text += _allowed_range(model, e["loc"])
        elif e["type"] == "extra_forbidden":
            text += _known_keys(model, e["loc"])
        named = not e["loc"] and re.match(r"[a-z_][a-z0-9_.]*: ", text)
        lines.append(f"{prefix}{text}" if named else f"{prefix}{_loc(e)}: {text}")
    return lines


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

"""Checked reads from an HDF5 file someone else may have made.

Every attribute and dataset is checked before it is used: hard links only (no soft or external
links), type, shape and a size cap read from the metadata before the data. A failure raises a
one-line :class:`~orchestrator.errors.SpecError` naming the file and the HDF5 path.
"""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path

import h5py
import numpy as np

from ..errors import SpecError

MAX_ATTR_BYTES = 1_000_000
MAX_TEXT = 256_000            # characters of a text attribute (spec_yaml, reference_yaml)
MAX_DATASET_ELEMENTS = 50_000_000
MAX_JSON = 64_000     # characters of a JSON attribute (paths, limits)
MAX_JSON_DEPTH = 8    # nesting of a JSON attribute
_MISSING = object()


def open_h5(path: str | Path) -> h5py.File:
    """Open an HDF5 file read-only: a regular file, readable, else SpecError."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise SpecError(f"{path}: no such file") from None
    except OSError as exc:
        raise SpecError(f"{path}: cannot read ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise SpecError(f"{path}: not a regular file")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise SpecError(f"{path}: not a readable HDF5 file ({str(exc)[:120]})") from None


class Checked:
    """Checked access to one open file; ``label`` names it in messages."""

    def __init__(self, f: h5py.File, label: str):
        self.f = f
        self.label = label

    def fail(self, where: str, problem: str) -> SpecError:
        return SpecError(f"{self.label}: {where}: {problem}")

    # ------------------------------------------------------------------ objects
    def member(self, parent: h5py.Group, name: str, kind: type = h5py.Group):
        """``parent[name]`` if it is a hard link to a ``kind`` (Group or Dataset)."""
        where = f"{parent.name.rstrip('/')}/{name}"
        try:
            link = parent.get(name, getlink=True)
        except (KeyError, OSError, RuntimeError, ValueError) as exc:
            raise self.fail(where, f"unreadable ({str(exc)[:80]})") from None
        if link is None:
            raise self.fail(where, "missing")
        if not isinstance(link, h5py.HardLink):
            raise self.fail(where, f"is a {type(link).__name__}, not stored in the file")
        try:
            obj = parent[name]
        except (KeyError, OSError, RuntimeError, ValueError) as exc:
            raise self.fail(where, f"unreadable ({str(exc)[:80]})") from None
        if not isinstance(obj, kind):
            raise self.fail(where, f"must be a {kind.__name__.lower()}")
        return obj

    def members(self, parent: h5py.Group, kind: type = h5py.Group) -> list[tuple[str, object]]:
        try:
            names = list(parent.keys())
        except (OSError, RuntimeError) as exc:
            raise self.fail(parent.name, f"unreadable ({str(exc)[:80]})") from None
        return [(n, self.member(parent, n, kind)) for n in names]

    def dataset(self, parent: h5py.Group, name: str, *, ndim: int | None = None,
                cols: int | None = None, numeric: bool = True) -> np.ndarray:
        """A dataset's values after checks of link, dtype, rank, columns and size."""
        d = self.member(parent, name, h5py.Dataset)
        where = d.name
        if numeric and d.dtype.kind not in "fiub":
            raise self.fail(where, f"must be numeric, got dtype {str(d.dtype)[:40]}")
        if ndim is not None and d.ndim != ndim:
            raise self.fail(where, f"must have {ndim} dimension(s), got shape {d.shape}")
        if cols is not None and (d.ndim < 2 or d.shape[1] != cols):
            raise self.fail(where, f"must have {cols} columns, got shape {d.shape}")
        if d.size > MAX_DATASET_ELEMENTS:
            raise self.fail(where, f"{d.size} values, more than {MAX_DATASET_ELEMENTS}")
        try:
            return np.asarray(d[()])
        except (OSError, RuntimeError, ValueError, TypeError) as exc:
            raise self.fail(where, f"unreadable ({str(exc)[:80]})") from None

    # ------------------------------------------------------------------ attributes
    def _raw(self, obj, key: str, default):
        where = f"{obj.name} attribute {key!r}"
        try:
            if key not in obj.attrs:
                if default is _MISSING:
                    raise self.fail(where, "missing")
                return default, where, True
            aid = obj.attrs.get_id(key)
            if aid.get_storage_size() > MAX_ATTR_BYTES:
                raise self.fail(where, f"{aid.get_storage_size()} bytes, more than "
                                f"{MAX_ATTR_BYTES}")
            return obj.attrs[key], where, False
        except SpecError:
            raise
        except (OSError, RuntimeError, ValueError, TypeError, KeyError) as exc:
            raise self.fail(where, f"unreadable ({str(exc)[:80]})") from None

    def text(self, obj, key: str, default=_MISSING, max_len: int = 4096) -> str:
        v, where, absent = self._raw(obj, key, default)
        if absent:
            return v
        if isinstance(v, np.ndarray) and v.shape == () and v.dtype.kind in "SUO":
            v = v[()]
        if isinstance(v, bytes):
            v = v.decode("utf-8", "replace")
        if not isinstance(v, str):
            raise self.fail(where, f"must be a text, got {_kind(v)}")
        if len(v) > max_len:
            raise self.fail(where, f"{len(v)} characters, more than {max_len}")
        return v

    def number(self, obj, key: str, default=_MISSING) -> float:
        v, where, absent = self._raw(obj, key, default)
        if absent:
            return v
        if isinstance(v, np.ndarray) and v.shape == ():
            v = v[()]
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer,
                                                                  np.floating)):
            raise self.fail(where, f"must be a number, got {_kind(v)}")
        x = float(v)
        if math.isinf(x) and not isinstance(v, (float, np.floating)):
            raise self.fail(where, "integer too large")
        return x

    def attr(self, obj, item, default=_MISSING):
        """Attribute ``item`` (a :class:`~orchestrator.io.schema.Item`) of ``obj``, checked
        by its kind: a text (up to ``item.max_len``), a number, or an array of fixed length
        (a tuple of floats)."""
        if item.kind == "text":
            return self.text(obj, item.name, default, item.max_len)
        if item.kind in ("number", "integer"):
            return self.number(obj, item.name, default)
        dims = item.dims
        if dims is None or len(dims) != 1 or not isinstance(dims[0], int):
            raise ValueError(f"{item.name}: kind {item.kind} is not one of a checked attribute")
        return self.numbers(obj, item.name, dims[0], default)

    def whole(self, obj, key: str, default=_MISSING) -> int:
        """A whole-number attribute (finite and integral)."""
        x = self.number(obj, key, default)
        if not (math.isfinite(x) and x == int(x)):
            raise self.fail(f"{obj.name} attribute {key!r}", f"must be a whole number, got {x}")
        return int(x)

    def json(self, obj, key: str, kind: type, max_len: int = MAX_JSON):
        """The JSON attribute ``key`` of ``obj`` decoded, after bounds on its length and nesting
        depth (so a hostile value cannot exhaust the stack or memory) and a check of its type."""
        text = self.text(obj, key, max_len=max_len)
        depth, deepest, quoted, escaped = 0, 0, False, False
        for ch in text:
            if quoted:
                escaped, quoted = (False, True) if escaped else (ch == "\\", ch != '"')
            elif ch == '"':
                quoted = True
            elif ch in "[{":
                depth += 1
                deepest = max(deepest, depth)
            elif ch in "]}":
                depth -= 1
        where = f"{obj.name} attribute {key!r}"
        if deepest > MAX_JSON_DEPTH:
            raise self.fail(where, f"JSON nested deeper than {MAX_JSON_DEPTH} levels")
        try:
            value = json.loads(text)
        except ValueError as exc:
            raise self.fail(where, f"not JSON ({str(exc)[:80]})") from None
        if not isinstance(value, kind):
            raise self.fail(where, f"must be a JSON {kind.__name__}")
        return value

    def array(self, parent: h5py.Group, name: str, shape: tuple) -> np.ndarray:
        """A numeric dataset of the given ``shape`` (None: any length on that axis)."""
        a = self.dataset(parent, name, ndim=len(shape))
        if any(want is not None and got != want for got, want in zip(a.shape, shape)):
            raise self.fail(f"{parent.name}/{name}", f"must have shape {shape}, got {a.shape}")
        return a

    def numbers(self, obj, key: str, n: int, default=_MISSING) -> tuple[float, ...]:
        v, where, absent = self._raw(obj, key, default)
        if absent:
            return v
        a = np.asarray(v)
        if a.shape != (n,) or a.dtype.kind not in "fiu":
            raise self.fail(where, f"must be {n} numbers, got {_kind(v)}")
        return tuple(float(x) for x in a)


def as_str(x, max_len: int = MAX_TEXT) -> str:
    """A stored text (bytes or str) as ``str``, cut to ``max_len``."""
    return (x.decode("utf-8", "replace") if isinstance(x, bytes) else str(x))[:max_len]


def _kind(v) -> str:
    if isinstance(v, np.ndarray):
        return f"an array of shape {v.shape} and dtype {str(v.dtype)[:20]}"
    return type(v).__name__

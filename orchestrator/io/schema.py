"""Schema of results files, its version, and the reading and upgrading of older files.

Schema 2.0 (written by this version) differs from 1.x in two places (``docs/hdf5-schema.md``):

* ``events.axis`` is 1 or 2, like every other name of an axis (1.x: the index 0 or 1);
* every text in a table (``events.kind``; ``/summary`` ``case_id``, ``name``, ``mode``,
  ``outcome``) is a variable-length UTF-8 string, read back as ``str`` (1.x: fixed-length
  bytes, cut at 16, 64 or 160 bytes). Attributes were UTF-8 strings already.

A 1.x file is read as if it were 2.0 (:func:`events_of`); a writer adding to one upgrades it as
a whole first (:func:`upgrade_file`, on the temporary copy, so the original stays as it was
until the new file replaces it), and a case group copied from one is upgraded on arrival
(:func:`upgrade_case`).
"""

from __future__ import annotations

import h5py
import numpy as np

from ..errors import SpecError

SCHEMA_NAME = "foldwing-results"
SCHEMA_VERSION = "2.0"
READABLE_MAJORS = (1, 2)
MAX_EVENTS = 1_000_000   # rows of an events table upgraded in memory

TEXT = h5py.string_dtype("utf-8")   # variable length
EVENT_DTYPE = np.dtype([("time", "f8"), ("axis", "i1"), ("kind", TEXT), ("omega", "f8"),
                        ("energy", "f8")])
SUMMARY_FIELDS = [("case_id", TEXT), ("name", TEXT), ("mode", TEXT), ("airspeed", "f8"),
                  ("T1", "f8"), ("T2", "f8"), ("deploy_time", "f8"), ("arrival1", "f8"),
                  ("arrival2", "f8"), ("latch_omega1", "f8"), ("latch_omega2", "f8"),
                  ("latch_energy1", "f8"), ("latch_energy2", "f8"), ("outcome", TEXT)]


def major_of(version: str) -> int | None:
    """The major number of a ``schema_version`` text (None when it is not ``N.M``)."""
    head = str(version).split(".")[0]
    return int(head) if head.isdigit() and len(head) < 6 else None


def file_major(f: h5py.File) -> int | None:
    v = f.attrs.get("schema_version", "")
    return major_of(v.decode("utf-8", "replace") if isinstance(v, bytes) else v)


def as_text(arr: np.ndarray) -> np.ndarray:
    """A structured array with every text field (bytes, fixed or variable length) as ``str``
    objects; numeric fields as they are."""
    if arr.dtype.names is None:
        return arr
    text = {n for n in arr.dtype.names if arr.dtype[n].kind in "SOU" and arr.dtype[n].shape == ()}
    out = np.empty(arr.shape, dtype=np.dtype([(n, TEXT if n in text else arr.dtype[n])
                                              for n in arr.dtype.names]))
    for n in arr.dtype.names:
        if n in text:
            out[n] = np.array([v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)
                               for v in arr[n].ravel()], dtype=object).reshape(arr.shape)
        else:
            out[n] = arr[n]
    return out


def events_of(arr: np.ndarray, major: int) -> np.ndarray:
    """A stored events table as schema 2.0 has it: ``kind`` as str, ``axis`` 1 or 2 (a 1.x
    table's 0-based axis plus one)."""
    out = as_text(arr)
    if major == 1 and out.dtype.names is not None and "axis" in out.dtype.names \
            and out.dtype["axis"].kind in "iu":
        out["axis"] = out["axis"] + 1
    return out


def upgrade_case(g: h5py.Group, major: int, label: str = "") -> None:
    """Rewrite the events table of a case group of schema ``major`` in the 2.0 layout; a table
    that is not one of schema ``major`` raises SpecError naming ``label`` (the file) and the
    HDF5 path."""
    if major >= 2 or "events" not in g:
        return
    where = f"{label or g.file.filename}: {g.name}/events"
    try:
        ev = g["events"]
        if not isinstance(ev, h5py.Dataset) or ev.ndim != 1 or ev.size > MAX_EVENTS \
                or ev.dtype.names != EVENT_DTYPE.names:
            raise ValueError(f"not a table of {', '.join(EVENT_DTYPE.names)}")
        attrs = dict(ev.attrs)
        table = events_of(ev[()], major).astype(EVENT_DTYPE)
    except (ValueError, TypeError, KeyError, OSError, RuntimeError) as exc:
        raise SpecError(f"{where}: cannot be upgraded from schema {major}.x "
                        f"({str(exc)[:80]})") from None
    del g["events"]
    new = g.create_dataset("events", data=table)
    new.attrs.update(attrs)


def upgrade_file(f: h5py.File, label: str = "") -> bool:
    """Upgrade every case group of a 1.x file open for writing and stamp it 2.0; returns
    whether anything changed (then the caller rewrites ``/summary``). ``label`` names the
    file in errors (the file open may be a temporary copy)."""
    major = file_major(f)
    if major is None or major >= 2:
        return False
    cases = f.get("cases")
    for g in cases.values() if isinstance(cases, h5py.Group) else ():
        if isinstance(g, h5py.Group):
            upgrade_case(g, major, label)
    f.attrs["schema_version"] = SCHEMA_VERSION
    f.attrs["upgraded_from"] = f"schema {major}.x"
    return True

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

SCHEMA_NAME = "foldwing-results"
SCHEMA_VERSION = "2.0"
READABLE_MAJORS = (1, 2)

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
    fields = [(n, TEXT if arr.dtype[n].kind in "SOU" else arr.dtype[n])
              for n in arr.dtype.names]
    out = np.empty(arr.shape, dtype=np.dtype(fields))
    for n in arr.dtype.names:
        if arr.dtype[n].kind in "SOU":
            out[n] = [v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)
                      for v in arr[n].ravel()]
        else:
            out[n] = arr[n]
    return out


def events_of(arr: np.ndarray, major: int) -> np.ndarray:
    """A stored events table as schema 2.0 has it: ``kind`` as str, ``axis`` 1 or 2 (a 1.x
    table's 0-based axis plus one)."""
    out = as_text(arr)
    if major == 1 and out.dtype.names is not None and "axis" in out.dtype.names:
        out["axis"] = out["axis"] + 1
    return out


def upgrade_case(g: h5py.Group, major: int) -> None:
    """Rewrite the events table of a case group of schema ``major`` in the 2.0 layout."""
    if major >= 2 or "events" not in g or not isinstance(g["events"], h5py.Dataset):
        return
    ev = g["events"]
    attrs = dict(ev.attrs)
    table = events_of(ev[()], major)
    del g["events"]
    new = g.create_dataset("events", data=table.astype(EVENT_DTYPE))
    new.attrs.update(attrs)


def upgrade_file(f: h5py.File) -> bool:
    """Upgrade every case group of a 1.x file open for writing and stamp it 2.0; returns
    whether anything changed (then the caller rewrites ``/summary``)."""
    major = file_major(f)
    if major is None or major >= 2:
        return False
    for g in f.get("cases", {}).values():
        upgrade_case(g, major)
    f.attrs["schema_version"] = SCHEMA_VERSION
    f.attrs["upgraded_from"] = f"schema {major}.x"
    return True

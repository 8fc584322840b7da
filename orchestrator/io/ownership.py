"""Output ownership: what an existing ``--out`` file is, and whether a command may write it.

A command writes only a file of its own kind: a results file is added to (``run``, ``sweep``,
``mintorque``, ``ingest``) or, with ``--force``, replaced; a polar CSV, a surrogate file or a
calibrated spec is replaced only with ``--force``. Anything else (a spec, a foreign HDF5 file,
a folder, a device) is never overwritten, with or without ``--force``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import stat
from collections.abc import Iterator
from pathlib import Path

from ..errors import SpecError
from .lock import pid_alive, writer_lock

log = logging.getLogger(__name__)

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_TEMP = re.compile(r"\.tmp-([0-9]{1,10})$")

# kind -> (description, test of an existing file's head/schema)
KINDS = {
    "results": "a foldwing results file",
    "surrogate": "a foldwing surrogate file",
    "polar": "a foldwing polar CSV",
    "calibrated": "a spec written by foldwing calibrate",
}
_TEXT_HEADS = {"polar": ("alpha [deg],CL [-],CD [-],CN [-],", "alpha_deg,CL,CD,CN,"),  # new, old
               "calibrated": "# Calibrated panel model (foldwing"}
_SCHEMAS = {"results": "foldwing-results", "surrogate": "foldwing-surrogate"}


def _is_hdf5(path: Path, size: int) -> bool:
    with open(path, "rb") as fh:
        offset = 0
        while offset + 8 <= size and offset <= 1 << 20:  # signature at 0, 512, 1024, ...
            fh.seek(offset)
            if fh.read(8) == HDF5_SIGNATURE:
                return True
            offset = 512 if offset == 0 else offset * 2
    return False


def _schema(path: Path) -> str | None:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            name = f.attrs.get("schema_name")
    except OSError:
        return None
    if isinstance(name, bytes):
        name = name.decode("utf-8", "replace")
    return name if isinstance(name, str) else ""


def kind_of(path: Path) -> str:
    """'absent', 'empty', one of :data:`KINDS`, 'corrupt-hdf5', 'hdf5' (another schema),
    'not-regular' or 'other'."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return "absent"
    except OSError:
        return "not-regular"
    if not stat.S_ISREG(st.st_mode):
        return "not-regular"
    if st.st_size == 0:
        return "empty"
    if _is_hdf5(path, st.st_size):
        name = _schema(path)
        if name is None:
            return "corrupt-hdf5"
        return next((k for k, s in _SCHEMAS.items() if s == name), "hdf5")
    with open(path, "rb") as fh:
        head = fh.read(200).decode("utf-8", "replace")
    return next((k for k, h in _TEXT_HEADS.items() if head.startswith(h)), "other")


def check_out(path: str | Path, kind: str, *, force: bool = False, what: str = "--out"
              ) -> bool:
    """Whether ``path`` exists and is to be updated (results files only). Raises SpecError
    for a file that is not ``kind`` (never overwritten) or, without ``force``, for an existing
    file of a kind that is replaced rather than added to."""
    p = Path(path)
    if p.is_dir():
        raise SpecError(f"{what}: {path} is a directory; give a file name")
    if not p.parent.is_dir():
        raise SpecError(f"{what}: folder {p.parent} does not exist")
    found = kind_of(p)
    if found == "absent":
        return False
    if found == kind:
        if kind == "results":
            return not force
        if force:
            return False
        raise SpecError(f"{what}: {path} exists ({KINDS[kind]}); pass --force to replace it")
    if found in ("empty", "corrupt-hdf5") and kind in _SCHEMAS:
        if force:
            return False
        state = "is empty" if found == "empty" else "is an HDF5 file that cannot be read"
        raise SpecError(f"{what}: {path} {state}; pass --force to replace it")
    what_it_is = {"not-regular": "not a regular file", "hdf5": "an HDF5 file of another tool",
                  "empty": "an empty file", "corrupt-hdf5": "an unreadable HDF5 file"
                  }.get(found, KINDS.get(found, "a file of another kind (a spec? data?)"))
    raise SpecError(f"{what}: {path} exists and is {what_it_is}, not {KINDS[kind]}; it is "
                    "never overwritten: choose another name or remove it yourself")


def clean_stale_temps(path: str | Path) -> list[Path]:
    """Remove ``.<name>.tmp-<pid>`` files beside ``path`` (and in its sweep parts folder)
    whose process is gone; returns what was removed. Call with the writer lock held."""
    p = Path(path)
    removed = []
    folders = [(p.parent, f".{p.name}.tmp-"), (p.parent / f".{p.name}.parts", ".")]
    for folder, prefix in folders:
        if not folder.is_dir():
            continue
        for entry in folder.iterdir():
            m = _TEMP.search(entry.name)
            if not (m and entry.name.startswith(prefix)) or int(m.group(1)) == os.getpid():
                continue
            if pid_alive(int(m.group(1))) or not entry.is_file() or entry.is_symlink():
                continue
            with contextlib.suppress(FileNotFoundError):
                entry.unlink()
                removed.append(entry)
                log.debug("removed %s, left by process %s that is gone", entry, m.group(1))
    return removed


@contextlib.contextmanager
def results_writer(path: str | Path, *, force: bool = False, wait: bool = False
                   ) -> Iterator[bool]:
    """The writer lock of a results file, its stale temporary files removed, its ownership
    checked (under the lock); yields whether the existing file is to be added to."""
    p = Path(path)
    check_out(p, "results", force=force)  # refuse a foreign file before waiting for a lock
    with writer_lock(p, wait=wait):
        clean_stale_temps(p)
        update = check_out(p, "results", force=force)
        if update:
            from .h5read import Checked, open_h5
            from .schema_check import check_results_root

            with open_h5(p) as f:   # refuses (SpecError) another schema version
                check_results_root(f, Checked(f, str(p)), p)
        yield update

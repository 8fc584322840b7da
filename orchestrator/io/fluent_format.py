"""Checked formatting of everything that reaches a generated Fluent file.

Every name goes through :func:`safe_name` (or :func:`safe_file_name`), every number through
:func:`number` / :func:`c_double` / :func:`integer`: nothing a user writes reaches a journal, a
C file or a shell script unchecked. Failures raise :class:`~orchestrator.errors.SpecError` with a
one-line message naming the field and the allowed values.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable

from ..errors import SpecError

# ASCII only: explicit ranges (no \w, no IGNORECASE) so unicode look-alikes never match.
# Never a leading '-': a name must not read as an option of a command in a script.
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,63}")
_FILE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,63}(?:\.[A-Za-z0-9]{1,8}){0,2}")
_VERSION = re.compile(r"[0-9A-Za-z.+_-]{1,40}")
_RELEASE_R = re.compile(r"(20[0-9]{2})R([1-9])")
_RELEASE_DOT = re.compile(r"([0-9]{2})\.([1-9])(?:\.[0-9]{1,2})?")


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def safe_name(value, field: str) -> str:
    """A name used as a folder, zone or file stem: ``[A-Za-z0-9_-]{1,64}``."""
    if not isinstance(value, str) or not _NAME.fullmatch(value):
        raise SpecError(f"{field}: must be 1-64 ASCII letters, digits, '_' or '-' "
                        f"([A-Za-z0-9_-], not starting with '-'), got {_show(value)}")
    return value


def safe_file_name(value, field: str) -> str:
    """A plain file name in the case folder: a safe name plus up to two short extensions."""
    if not isinstance(value, str) or not _FILE.fullmatch(value):
        raise SpecError(f"{field}: must be a file name in the case folder: [A-Za-z0-9_-] plus "
                        f"up to two extensions like .cas.h5 (no path, no '..'), got "
                        f"{_show(value)}")
    return value


def safe_version(value: str) -> str:
    if not isinstance(value, str) or not _VERSION.fullmatch(value):
        raise SpecError(f"tool version: must match [0-9A-Za-z.+_-], got {_show(value)}")
    return value


def release_codes(value, field: str = "fluent.release") -> tuple[str, str]:
    """(TUI version, install code) of a Fluent release: '2023R2' -> ('23.2', '232')."""
    if isinstance(value, str):
        m = _RELEASE_R.fullmatch(value)
        if m:
            yy, r = m.group(1)[2:], m.group(2)
            return f"{yy}.{r}", f"{yy}{r}"
        m = _RELEASE_DOT.fullmatch(value)
        if m:
            return f"{m.group(1)}.{m.group(2)}", f"{m.group(1)}{m.group(2)}"
    raise SpecError(f"{field}: must be a Fluent release like 2023R2 or 23.2, got "
                    f"{_show(value)}")


def _finite(value, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(f"{field}: must be a number, got {_show(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise SpecError(f"{field}: must be a finite number, got {_show(value)}")
    return x


def number(value, field: str) -> str:
    """A finite number for a journal or a script: the shortest text that reads back exactly."""
    return repr(_finite(value, field))


def shown(value, field: str, digits: int = 6) -> str:
    """A finite number for a reader (a comment, a status line): ``digits`` significant
    digits, not the exact round trip of :func:`number`."""
    return f"{_finite(value, field):.{digits}g}"


def c_double(value, field: str) -> str:
    """A C double literal that parses back to exactly ``value`` (repr: shortest round trip)."""
    text = repr(_finite(value, field))
    if not any(ch in text for ch in ".e"):
        text += ".0"
    return text


def c_array(values: Iterable, field: str) -> str:
    """A C initializer ``{a, b, ...}``; nested iterables give nested braces."""
    parts = []
    for i, v in enumerate(values):
        if isinstance(v, (list, tuple)):
            parts.append(c_array(v, f"{field}[{i}]"))
        else:
            parts.append(c_double(v, f"{field}[{i}]"))
    return "{" + ", ".join(parts) + "}"


def c_int_array(values: Iterable, field: str) -> str:
    return "{" + ", ".join(integer(v, f"{field}[{i}]") for i, v in enumerate(values)) + "}"


def integer(value, field: str, lo: int = -(2 ** 31), hi: int = 2 ** 31 - 1) -> str:
    """An integer in [lo, hi] (bools count as 0/1)."""
    if isinstance(value, bool):
        value = int(value)
    if not isinstance(value, int) or not lo <= value <= hi:
        raise SpecError(f"{field}: must be an integer in [{lo}, {hi}], got {_show(value)}")
    return str(value)

"""Column headers of the CSV files the tool writes: ``name [unit]``.

Every numeric column carries its unit in brackets (``[-]`` for a dimensionless number or a
count), SI except angles in degrees where the column says ``[deg]``; a text column (a mode, a
name, a status) has a bare name. ``polar.csv``, ``table3.csv``, ``compare.csv``, the Fluent
batch's ``manifest.csv`` and the UDF's ``hinge_history.csv`` follow it.
"""

from __future__ import annotations

import re

_HEADER = re.compile(r"^(?P<name>[^\[\]]+?)(?: \[(?P<unit>[^\[\]]+)\])?$")


def column(name: str, unit: str | None = None) -> str:
    """The header of a column: ``name [unit]``, or ``name`` for a text column."""
    return name if unit is None else f"{name} [{unit}]"


def split_column(header: str) -> tuple[str, str | None]:
    """``(name, unit)`` of a header written by :func:`column` (unit None for a bare name)."""
    m = _HEADER.match(header.strip())
    if m is None:
        raise ValueError(f"not a column header: {header[:80]!r}")
    return m.group("name"), m.group("unit")

"""The tables of the results schema in Markdown, and the README and docs blocks made of them.

``python -m orchestrator.io.schema_docs`` rewrites the generated blocks of ``README.md`` ("HDF5
layout": the channels of a case) and ``docs/hdf5-schema.md`` (every group, attribute, dataset
and table column) from :mod:`orchestrator.io.schema`; ``--check`` only reports which file is
stale (exit 1). A block sits between ``<!-- schema:NAME -->`` and ``<!-- /schema:NAME -->``.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from .schema import CASE, GROUPS, ROOT, SCHEMA_VERSION, SUMMARY_GROUP, Group, Item


def _row(*cells: str) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def _table(head: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    return "\n".join([_row(*head), _row(*("---" for _ in head)), *(_row(*r) for r in rows)])


def _kind(item: Item) -> str:
    if item.dims is None:
        return item.kind
    dtype = np.dtype(item.dtype).name
    return f"`{item.kind}` {dtype}" if dtype != "float64" else f"`{item.kind}`"


def items_table(items: tuple[Item, ...], first: str = "attribute") -> str:
    """One row per item: name, kind or shape, units, meaning (and when it is written)."""
    return _table((first, "kind / shape", "units", "meaning"),
                  [(f"`{i.name}`", _kind(i), i.units or "-",
                    i.description + (f" (only: {i.when})" if i.when else "")) for i in items])


def columns_table(columns: tuple[Item, ...]) -> str:
    return _table(("column", "type", "units", "meaning"),
                  [(f"`{c.name}`", "UTF-8 text" if c.kind == "text" else str(c.dtype_of),
                    c.units or "-", c.description) for c in columns])


def group_section(g: Group, level: str = "###") -> str:
    parts = [f"{level} `{g.path}`: {g.description}" if g.description else f"{level} `{g.path}`"]
    if g.writer:
        parts.append(f"Written by `{g.writer}`.")
    if g.attrs:
        parts.append(items_table(g.attrs))
    if g.datasets:
        parts.append(items_table(g.datasets, "dataset"))
    for item, columns in g.tables:
        parts.append(f"Table `{item.name}` `{item.kind}`: {item.description}.\n\n"
                     + columns_table(columns))
    return "\n\n".join(parts)


def readme_block() -> str:
    """The README's table: the datasets of a case group."""
    return (f"Datasets of `/cases/<case_id>/` (schema {SCHEMA_VERSION}; `n` rows, one per "
            "coupling step boundary; per-axis columns: axis 1, axis 2; every channel has a "
            "`units` attribute):\n\n" + items_table(CASE.datasets, "dataset"))


def reference_block() -> str:
    """The whole layout for ``docs/hdf5-schema.md``."""
    sections = [group_section(ROOT), group_section(CASE)]
    sections += [group_section(SUMMARY_GROUP).replace("### `/`", "### `/summary`", 1)]
    sections += [group_section(g) for g in GROUPS.values()]
    return "\n\n".join(sections)


BLOCKS = {"README.md": {"channels": readme_block},
          "docs/hdf5-schema.md": {"reference": reference_block}}


def render(text: str, name: str, body: str) -> str:
    """``text`` with its block ``name`` replaced by ``body`` (ValueError when it has none)."""
    pattern = re.compile(rf"(<!-- schema:{name} -->\n).*?(<!-- /schema:{name} -->)", re.S)
    if not pattern.search(text):
        raise ValueError(f"no block <!-- schema:{name} --> ... <!-- /schema:{name} -->")
    return pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text, count=1)


def stale(root: Path, write: bool = False) -> list[str]:
    """The files under ``root`` whose generated blocks differ from the schema (rewritten when
    ``write``)."""
    out = []
    for rel, blocks in BLOCKS.items():
        path = root / rel
        text = path.read_text()
        new = text
        for name, make in blocks.items():
            new = render(new, name, make())
        if new != text:
            out.append(rel)
            if write:
                path.write_text(new)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m orchestrator.io.schema_docs",
                                 description="the README and docs tables of the results schema")
    ap.add_argument("--root", type=Path, default=Path("."), help="repository root")
    ap.add_argument("--check", action="store_true", help="only report stale files (exit 1)")
    a = ap.parse_args(argv)
    try:
        files = stale(a.root, write=not a.check)
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for rel in files:
        print(f"{rel}: {'stale' if a.check else 'rewritten'}", file=sys.stderr)
    return 1 if a.check and files else 0


if __name__ == "__main__":
    raise SystemExit(main())

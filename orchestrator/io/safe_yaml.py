"""Reading untrusted YAML: size cap, safe tags only, no anchors/aliases, a mapping at the top.

Every failure raises :class:`~orchestrator.errors.SpecError` with a one-line message.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from ..errors import SpecError

MAX_SPEC_BYTES = 1_000_000


class _NoAliasLoader(yaml.SafeLoader):
    """SafeLoader that refuses anchors and aliases (alias bombs are refused before expansion)."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise SpecError(f"line {event.start_mark.line + 1}: YAML aliases (*name) are not "
                            "supported in specs; write the values out")
        event = self.peek_event()
        if getattr(event, "anchor", None):
            raise SpecError(f"line {event.start_mark.line + 1}: YAML anchors (&name) are not "
                            "supported in specs; write the values out")
        return super().compose_node(parent, index)


def load_yaml_text(text: str, source: str) -> dict:
    """Parse ``text`` (from ``source``, for messages) into a mapping."""
    if len(text.encode("utf-8", "replace")) > MAX_SPEC_BYTES:
        raise SpecError(f"{source}: file is larger than {MAX_SPEC_BYTES} bytes; not a case spec")
    try:
        data = yaml.load(text, Loader=_NoAliasLoader)  # noqa: S506 - a SafeLoader subclass
    except SpecError as exc:
        raise SpecError(f"{source}: {exc}") from None
    except yaml.constructor.ConstructorError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}: " if mark else ""
        raise SpecError(f"{source}: {where}{exc.problem} (only plain YAML data is accepted)") \
            from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SpecError(f"{source}: invalid YAML: {where}{problem}") from None
    if data is None:
        raise SpecError(f"{source}: the file is empty; a case spec is a YAML mapping")
    if not isinstance(data, dict):
        raise SpecError(f"{source}: the top level must be a mapping of spec fields, "
                        f"got {type(data).__name__}")
    return data


def load_yaml_file(path: str | Path) -> dict:
    """Read and parse a YAML spec file with the size cap checked before reading it whole."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except FileNotFoundError:
        raise SpecError(f"{path}: no such file") from None
    except OSError as exc:
        raise SpecError(f"{path}: cannot read ({exc.strerror})") from None
    if not p.is_file():
        raise SpecError(f"{path}: not a regular file")
    if size > MAX_SPEC_BYTES:
        raise SpecError(f"{path}: file is larger than {MAX_SPEC_BYTES} bytes; not a case spec")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise SpecError(f"{path}: not UTF-8 text") from None
    return load_yaml_text(text, str(path))

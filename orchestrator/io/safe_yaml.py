"""Reading untrusted YAML: size, depth, node and integer caps, plain data only, a mapping on top
(and writing plain data back: :func:`dump_yaml`).

The loader resolves plain scalars by the YAML 1.2 core schema: only ``true``/``false`` are
booleans (``yes``, ``on``, ``n`` stay strings), ``1e-3`` is a number, ``1:30`` and dates stay
strings. Only plain data is constructed (mappings, sequences, strings, numbers, booleans,
null): explicit tags such as ``!!binary``, ``!!set`` or ``!!python/...`` are refused, and so
are anchors and aliases (alias bombs are refused before expansion), duplicate keys (with both
line numbers), nesting deeper than :data:`MAX_DEPTH`, more than :data:`MAX_NODES` nodes and
integers longer than :data:`MAX_INT_DIGITS` digits, all checked while parsing, before the
parser or the interpreter can blow up.

Every failure raises :class:`~orchestrator.errors.SpecError` with a one-line message.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml
from yaml.composer import Composer
from yaml.constructor import ConstructorError, SafeConstructor
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import BaseResolver
from yaml.scanner import Scanner

from ..errors import SpecError
from .untrusted import read_regular_text

MAX_SPEC_BYTES = 256_000
MAX_DEPTH = 24
MAX_NODES = 25_000
MAX_INT_DIGITS = 24


class _CoreResolver(BaseResolver):
    """Implicit scalar types of the YAML 1.2 core schema."""


_CoreResolver.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
    list("tTfF"))
_CoreResolver.add_implicit_resolver(
    "tag:yaml.org,2002:int", re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"),
    list("-+0123456789"))
_CoreResolver.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
               r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))
_CoreResolver.add_implicit_resolver(
    "tag:yaml.org,2002:null", re.compile(r"^(?:~|null|Null|NULL|)$"), ["~", "n", "N", ""])


def _line(node) -> int:
    return node.start_mark.line + 1


class _PlainConstructor(SafeConstructor):
    """Plain data only; duplicate keys and oversized integers refused."""

    yaml_constructors = {}

    def construct_yaml_int(self, node):
        text = str(node.value)
        if len(text.lstrip("+-")) > MAX_INT_DIGITS:
            raise SpecError(f"line {_line(node)}: integer of {len(text)} digits is too large "
                            f"(at most {MAX_INT_DIGITS} digits)")
        return int(text, 0) if text.startswith(("0o", "0x")) else int(text)

    def construct_yaml_float(self, node):
        text = str(node.value).lower()
        if text.lstrip("+-") == ".inf":
            return float("-inf") if text.startswith("-") else float("inf")
        if text == ".nan":
            return float("nan")
        return float(text)

    def construct_mapping(self, node, deep=False):
        if not isinstance(node, yaml.MappingNode):
            raise SpecError(f"line {_line(node)}: expected a mapping")
        out, first = {}, {}
        for key_node, value_node in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                raise SpecError(f"line {_line(key_node)}: a mapping key must be a plain "
                                "value, not a list or mapping") from None
            if key in first:
                raise SpecError(f"line {_line(key_node)}: duplicate key {str(key)[:60]!r} "
                                f"(first at line {first[key]})")
            first[key] = _line(key_node)
            out[key] = self.construct_object(value_node, deep=deep)
        return out

    def construct_yaml_map(self, node):
        data = {}
        yield data
        data.update(self.construct_mapping(node))

    def construct_undefined(self, node):
        raise SpecError(f"line {_line(node)}: tag {str(node.tag)[:60]} is not accepted "
                        "(only plain YAML data)")


for _tag, _fn in (("null", SafeConstructor.construct_yaml_null),
                  ("bool", SafeConstructor.construct_yaml_bool),
                  ("int", _PlainConstructor.construct_yaml_int),
                  ("float", _PlainConstructor.construct_yaml_float),
                  ("str", SafeConstructor.construct_yaml_str),
                  ("seq", SafeConstructor.construct_yaml_seq),
                  ("map", _PlainConstructor.construct_yaml_map)):
    _PlainConstructor.add_constructor(f"tag:yaml.org,2002:{_tag}", _fn)
_PlainConstructor.add_constructor(None, _PlainConstructor.construct_undefined)


class _Guards(Composer):
    """Composition with caps on depth and node count; no anchors or aliases."""

    def _init_guards(self) -> None:
        Composer.__init__(self)
        _PlainConstructor.__init__(self)
        _CoreResolver.__init__(self)
        self._depth = 0
        self._nodes = 0

    def compose_node(self, parent, index):
        event = self.peek_event()
        if self.check_event(yaml.AliasEvent):
            raise SpecError(f"line {event.start_mark.line + 1}: YAML aliases (*name) are not "
                            "supported in specs; write the values out")
        if getattr(event, "anchor", None):
            raise SpecError(f"line {event.start_mark.line + 1}: YAML anchors (&name) are not "
                            "supported in specs; write the values out")
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise SpecError(f"line {event.start_mark.line + 1}: more than {MAX_NODES} YAML "
                            "values; not a case spec")
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise SpecError(f"line {event.start_mark.line + 1}: nested deeper than "
                            f"{MAX_DEPTH} levels; not a case spec")
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _PyLoader(Reader, Scanner, Parser, _Guards, _PlainConstructor, _CoreResolver):
    """The pure-Python event parser under the guards."""

    def __init__(self, stream):
        Reader.__init__(self, stream)
        Scanner.__init__(self)
        Parser.__init__(self)
        self._init_guards()


try:  # libyaml's event parser (about 10x faster), the same guards composing its events
    from yaml._yaml import CParser

    class _CLoader(_Guards, CParser, _PlainConstructor, _CoreResolver):
        def __init__(self, stream):
            CParser.__init__(self, stream)
            self._init_guards()

    _Loader = _CLoader
except ImportError:  # pragma: no cover - PyYAML without libyaml
    _Loader = _PyLoader


def load_yaml_text(text: str, source: str) -> dict:
    """Parse ``text`` (from ``source``, for messages) into a mapping."""
    if len(text.encode("utf-8", "replace")) > MAX_SPEC_BYTES:
        raise SpecError(f"{source}: file is larger than {MAX_SPEC_BYTES} bytes; not a case spec")
    loader = None
    try:
        loader = _Loader(text)
        data = loader.get_single_data()
    except SpecError as exc:
        raise SpecError(f"{source}: {exc}") from None
    except ConstructorError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}: " if mark else ""
        raise SpecError(f"{source}: {where}{exc.problem} (only plain YAML data is accepted)") \
            from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SpecError(f"{source}: invalid YAML: {where}{problem}") from None
    except (RecursionError, ValueError, OverflowError) as exc:  # belt and braces
        raise SpecError(f"{source}: not a readable case spec ({type(exc).__name__})") from None
    finally:
        if loader is not None:
            loader.dispose()
    if data is None:
        raise SpecError(f"{source}: the file is empty; a case spec is a YAML mapping")
    if not isinstance(data, dict):
        raise SpecError(f"{source}: the top level must be a mapping of spec fields, "
                        f"got {type(data).__name__}")
    return data


try:  # libyaml's emitter: the same text as yaml.safe_dump (its representer), ~4x faster
    _Dumper = yaml.CSafeDumper
except AttributeError:  # pragma: no cover - PyYAML without libyaml
    _Dumper = yaml.SafeDumper


def dump_yaml(data) -> str:
    """Plain data (mappings in their own order) as block YAML, as ``yaml.safe_dump(data,
    sort_keys=False)`` writes it (a results file stores a spec per case, so this is on the
    path of every stored run)."""
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False)


def load_yaml_file(path: str | Path) -> dict:
    """Read and parse a YAML spec file (a regular file, size cap checked before reading)."""
    text = read_regular_text(path, MAX_SPEC_BYTES, strict=True)
    return load_yaml_text(text, str(path))

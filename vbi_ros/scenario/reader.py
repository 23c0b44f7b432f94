"""Bounded reading of YAML input files (scenarios, sweep specs, vehicle presets).

:func:`read_text` reads at most :data:`~vbi_ros.scenario.limits.MAX_FILE_BYTES` of a file and
insists on UTF-8; :func:`bounded_yaml` parses YAML like ``yaml.safe_load`` (the same
resolver and constructors, so the same values) but composes the document itself from the
parser's events, so that it can refuse, with one line and the position:

* more than :data:`~vbi_ros.scenario.limits.MAX_YAML_NODES` nodes, an alias counting as the
  whole value it repeats ("billion laughs" stops at the first alias past the limit);
* nesting deeper than :data:`~vbi_ros.scenario.limits.MAX_YAML_DEPTH` levels (aliases
  included), and an alias to a value that contains it (a recursive document);
* a key given twice in one mapping (YAML says keys are unique; PyYAML keeps the last);
* integers with more than :data:`~vbi_ros.scenario.limits.MAX_INTEGER_DIGITS` digits, and
  values the constructors cannot build (a timestamp on the 45th of a month...).

The events come from libyaml when PyYAML has it (fast), else from PyYAML's own parser.
Every problem is raised as the ``error`` class given, a :class:`~vbi_ros.errors.VbiError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import ComposerError
from yaml.constructor import ConstructorError, SafeConstructor
from yaml.error import Mark
from yaml.events import (
    AliasEvent,
    DocumentEndEvent,
    DocumentStartEvent,
    MappingEndEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceEndEvent,
    SequenceStartEvent,
    StreamEndEvent,
    StreamStartEvent,
)
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.resolver import Resolver

from vbi_ros.errors import ScenarioError, VbiError, shown
from vbi_ros.scenario.limits import (
    MAX_FILE_BYTES,
    MAX_INTEGER_DIGITS,
    MAX_YAML_DEPTH,
    MAX_YAML_NODES,
)

try:  # libyaml's event parser: ~50x faster than the pure-Python one
    from yaml._yaml import CParser as _EventParser  # type: ignore[import-not-found, unused-ignore]
except ImportError:  # pragma: no cover - PyYAML built without libyaml
    _EventParser = None

MERGE_TAG = "tag:yaml.org,2002:merge"
INT_TAG = "tag:yaml.org,2002:int"
MESSAGE_CHARS = 160
"""Longest parser message quoted (they may repeat an anchor name or a piece of the text)."""


def _mib(n: int) -> str:
    return f"{n / (1 << 20):g} MiB"


def read_text(path: str | Path, what: str = "scenario",
              error: type[VbiError] = ScenarioError) -> str:
    """The text of ``path``: at most :data:`MAX_FILE_BYTES` of UTF-8 (a UTF-8 byte-order mark
    is dropped). ``what`` names the kind of file in the messages."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise error(f"{p}: no such {what} file") from None
    except IsADirectoryError:
        raise error(f"{p}: is a folder, not a {what} file") from None
    except OSError as exc:
        raise error(f"{p}: cannot read the {what} file ({exc.strerror or type(exc).__name__})") from None
    if len(data) > MAX_FILE_BYTES:
        raise error(f"{p}: the file is larger than {_mib(MAX_FILE_BYTES)}, the limit for a "
                    f"{what} file")
    return decode(data, str(p), error)


def decode(data: bytes, source: str, error: type[VbiError] = ScenarioError) -> str:
    """``data`` as UTF-8 text, or one line saying why it is not."""
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise error(f"{source}: the file is UTF-16 text; save it as UTF-8")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        byte = data[exc.start:exc.start + 1]
        raise error(f"{source}: not UTF-8 text (byte 0x{byte.hex()} at offset {exc.start}); "
                    "a YAML file must be saved as UTF-8") from None
    if "\x00" in text:
        raise error(f"{source}: the file holds NUL bytes (binary data, or UTF-16/UTF-32 text); "
                    "a YAML file must be UTF-8 text")
    return text


class _Constructor(SafeConstructor):  # type: ignore[misc]
    """``yaml.safe_load``'s constructors; a value they cannot build is a ConstructorError
    with the value's position instead of a bare ValueError."""

    def construct_object(self, node: Node, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep)
        except (ValueError, TypeError, OverflowError, ArithmeticError) as exc:
            raise ConstructorError(None, None, f"cannot build the value {shown(node.value)} "
                                   f"({_cut(str(exc))})", node.start_mark) from None


def _cut(text: str, limit: int = MESSAGE_CHARS) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


class LimitError(Exception):
    """A document breaks one of the limits (message without the source)."""


def _at(mark: Mark | None) -> str:
    return f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""


@dataclass
class _Frame:
    """An open sequence or mapping while composing; ``parent`` and ``slot`` (its key or index
    there) give its path, built only for a message."""

    node: SequenceNode | MappingNode
    parent: _Frame | None = None
    slot: object = None
    key: Node | None = None  # mapping: the key waiting for its value
    keys: dict[tuple[str, str], Mark] = field(default_factory=dict)
    height: int = 1  # levels of the subtree composed so far (this node included)

    @property
    def path(self) -> str:
        parts: list[str] = []
        frame: _Frame | None = self
        while frame is not None and frame.parent is not None:
            slot = frame.slot
            parts.append(f"[{slot}]" if isinstance(slot, int) else f".{slot}")
            frame = frame.parent
        return "".join(reversed(parts)).lstrip(".")


class _Composer:
    """``yaml.composer.Composer`` over an event source, iterative and bounded."""

    def __init__(self, events: Any) -> None:
        self.events = events
        self.resolver = Resolver()
        self.anchors: dict[str, Node] = {}
        self.size: dict[int, int] = {}  # id(node) -> expanded node count
        self.height: dict[int, int] = {}  # id(node) -> expanded nesting levels
        self.open: set[int] = set()
        self.total = 0

    def next(self) -> Any:
        return self.events.get_event()

    def single_node(self) -> Node | None:
        event = self.next()
        assert isinstance(event, StreamStartEvent), event
        document: Node | None = None
        if not self.events.check_event(StreamEndEvent):
            document = self.document()
        if not self.events.check_event(StreamEndEvent):
            event = self.next()
            raise ComposerError(None, None, "expected a single document in the "
                                              "stream, but found another document", event.start_mark)
        self.next()
        return document

    def document(self) -> Node:
        event = self.next()
        assert isinstance(event, DocumentStartEvent), event
        node = self.compose()
        event = self.next()
        assert isinstance(event, DocumentEndEvent), event
        self.anchors = {}
        return node

    def _anchor(self, anchor: str | None, node: Node, event: Any) -> None:
        if anchor is None:
            return
        if anchor in self.anchors:
            first = self.anchors[anchor].start_mark
            raise ComposerError(
                None, None, f"the anchor &{_cut(anchor, 40)} is defined twice (first at line "
                f"{first.line + 1})", event.start_mark)
        self.anchors[anchor] = node

    def _count(self, n: int, depth: int, mark: Mark | None) -> None:
        self.total += n
        if self.total > MAX_YAML_NODES:
            raise LimitError(f"the document has more than {MAX_YAML_NODES} YAML nodes (an "
                             f"alias counts as all the nodes it repeats){_at(mark)}")
        if depth > MAX_YAML_DEPTH:
            raise LimitError(f"lists and mappings nested deeper than {MAX_YAML_DEPTH} levels "
                             f"(aliases included){_at(mark)}")

    def compose(self) -> Node:
        stack: list[_Frame] = []
        while True:
            event = self.next()
            depth = len(stack) + 1
            if isinstance(event, AliasEvent):
                node = self.anchors.get(event.anchor)
                if node is None:
                    raise ComposerError(
                        None, None, f"found undefined alias {shown(event.anchor, 40)}", event.start_mark)
                if id(node) in self.open:
                    raise LimitError(f"the alias *{_cut(str(event.anchor), 40)} refers to a value "
                                     f"that contains it (a recursive document){_at(event.start_mark)}")
                self._count(self.size[id(node)], len(stack) + self.height[id(node)], event.start_mark)
                child_height = self.height[id(node)]
            elif isinstance(event, ScalarEvent):
                tag = event.tag
                if tag is None or tag == "!":
                    tag = self.resolver.resolve(ScalarNode, event.value, event.implicit)
                if tag == INT_TAG and len(event.value) > MAX_INTEGER_DIGITS:
                    raise LimitError(f"an integer with more than {MAX_INTEGER_DIGITS} digits"
                                     f"{_at(event.start_mark)}")
                node = ScalarNode(tag, event.value, event.start_mark, event.end_mark, style=event.style)
                self._anchor(event.anchor, node, event)
                self._count(1, depth, event.start_mark)
                self.size[id(node)] = 1
                self.height[id(node)] = child_height = 1
            elif isinstance(event, (SequenceStartEvent, MappingStartEvent)):
                tag = event.tag
                if isinstance(event, SequenceStartEvent):
                    if tag is None or tag == "!":
                        tag = self.resolver.resolve(SequenceNode, None, event.implicit)
                    node = SequenceNode(tag, [], event.start_mark, None, flow_style=event.flow_style)
                else:
                    if tag is None or tag == "!":
                        tag = self.resolver.resolve(MappingNode, None, event.implicit)
                    node = MappingNode(tag, [], event.start_mark, None, flow_style=event.flow_style)
                self._anchor(event.anchor, node, event)
                self._count(1, depth, event.start_mark)
                parent = stack[-1] if stack else None
                slot = self._slot(parent)
                self._attach(stack, node)
                self.open.add(id(node))
                stack.append(_Frame(node, parent, slot))
                self.size[id(node)] = self.total  # start; the size is the difference at the end
                continue
            elif isinstance(event, (SequenceEndEvent, MappingEndEvent)):
                frame = stack.pop()
                node = frame.node
                node.end_mark = event.end_mark
                self.open.discard(id(node))
                self.size[id(node)] = self.total - self.size[id(node)] + 1
                self.height[id(node)] = frame.height
                if stack:
                    stack[-1].height = max(stack[-1].height, frame.height + 1)
                    continue
                return node
            else:  # pragma: no cover - the parser guarantees the event order
                raise ComposerError(None, None, f"unexpected {type(event).__name__}",
                                                  getattr(event, "start_mark", None))
            if not stack:
                return node
            self._attach(stack, node)
            stack[-1].height = max(stack[-1].height, child_height + 1)

    @staticmethod
    def _slot(frame: _Frame | None) -> object:
        """Where the next child of ``frame`` goes: its index, or its key's text."""
        if frame is None:
            return None
        if isinstance(frame.node, SequenceNode):
            return len(frame.node.value)
        if frame.key is None:
            return "?"  # a collection used as a key
        return frame.key.value if isinstance(frame.key, ScalarNode) else "?"

    def _attach(self, stack: list[_Frame], node: Node) -> None:
        if not stack:
            return
        frame = stack[-1]
        if isinstance(frame.node, SequenceNode):
            frame.node.value.append(node)
            return
        if frame.key is None:
            frame.key = node
            if isinstance(node, ScalarNode) and node.tag != MERGE_TAG:
                ident = (node.tag, node.value)
                first = frame.keys.get(ident)
                if first is not None:
                    where = f"{frame.path}.{node.value}" if frame.path else str(node.value)
                    raise LimitError(f"{_cut(where, 80)}: the key is given twice (at line "
                                     f"{first.line + 1}, and again{_at(node.start_mark)}); "
                                     "give each key once")
                frame.keys[ident] = node.start_mark
            return
        frame.node.value.append((frame.key, node))
        frame.key = None


def _events(text: str) -> Any:
    if _EventParser is not None:
        return _EventParser(text)
    return yaml.SafeLoader(text)  # pragma: no cover


def bounded_yaml(text: str, source: str, error: type[VbiError] = ScenarioError) -> Any:
    """Parse YAML ``text`` like ``yaml.safe_load`` within the limits of this module; any
    problem is one line ``source: ...`` raised as ``error``."""
    if len(text) > MAX_FILE_BYTES:
        raise error(f"{source}: the text is larger than {_mib(MAX_FILE_BYTES)}, the limit for "
                    "a YAML input")
    try:
        events = _events(text)
        try:
            node = _Composer(events).single_node()
        finally:
            events.dispose()
        if node is None:
            return None
        return _Constructor().construct_document(node)
    except LimitError as exc:
        raise error(f"{source}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or (str(exc).splitlines() or [type(exc).__name__])[0]
        raise error(f"{source}: not valid YAML{_at(mark)}: {_cut(str(problem))}") from None
    except (UnicodeError, ValueError, TypeError, RecursionError, MemoryError) as exc:
        raise error(f"{source}: not valid YAML: {_cut(str(exc) or type(exc).__name__)}") from None

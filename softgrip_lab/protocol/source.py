"""Load a YAML protocol as plain data, remembering the line and column every value came from."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, cast

import yaml
from yaml.constructor import SafeConstructor
from yaml.error import Mark
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.reader import ReaderError

from softgrip_lab.core.errors import Problem, ValidationFailed
from softgrip_lab.core.userfile import MAX_BYTES

MAX_DEPTH = 50
MAX_NODES = 200_000

Loc = tuple[str | int, ...]
Pos = tuple[int, int]

_YAML = "tag:yaml.org,2002:"
_MERGE = _YAML + "merge"
_STR = _YAML + "str"
_NULL = _YAML + "null"
_SCALAR_TAGS = frozenset(_YAML + t for t in ("str", "int", "float", "bool", "null", "merge"))
_KIND_TAGS: dict[type[Node], frozenset[str]] = {
    ScalarNode: _SCALAR_TAGS,
    SequenceNode: frozenset({_YAML + "seq"}),
    MappingNode: frozenset({_YAML + "map"}),
}
_STANDARD_TAGS = _SCALAR_TAGS | frozenset(
    _YAML + t for t in ("seq", "map", "binary", "timestamp", "set", "omap", "pairs", "value")
)
# Dates and '=' stay plain strings: pydantic parses date fields itself, and a str field given
# an unquoted date must not receive a datetime.
_UNRESOLVED = frozenset({_YAML + "timestamp", _YAML + "value"})


class _Refused(yaml.MarkedYAMLError):
    """A limit hit while composing; its ``problem`` is the whole message."""


@dataclass(frozen=True)
class _Alias:
    """A use of ``*anchor``: the composer shares the target node, this keeps the use's position."""

    target: Node
    anchor: str
    start_mark: Mark


class _ProtocolLoader(yaml.SafeLoader):
    """SafeLoader that bounds nesting and node count while composing and records alias uses."""

    # PyYAML keeps its resolvers on the class (add_implicit_resolver is a classmethod); the stub
    # declares them as an instance variable.
    yaml_implicit_resolvers: ClassVar[  # type: ignore[misc]
        dict[str | None, list[tuple[str, re.Pattern[str]]]]
    ] = {
        first: [(tag, rx) for tag, rx in resolvers if tag not in _UNRESOLVED]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._composed = 0

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        """Compose one node, refusing documents too deep or too large to build safely."""
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            target = super().compose_node(parent, index)
            # The parser gives every alias event its anchor and a pure-Python mark, and the
            # composer resolves it to the anchored node or raises.
            assert target is not None and event.anchor is not None
            assert isinstance(event.start_mark, Mark)
            return _Alias(target, event.anchor, event.start_mark)  # type: ignore[return-value]
        self._composed += 1
        mark = event.start_mark
        # The composer recurses once per level: stop before Python's recursion limit does.
        if self._depth >= MAX_DEPTH:
            raise _Refused(problem=f"nesting is deeper than {MAX_DEPTH} levels", problem_mark=mark)
        if self._composed > MAX_NODES:
            raise _Refused(
                problem=f"too many YAML nodes (more than {MAX_NODES})", problem_mark=mark
            )
        self._depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _Abort(Exception):
    """The alias-expanded node budget ran out; building stops at once."""


class _Unreadable(Exception):
    """An explicitly tagged scalar that its constructor rejects (``!!int abc``)."""


def _pos(mark: Mark | None) -> Pos:
    return (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)


def _show_tag(tag: str) -> str:
    return "!!" + tag.removeprefix(_YAML) if tag.startswith(_YAML) else tag


def _tag_message(tag: str) -> str:
    if tag in _STANDARD_TAGS:
        return (
            f"YAML tag '{_show_tag(tag)}' is not supported here; "
            "write a plain string, number, list or mapping"
        )
    return f"YAML tag '{_show_tag(tag)}' is not allowed: protocols are data, not code"


def _is_merge(node: Node | _Alias) -> bool:
    return isinstance(node, ScalarNode) and node.tag == _MERGE


_KEY_KINDS = {bool: "a boolean", type(None): "null", int: "a number", float: "a number"}


class _Builder:
    """Turns a composed node graph into plain data, recording positions and problems."""

    def __init__(self) -> None:
        self.values: dict[Loc, Pos] = {}
        self.keys: dict[Loc, Pos] = {}
        self.problems: list[tuple[Pos, str]] = []
        self._visited = 0
        self._active: set[int] = set()
        self._aliases: list[Pos] = []
        self._scalars = SafeConstructor()

    def build(self, node: Node | _Alias, loc: Loc, depth: int) -> Any:
        """Plain data for ``node`` placed at ``loc``; problems are recorded, not raised."""
        if isinstance(node, _Alias):
            return self._follow(node, loc, depth)
        self._visit(node)
        self.values[loc] = _pos(node.start_mark)
        if depth > MAX_DEPTH:
            return self._refuse(node, f"nesting is deeper than {MAX_DEPTH} levels")
        if node.tag not in _KIND_TAGS[type(node)]:
            return self._refuse(node, _tag_message(node.tag))
        if isinstance(node, ScalarNode):
            return self._scalar(node)
        self._active.add(id(node))
        try:
            if isinstance(node, SequenceNode):
                return [
                    self.build(item, loc + (i,), depth + 1) for i, item in enumerate(node.value)
                ]
            # The tag check above admits only the three kinds of _KIND_TAGS.
            return self._mapping(cast(MappingNode, node), loc, depth)
        finally:
            self._active.discard(id(node))

    def _refuse(self, node: Node | _Alias, message: str) -> Any:
        """Record a problem at ``node``; the refused value becomes ``None``."""
        self.problems.append((_pos(node.start_mark), message))
        return None

    def _visit(self, node: Node) -> None:
        self._visited += 1
        if self._visited > MAX_NODES:
            # The outermost alias being expanded is the one the author wrote in the document body.
            pos = self._aliases[0] if self._aliases else _pos(node.start_mark)
            message = f"too many YAML nodes after alias expansion (more than {MAX_NODES})"
            self.problems.append((pos, f"{message}; aliases repeat the data they refer to"))
            raise _Abort

    def _follow(self, alias: _Alias, loc: Loc, depth: int) -> Any:
        if id(alias.target) in self._active:
            self.values[loc] = _pos(alias.start_mark)
            message = f"alias '*{alias.anchor}' is used inside its own anchor; data cannot loop"
            return self._refuse(alias, message)
        self._aliases.append(_pos(alias.start_mark))
        try:
            value = self.build(alias.target, loc, depth)
        finally:
            self._aliases.pop()
        self.values[loc] = _pos(alias.start_mark)
        return value

    def _scalar(self, node: ScalarNode) -> Any:
        try:
            return self._construct(node)
        except _Unreadable:
            return self._refuse(node, f"cannot read {node.value[:40]!r} as {_show_tag(node.tag)}")

    def _construct(self, node: ScalarNode) -> Any:
        if node.tag == _STR:  # the common case, and what alias bombs repeat: keep it cheap
            return node.value
        construct = SafeConstructor.yaml_constructors.get(node.tag)
        if construct is None:  # only '<<' used as a value gets here
            return node.value
        try:
            return construct(self._scalars, node)
        # Constructors of explicitly tagged scalars raise assorted built-in errors on bad text.
        except (ValueError, KeyError, IndexError, TypeError, yaml.YAMLError) as exc:
            raise _Unreadable from exc

    def _key(self, node: Node | _Alias) -> str | None:
        target = node.target if isinstance(node, _Alias) else node
        self._visit(target)
        if not isinstance(target, ScalarNode):
            return self._refuse(node, "mapping keys must be plain names, not lists or mappings")
        if target.tag not in _SCALAR_TAGS:
            return self._refuse(node, _tag_message(target.tag))
        try:
            key = self._construct(target)
        except _Unreadable:
            return self._refuse(node, f"cannot read key {target.value[:40]!r}")
        if isinstance(key, str):
            return key
        message = (
            f"mapping key '{target.value}' is read as "
            f"{_KEY_KINDS.get(type(key), type(key).__name__)}; quote it to use it as a name"
        )
        return self._refuse(node, message)

    def _mapping(self, node: MappingNode, loc: Loc, depth: int) -> dict[str, Any]:
        result: dict[str, Any] = {}
        first_line: dict[str, int] = {}
        merges = [value for key, value in node.value if _is_merge(key)]
        for key_node, value_node in node.value:
            key = None if _is_merge(key_node) else self._key(key_node)
            if key is None:
                continue
            if key in first_line:
                self._refuse(key_node, f"duplicate key '{key}' (first at line {first_line[key]})")
                continue
            first_line[key] = _pos(key_node.start_mark)[0]
            result[key] = self._entry(key_node, value_node, (*loc, key), depth)
        # Merged entries never override explicit ones, and earlier merge sources win (YAML 1.1).
        for key_node, value_node in self._merged(merges, {id(node)}):
            key = self._key(key_node)
            if key is not None and key not in result:
                result[key] = self._entry(key_node, value_node, (*loc, key), depth)
        return result

    def _entry(self, key_node: Node, value_node: Node, loc: Loc, depth: int) -> Any:
        self.keys[loc] = _pos(key_node.start_mark)
        return self.build(value_node, loc, depth + 1)

    def _merged(self, merges: list[Node], seen: set[int]) -> list[tuple[Node, Node]]:
        """Entries that ``<<`` merge keys bring in, highest priority first."""
        pairs: list[tuple[Node, Node]] = []
        for source in (s for merge in merges for s in self._merge_sources(merge)):
            if id(source) in seen or id(source) in self._active:
                self._refuse(source, "a '<<' merge includes the mapping it is part of")
                continue
            self._visit(source)
            pairs += [(k, v) for k, v in source.value if not _is_merge(k)]
            nested = [v for k, v in source.value if _is_merge(k)]
            pairs += self._merged(nested, seen | {id(source)})
        return pairs

    def _merge_sources(self, merge: Node | _Alias) -> list[MappingNode]:
        node = merge.target if isinstance(merge, _Alias) else merge
        items = node.value if isinstance(node, SequenceNode) else [merge]
        sources = [item.target if isinstance(item, _Alias) else item for item in items]
        if all(isinstance(s, MappingNode) and s.tag == _YAML + "map" for s in sources):
            return cast(list[MappingNode], sources)
        self._refuse(
            merge, "a '<<' merge needs a mapping or a list of mappings, e.g. '<<: *defaults'"
        )
        return []


@dataclass(frozen=True)
class StepOrigin:
    """Where a step that a ``repeat:`` block wrote out comes from: its place in the file
    (``steps[2].repeat.steps[1]``) and the cycles of its blocks, outermost first."""

    label: str
    cycles: tuple[int, ...]


@dataclass(frozen=True)
class SourceDoc:
    """A loaded YAML file: its plain data plus where each value and each mapping key starts."""

    data: dict[str, Any]
    path: str
    text: str
    value_positions: Mapping[Loc, Pos] = field(repr=False, default_factory=dict)
    key_positions: Mapping[Loc, Pos] = field(repr=False, default_factory=dict)
    origins: Mapping[int, StepOrigin] = field(repr=False, default_factory=dict)
    """Steps written out from ``repeat:`` blocks, by their index in ``data["steps"]``."""

    def locate(self, loc: Sequence[str | int], key: bool = False) -> Pos:
        """1-based ``(line, col)`` of ``loc``, else of its deepest existing prefix.

        With ``key=True`` the position of the mapping key naming the last element, when present.
        """
        loc = tuple(loc)
        if key and loc in self.key_positions:
            return self.key_positions[loc]
        for end in range(len(loc), -1, -1):
            pos = self.value_positions.get(loc[:end])
            if pos is not None:
                return pos
        return (1, 1)

    def problem(self, loc: Sequence[str | int], message: str, key: bool = False) -> Problem:
        """A :class:`Problem` in this file, located with :meth:`locate`."""
        return Problem(self.path, *self.locate(loc, key), message)


def _syntax_message(exc: yaml.MarkedYAMLError, text: str) -> str:
    start, here = exc.context_mark, exc.problem_mark
    problem = (exc.problem or "invalid YAML").removeprefix("but ")
    message = f"YAML syntax error: {problem}"
    if exc.context:
        at = f" at line {start.line + 1}" if start and here and start.line != here.line else ""
        message += f" ({exc.context}{at})"
    if here is not None and text[here.index : here.index + 1] == "\t":
        message += "; use spaces, not tabs"
    return message


def _line_col(text: str, index: int) -> Pos:
    line = text.count("\n", 0, index) + 1
    return (line, index - (text.rfind("\n", 0, index) + 1) + 1)


def _compose(text: str, path: str) -> Node | None:
    try:
        return yaml.compose(text, Loader=_ProtocolLoader)
    except yaml.MarkedYAMLError as exc:
        refused = exc.problem if isinstance(exc, _Refused) else None
        message = refused if refused is not None else _syntax_message(exc, text)
        problem = Problem(path, *_pos(exc.problem_mark or exc.context_mark), message)
    except ReaderError as exc:
        message = f"YAML syntax error: character #x{exc.character:04x} is not allowed"
        problem = Problem(path, *_line_col(text, exc.position), message)
    except yaml.YAMLError as exc:
        problem = Problem(path, 1, 1, f"YAML syntax error: {exc}")
    raise ValidationFailed([problem])


def _check_size(text: str, path: str) -> None:
    if len(text) <= MAX_BYTES // 4:  # UTF-8 needs at most 4 bytes per character
        return
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > MAX_BYTES:
        message = f"file is {size} bytes; the limit is {MAX_BYTES} bytes"
        raise ValidationFailed([Problem(path, 1, 1, message)])


def _root_problem(root: Node | None) -> tuple[Pos, str] | None:
    if root is None or (isinstance(root, ScalarNode) and root.tag == _NULL and not root.value):
        return (1, 1), "the file is empty; expected a mapping"
    if isinstance(root, MappingNode):
        return None
    found = "a list" if isinstance(root, SequenceNode) else f"the single value {root.value[:40]!r}"
    where = _pos(root.start_mark)
    return where, f"the top level must be a mapping of 'name: value' entries, not {found}"


def load_yaml(text: str, path: str) -> SourceDoc:
    """Parse protocol YAML safely into plain data with positions; raise ``ValidationFailed``."""
    _check_size(text, path)
    root = _compose(text, path)
    builder = _Builder()
    data: Any = None
    try:
        data = builder.build(root, (), 1) if root is not None else None
    except _Abort:
        pass  # the budget problem is recorded; the partial data is never returned
    found = dict.fromkeys(builder.problems)  # aliases can repeat one problem many times
    top = _root_problem(root)
    if top is not None:
        found[top] = None
    if found:
        ordered = sorted(found, key=lambda item: item[0])
        raise ValidationFailed([Problem(path, *pos, message) for pos, message in ordered])
    return SourceDoc(data, path, text, builder.values, builder.keys)

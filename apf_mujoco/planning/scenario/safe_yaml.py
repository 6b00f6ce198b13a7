"""The hardened YAML reader of scenario files: pre-scan, limits, strict parsing.

A document is first walked as a stream of events, building nothing
(:func:`_prescan`): an unknown top-level key, a list or mapping of too many
items, too deep a nesting, a recursive alias or a document too large once its
aliases are counted as what they repeat (an "alias bomb") is rejected there.
Only then is it parsed, by a strict safe loader: duplicate keys are an error,
``1e3`` is a float, and a value PyYAML's constructors choke on is a YAML error
at its node. YAML is read by libyaml (``yaml.CSafeLoader``) when PyYAML has it,
the pure-Python loader otherwise; both read the same documents.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

from apf_mujoco.planning.scenario.errors import (
    ScenarioError,
    _join,
    _key_text,
    _line_column,
    _one_line,
    _short,
)
from apf_mujoco.planning.scenario.limits import (
    _TOP_OPTIONAL,
    _TOP_REQUIRED,
    MAX_YAML_ITEMS,
    MAX_YAML_NESTING,
    MAX_YAML_VALUES,
    _int_digit_limit,
    _too_many_digits,
)


class _StrictConstruction:
    """For a PyYAML safe loader: duplicate keys are an error and ``1e3`` is a float.

    PyYAML follows YAML 1.1, where a float needs a dot; JSON writers emit ``1e-05``.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[tuple[str, str]] = set()
        for key_node, _ in node.value if isinstance(node, yaml.MappingNode) else ():
            if isinstance(key_node, yaml.ScalarNode) and key_node.tag != "tag:yaml.org,2002:merge":
                key = (key_node.tag, key_node.value)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        f"found duplicate key {_short(key_node.value)}",
                        key_node.start_mark,
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)  # type: ignore[misc]

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        """PyYAML's, but a value its constructors choke on (``!!timestamp x`` raises
        AttributeError, ``!!bool x`` KeyError, a 5000-digit int ValueError) is a
        ConstructorError at the node, like every other YAML error."""
        try:
            return super().construct_object(node, deep=deep)  # type: ignore[misc]
        except yaml.YAMLError:
            raise
        except (ArithmeticError, AttributeError, LookupError, TypeError, ValueError) as err:
            kind = str(node.tag).rsplit(":", 1)[-1]
            value = f" {_short(node.value)}" if isinstance(node, yaml.ScalarNode) else ""
            plain = isinstance(err, (ArithmeticError, ValueError)) and str(err)
            why = _one_line(str(err)) if plain else f"not a valid {kind}"
            raise yaml.constructor.ConstructorError(
                None, None, f"cannot parse {kind}{value}: {why}", node.start_mark
            ) from None


class _PyStrictLoader(_StrictConstruction, yaml.SafeLoader):
    """The strict loader in pure Python."""


_StrictLoader: type[Any] = _PyStrictLoader
if getattr(yaml, "__with_libyaml__", False):

    class _CStrictLoader(_StrictConstruction, yaml.CSafeLoader):  # type: ignore[misc]
        """The strict loader on libyaml: the same documents, several times faster."""

    _StrictLoader = _CStrictLoader

for _loader in {_PyStrictLoader, _StrictLoader}:
    _loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
        list("-+0123456789"),
    )

#: Characters YAML allows nowhere in a stream (the readers of PyYAML and libyaml).
_YAML_NON_PRINTABLE = re.compile(
    "[^\x09\x0a\x0d\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]"
)


def _where(mark: Any) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}"


class _Frame:
    """An open list or mapping while :func:`_prescan` walks the events."""

    __slots__ = ("anchor", "field", "is_map", "items", "key_next", "start", "value_field")

    def __init__(self, field: str, is_map: bool, start: int, anchor: str | None) -> None:
        self.field = field
        self.is_map = is_map
        self.start = start  # values counted before this one
        self.anchor = anchor
        self.items = 0
        self.key_next = True
        self.value_field = field


def _prescan(loader: Any, source: str) -> None:
    """Walk a YAML document's events once, building nothing, and reject early what
    would make loading or checking it expensive.

    Rejected, each naming the field: an unknown top-level key (before its value
    is read); a list or mapping of more than MAX_YAML_ITEMS items; nesting deeper
    than MAX_YAML_NESTING; an alias inside the node it refers to; a document of
    more than MAX_YAML_VALUES values, every alias counting as the values it
    repeats (an alias bomb stops here after a few hundred events). Memory: one
    number per anchor and one frame per open collection.
    """
    _Prescan(loader, source).walk()


class _Prescan:
    """One walk of :func:`_prescan`: the values counted so far, the anchors, the open
    collections; one method for each kind of event."""

    def __init__(self, loader: Any, source: str) -> None:
        self.loader = loader
        self.source = source
        self.allowed = (*_TOP_REQUIRED, *_TOP_OPTIONAL)
        self.digit_limit = _int_digit_limit()
        self.values = 0
        self.sizes: dict[str, int] = {}  # anchor -> the values it stands for
        self.unfinished: set[str] = set()  # anchors of open collections
        self.stack: list[_Frame] = []

    def walk(self) -> None:
        loader = self.loader
        while loader.check_event():
            event = loader.get_event()
            if isinstance(event, yaml.CollectionEndEvent):
                frame = self.stack.pop()
                if frame.anchor is not None:
                    self.sizes[frame.anchor] = self.values - frame.start
                    self.unfinished.discard(frame.anchor)
            elif isinstance(event, yaml.DocumentStartEvent):
                self.sizes.clear()
                self.unfinished.clear()
            elif isinstance(event, yaml.NodeEvent):
                self.node(event)

    def node(self, event: yaml.NodeEvent) -> None:
        """A scalar, alias or the start of a list or mapping."""
        field, is_key = self.place(event) if self.stack else ("", False)
        if isinstance(event, yaml.AliasEvent):
            self.alias(event, field)
            return
        if not is_key and isinstance(event, yaml.ScalarEvent) and not event.style:
            _check_yaml11_number(self.loader, event, self.source, field)
        limit = self.digit_limit
        if limit and isinstance(event, yaml.ScalarEvent) and len(event.value) > limit:
            owner = self.stack[-1].field if is_key else field
            _check_int_digits(self.loader, event, self.source, owner, is_key)
        self.values += 1
        if self.values > MAX_YAML_VALUES:
            raise ScenarioError(
                self.source,
                "",
                f"document too large: more than {MAX_YAML_VALUES} values "
                f"(at {_where(event.start_mark)})",
            )
        if isinstance(event, yaml.CollectionStartEvent):
            self.open(event, field)
        elif event.anchor is not None:
            self.sizes[event.anchor] = 1

    def place(self, event: yaml.NodeEvent) -> tuple[str, bool]:
        """The field of an event inside the innermost open collection, and whether it
        is a mapping's key; counts the collection's items."""
        parent = self.stack[-1]
        is_key = False
        if not parent.is_map:
            field = f"{parent.field}[{parent.items}]"
            parent.items += 1
        elif parent.key_next:
            is_key = True
            parent.items += 1
            field = self.key(parent, event)
        else:
            field = parent.value_field
        if parent.is_map:
            parent.key_next = not parent.key_next
        if parent.items > MAX_YAML_ITEMS:
            raise ScenarioError(
                self.source,
                parent.field,
                f"too many items: more than {MAX_YAML_ITEMS} (at {_where(event.start_mark)})",
            )
        return field, is_key

    def key(self, parent: _Frame, event: yaml.NodeEvent) -> str:
        """The field a mapping's key names; an unknown top-level key is an error."""
        is_scalar = isinstance(event, yaml.ScalarEvent)
        key = _key_text(event.value) if is_scalar else "?"
        parent.value_field = field = _join(parent.field, key)
        merge = is_scalar and event.implicit[0] and event.value == "<<"
        if len(self.stack) == 1 and is_scalar and not merge and event.value not in self.allowed:
            raise ScenarioError(
                self.source, field, f"unknown key (allowed: {', '.join(self.allowed)})"
            )
        return field

    def alias(self, event: yaml.AliasEvent, field: str) -> None:
        """An alias counts as the values its anchor stands for."""
        if event.anchor in self.unfinished:
            raise ScenarioError(
                self.source,
                field,
                f"alias *{_key_text(event.anchor)} at {_where(event.start_mark)} is inside "
                "the node it refers to (a recursive alias)",
            )
        self.values += self.sizes.get(event.anchor, 1)  # an undefined one: the composer says so
        if self.values > MAX_YAML_VALUES:
            raise ScenarioError(
                self.source,
                field,
                f"alias *{_key_text(event.anchor)} at {_where(event.start_mark)} expands the "
                f"document beyond {MAX_YAML_VALUES} values (aliases count as the values "
                "they repeat)",
            )

    def open(self, event: yaml.CollectionStartEvent, field: str) -> None:
        """The start of a list or mapping: a new frame, unless nested too deeply."""
        if len(self.stack) >= MAX_YAML_NESTING:
            raise ScenarioError(
                self.source,
                field,
                f"nested too deeply: more than {MAX_YAML_NESTING} levels "
                f"(at {_where(event.start_mark)})",
            )
        is_map = isinstance(event, yaml.MappingStartEvent)
        self.stack.append(_Frame(field, is_map, self.values - 1, event.anchor))
        if event.anchor is not None:
            self.unfinished.add(event.anchor)


_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"

#: Plain scalars that are numbers only in YAML 1.1, which PyYAML reads: base 60
#: (``1:30`` is 90), a leading zero (``017`` is octal 15), binary (``0b101``)
#: and digit groups (``1_000``). YAML 1.2 and JSON read them as text or as
#: other numbers, so another reader of the same file would see something else.
_YAML11_ONLY_NUMBER = re.compile(r"[-+]?(?:.*[:_].*|0[0-9].*|0b.*)")


def _check_yaml11_number(loader: Any, event: yaml.ScalarEvent, source: str, field: str) -> None:
    """A plain scalar that only YAML 1.1 reads as a number (:data:`_YAML11_ONLY_NUMBER`):
    an error naming its field, instead of a value other readers would not see."""
    value = event.value
    if not value or value[-1] not in "0123456789" or not _YAML11_ONLY_NUMBER.fullmatch(value):
        return
    tag = loader.resolve(yaml.ScalarNode, value, event.implicit)
    grouped = ":" in value or "_" in value
    if not (tag == _INT_TAG or (tag == _FLOAT_TAG and grouped)):
        return  # a float with a leading zero (017.5) is the same number in YAML 1.2
    raise ScenarioError(
        source,
        field,
        f"{value} is a number only in YAML 1.1 (base 60, octal, binary or digit groups), "
        "which YAML 1.2 and JSON read otherwise; write it as a plain decimal number "
        f"(or quote it if it is text), at {_where(event.start_mark)}",
    )


def _check_int_digits(
    loader: Any, event: yaml.ScalarEvent, source: str, field: str, key: bool
) -> None:
    """A scalar longer than Python's digit limit: if an integer, an error naming its
    field (Python's own error names none, and gives advice meant for programmers)."""
    tag = event.tag
    if tag is None or tag == "!":
        tag = loader.resolve(yaml.ScalarNode, event.value, event.implicit)
    digits = _too_many_digits(event.value) if tag == _INT_TAG else 0
    if digits:
        if key:
            what = f"a key of {field}" if field else "a top-level key"
        else:
            what = f"{field}" if field else "the document"
        raise ScenarioError(
            source,
            "",
            f"YAML error at {_where(event.start_mark)}: cannot parse {what}: an integer "
            f"of {digits} digits, more than the {_int_digit_limit()} an integer may have",
        )


def _parse_yaml(text: str, source: str, loader_class: type[Any] | None = None) -> object:
    """The data of a YAML document, after :func:`_prescan` found it bounded."""
    bad = _YAML_NON_PRINTABLE.search(text)
    if bad is not None:
        line, column = _line_column(text, bad.start())
        raise ScenarioError(
            source,
            "",
            f"YAML syntax error at line {line}, column {column}: "
            f"character U+{ord(bad.group()):04X} is not allowed (a control character)",
        )
    loader_class = loader_class or _StrictLoader
    scan = loader_class(text)
    try:
        _prescan(scan, source)
    finally:
        scan.dispose()
    loader = loader_class(text)
    try:
        return loader.get_single_data()
    except yaml.YAMLError:
        raise
    except (ArithmeticError, AttributeError, LookupError, TypeError, ValueError) as err:
        # a constructor choking inside a collection's generator, past construct_object
        problem = _one_line(str(err)) or type(err).__name__
        raise ScenarioError(source, "", f"YAML error: cannot parse: {problem}") from None
    finally:
        loader.dispose()


def _yaml_problem(err: yaml.YAMLError) -> str:
    mark = getattr(err, "problem_mark", None)
    problem = getattr(err, "problem", None) or str(err)
    where = f" at {_where(mark)}" if mark is not None else ""
    kind = (
        "YAML error" if isinstance(err, yaml.constructor.ConstructorError) else "YAML syntax error"
    )
    return f"{kind}{where}: {_one_line(problem)}"

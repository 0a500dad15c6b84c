"""A small schema for the files a user gives: scene files (TOML) and saved results (JSON).

A schema is made of :class:`Spec` values (:class:`Number`, :class:`Whole`, :class:`Text`,
:class:`Flag`, :class:`Array`, :class:`Table`, :class:`Either`, :class:`Nullable`); its
``check(value, where)`` returns the value checked and normalised (arrays as tuples, numbers as
floats) or raises :class:`SchemaError`, one sentence that names the field, the type wanted and
the type found. :func:`check_shape` first bounds the nesting and the number of values of a
whole document, so that no check recurses deeply or walks a huge file. Only the standard
library, so that the command line may import it before its slow imports.
"""

from __future__ import annotations

import contextvars
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "MAX_DEPTH",
    "MAX_VALUES",
    "MAX_ITEMS",
    "SchemaError",
    "Spec",
    "Number",
    "Whole",
    "Text",
    "Flag",
    "Array",
    "Table",
    "Either",
    "Nullable",
    "Field",
    "check_shape",
    "check_document",
    "found",
]

MAX_DEPTH = 16  # arrays and tables inside one another; a result.json needs 6
MAX_VALUES = 20_000_000  # values in a whole document (about 200 MB of JSON numbers)
MAX_ITEMS = 2_000_000  # items of one array unless its spec says otherwise


# What the file's format calls a mapping in messages: "table" (TOML), "object" (JSON).
_TABLE_WORD = contextvars.ContextVar("table_word", default="table")


class SchemaError(ValueError):
    """A value of a file that does not fit its schema; the message is one sentence without the
    file's name (the reader puts it first)."""


def _a(word: str) -> str:
    return f"an {word}" if word[0] in "aeiou" else f"a {word}"


def found(value: Any) -> str:
    """What a value is, in words, for "got ...": "a string ('abc')", "an array of 3 items"."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, int):
        return f"an integer ({_shown(value)})"
    if isinstance(value, float):
        return f"a number ({value!r})"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"a string ({shown!r})"
    if isinstance(value, list | tuple):
        return f"an array of {len(value)} item{'s' * (len(value) != 1)}"
    if isinstance(value, dict):
        return _a(_TABLE_WORD.get())
    return f"a {type(value).__name__} value"  # a TOML date or time


def _shown(number: int | float) -> str:
    """A number as the message shows it: at most 40 characters."""
    text = repr(number)
    return text if len(text) <= 40 else f"{text[:20]}... ({len(text)} digits)"


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


class Spec:
    """One field's allowed values: ``wanted`` says them in words ("a number in [0, 100] m")."""

    wanted: str = "a value"

    def check(self, value: Any, where: str) -> Any:  # pragma: no cover - every spec overrides it
        raise NotImplementedError

    def refuse(self, value: Any, where: str, wanted: str | None = None) -> SchemaError:
        return SchemaError(f"{where or 'it'} must be {wanted or self.wanted}, got {found(value)}")


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass
class Number(Spec):
    """A number (an int or a float); ``kind`` (:func:`abc_traj.io.inputs.real`) bounds it and
    refuses NaN and ±inf; without one any number passes, NaN and ±inf included (figures of a
    result that only are shown)."""

    kind: Callable | None = None

    def __post_init__(self) -> None:
        if self.kind is None:
            self.wanted = "a number"
        elif self.kind.allowed.startswith("any finite"):
            self.wanted = "a finite number"
        else:
            self.wanted = f"a number in {self.kind.allowed}"

    def check(self, value: Any, where: str) -> float:
        if not _is_number(value):
            raise self.refuse(value, where)
        number = float(value) if not isinstance(value, int) or abs(value) < 2**1023 else math.inf
        if self.kind is not None and not self.kind.contains(number):
            raise SchemaError(f"{where} must be {self.wanted}, got {_shown(value)}")
        return number


@dataclass
class Whole(Spec):
    """A whole number in the range of ``kind`` (:func:`abc_traj.io.inputs.whole`); a float of
    whole value (2e4) counts, as on the command line."""

    kind: Callable

    def __post_init__(self) -> None:
        self.wanted = f"a whole number from {self.kind.allowed}"

    def check(self, value: Any, where: str) -> int:
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            value = int(value)
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.refuse(value, where)
        if not self.kind.contains(value):
            raise SchemaError(f"{where} must be {self.wanted}, got {_shown(value)}")
        return value


@dataclass
class Text(Spec):
    """A string, one of ``choices`` when they are given (a callable gives them when checked, for
    registries that grow), at most ``max_length`` characters."""

    choices: Sequence[str] | Callable[[], Sequence[str]] | None = None
    max_length: int = 4096

    def __post_init__(self) -> None:
        self.wanted = "a string" if self.choices is None else "one of the strings"

    def _choices(self) -> Sequence[str] | None:
        return self.choices() if callable(self.choices) else self.choices

    def check(self, value: Any, where: str) -> str:
        choices = self._choices()
        wanted = self.wanted if choices is None else f"one of {', '.join(map(repr, choices))}"
        if not isinstance(value, str):
            raise self.refuse(value, where, wanted)
        if choices is not None and value not in choices:
            raise SchemaError(f"{where} must be {wanted}, got {found(value)}")
        if len(value) > self.max_length:
            raise SchemaError(f"{where} must be a string of at most {self.max_length} characters, "
                              f"got one of {len(value)}")
        if any(ord(c) < 32 or ord(c) == 127 for c in value):  # a message shows it on one line
            raise SchemaError(f"{where} must be a string without control characters, got {found(value)}")
        return value


class Flag(Spec):
    """true or false."""

    wanted = "true or false"

    def check(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            raise self.refuse(value, where)
        return value


@dataclass
class Array(Spec):
    """An array of ``item`` values: exactly ``length`` of them, or ``min_length`` to
    ``max_length``; checked into a tuple."""

    item: Spec
    length: int | None = None
    min_length: int = 0
    max_length: int = MAX_ITEMS

    def __post_init__(self) -> None:
        if self.length is not None:
            count = f"{self.length}"
        elif self.max_length < MAX_ITEMS:
            count = f"{self.min_length} to {self.max_length}" if self.min_length else f"at most {self.max_length}"
        else:
            count = f"at least {self.min_length}" if self.min_length else "any number of"
        if isinstance(self.item, Number):  # "an array of 2 numbers in [-1000, 1000] m"
            plural = self.item.wanted.replace("a finite number", "finite numbers").replace("a number", "numbers")
            self.wanted = f"an array of {count} {plural}"
        else:
            self.wanted = f"an array of {count} items, each {self.item.wanted}"

    def check(self, value: Any, where: str) -> tuple:
        if not isinstance(value, list | tuple):
            raise self.refuse(value, where)
        count = len(value)
        if (self.length is not None and count != self.length) or not self.min_length <= count <= self.max_length:
            raise SchemaError(f"{where} must be {self.wanted}, got {found(value)}")
        if type(self.item) is Number and self.item.kind is None and all(map(_is_number, value)):
            return tuple(map(float, value))  # the fast path of long arrays of plain numbers (samples)
        return tuple(self.item.check(v, f"{where}[{i + 1}]") for i, v in enumerate(value))


@dataclass
class Field:
    """A field of a :class:`Table`: its spec and whether it must be there."""

    spec: Spec
    required: bool = False


@dataclass
class Table(Spec):
    """A table (object) of the named ``fields``; ``other`` checks the values of any other key
    (weights by name: ``names`` then gives the allowed keys), else another key is refused by
    name, unless ``open`` (a saved result: later versions add keys, which older ones skip).
    Checked into a dict of the keys present, in the file's order."""

    fields: Mapping[str, Field] = field(default_factory=dict)
    other: Spec | None = None
    names: Callable[[], Sequence[str]] | None = None
    open: bool = False
    what: str = ""  # "a circle": how the message names this table when a key is wrong

    def check(self, value: Any, where: str) -> dict:
        if not isinstance(value, dict):
            raise self.refuse(value, where, _a(_TABLE_WORD.get()))
        named = f"{where} ({self.what})" if self.what else where or "it"
        for key, spec in self.fields.items():
            if spec.required and key not in value:
                raise SchemaError(f"{_join(where, key)} is missing: {named} needs {spec.spec.wanted} there")
        checked = {}
        for key, item in value.items():
            if not isinstance(key, str):  # only a JSON reader that is not ours makes such keys
                raise SchemaError(f"{named} has a key that is not a string: {key!r}")
            if key in self.fields:
                checked[key] = self.fields[key].spec.check(item, _join(where, key))
            elif self.other is not None:
                allowed = self.names() if self.names else None
                if allowed is not None and key not in allowed:
                    raise SchemaError(f"{named} has an unknown name {key!r} (known: {', '.join(allowed)})")
                checked[key] = self.other.check(item, _join(where, key))
            elif not self.open:
                known = ", ".join(self.fields) or "none"
                raise SchemaError(f"{named} has an unknown key {key!r} (known: {known})")
        return checked


@dataclass
class Either(Spec):
    """The first of ``specs`` whose kind of value (number, string, array, table, boolean) the
    value is; refused with every alternative's wanted text when it is none of them."""

    specs: tuple[Spec, ...]

    def __post_init__(self) -> None:
        self.wanted = " or ".join(spec.wanted for spec in self.specs)

    def check(self, value: Any, where: str) -> Any:
        for spec in self.specs:
            if _kind_fits(spec, value):
                return spec.check(value, where)
        raise self.refuse(value, where, " or ".join(_a(_TABLE_WORD.get()) if isinstance(spec, Table) else spec.wanted
                                                for spec in self.specs))


def _kind_fits(spec: Spec, value: Any) -> bool:
    if isinstance(spec, Nullable):
        return value is None or _kind_fits(spec.spec, value)
    kinds = {Number: _is_number(value), Whole: _is_number(value), Text: isinstance(value, str),
             Flag: isinstance(value, bool), Array: isinstance(value, list | tuple), Table: isinstance(value, dict)}
    return next((fits for kind, fits in kinds.items() if isinstance(spec, kind)), True)


@dataclass
class Nullable(Spec):
    """``spec`` or null (JSON's null: a value that was not finite, or not given)."""

    spec: Spec

    def __post_init__(self) -> None:
        self.wanted = f"{self.spec.wanted} or null"

    def check(self, value: Any, where: str) -> Any:
        return None if value is None else self.spec.check(value, where)


def check_shape(document: Any, max_depth: int = MAX_DEPTH, max_values: int = MAX_VALUES) -> None:
    """Refuse a document nested deeper than ``max_depth`` or holding more than ``max_values``
    values (SchemaError), walking it without recursion."""
    stack = [(document, 0, "")]  # the containers still to look into
    count = 1
    while stack:
        value, depth, where = stack.pop()
        if not isinstance(value, dict | list):
            continue
        if depth >= max_depth:
            tables = "objects" if _TABLE_WORD.get() == "object" else "tables"
            raise SchemaError(f"{where or 'it'} nests arrays or {tables} deeper than {max_depth} levels")
        count += len(value)
        if count > max_values:
            raise SchemaError(f"it holds more than {max_values} values")
        items = value.items() if isinstance(value, dict) else enumerate(value, start=1)
        stack += [(item, depth + 1, f"{where}[{key}]" if isinstance(key, int) else _join(where, str(key)))
                  for key, item in items if isinstance(item, dict | list)]


def check_document(spec: Spec, document: Any, table_word: str = "table") -> Any:
    """``spec.check`` of a whole file after :func:`check_shape`, naming mappings ``table_word``
    ("table" in TOML, "object" in JSON) in its messages."""
    token = _TABLE_WORD.set(table_word)
    try:
        check_shape(document)
        return spec.check(document, "")
    finally:
        _TABLE_WORD.reset(token)

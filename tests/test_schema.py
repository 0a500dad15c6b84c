"""The small schema that scene files and results are checked against: every kind of value, and
messages that name the field, the type wanted and the type found."""

import math

import pytest

from abc_traj.io import inputs
from abc_traj.io.schema import (
    Array,
    Either,
    Field,
    Flag,
    Nullable,
    Number,
    SchemaError,
    Table,
    Text,
    Whole,
    check_document,
    check_shape,
    found,
)


@pytest.mark.parametrize("value, words", [
    (None, "null"), (True, "a boolean (true)"), (3, "an integer (3)"), (0.5, "a number (0.5)"),
    ("x" * 50, "a string ('" + "x" * 37 + "...')"), ([1], "an array of 1 item"), ([], "an array of 0 items"),
    ({}, "a table"),
])
def test_found_says_what_a_value_is(value, words):
    assert found(value) == words


@pytest.mark.parametrize("spec, value, message", [
    (Number(inputs.MARGIN_M), "1", "m must be a number in [0, 100] m, got a string ('1')"),
    (Number(inputs.MARGIN_M), True, "m must be a number in [0, 100] m, got a boolean (true)"),
    (Number(inputs.MARGIN_M), math.inf, "m must be a number in [0, 100] m, got inf"),
    (Number(inputs.MARGIN_M), 10**400, "m must be a number in [0, 100] m, got 10000000000000000000... (401 digits)"),
    (Whole(inputs.SEED), 1.5, "m must be a whole number from 0 to 4294967295, got a number (1.5)"),
    (Text(("a", "b")), "c", "m must be one of 'a', 'b', got a string ('c')"),
    (Text(), "a\0b", "m must be a string without control characters, got a string ('a\\x00b')"),
    (Text(), "a\nb", "m must be a string without control characters"),
    (Text(max_length=3), "abcd", "m must be a string of at most 3 characters, got one of 4"),
    (Flag(), 0, "m must be true or false, got an integer (0)"),
    (Array(Number(), length=2), [1], "m must be an array of 2 numbers, got an array of 1 item"),
    (Array(Number(inputs.real())), [1, math.nan], "m[2] must be a finite number, got nan"),
    (Array(Text()), [1], "m[1] must be a string, got an integer (1)"),
    (Table({"a": Field(Flag(), required=True)}), {}, "m.a is missing: m needs true or false there"),
    (Table({"a": Field(Flag())}), {"b": 1}, "m has an unknown key 'b' (known: a)"),
    (Table({"a": Field(Flag())}), [], "m must be a table, got an array of 0 items"),
    (Table(other=Number(), names=lambda: ["x"]), {"--out": 7}, "m has an unknown name '--out' (known: x)"),
    (Either((Array(Number()), Text())), 3, "m must be an array of any number of numbers or a string, got an int"),
    (Nullable(Flag()), 1, "m must be true or false, got an integer (1)"),
])
def test_each_kind_refuses_in_one_sentence(spec, value, message):
    with pytest.raises(SchemaError) as info:
        spec.check(value, "m")
    assert message in str(info.value) and "\n" not in str(info.value)


def test_values_are_checked_into_plain_values():
    table = Table({"p": Field(Array(Number(), length=2)), "n": Field(Nullable(Whole(inputs.SEED)))}, open=True)
    assert table.check({"p": [1, 2.5], "n": None, "later": "kept out"}, "") == {"p": (1.0, 2.5), "n": None}
    assert Whole(inputs.EVALS).check(2e4, "evals") == 20000


def test_a_document_is_bounded_before_it_is_checked_and_names_its_mappings_as_its_format_does():
    with pytest.raises(SchemaError, match=r"a\[1\]\[1\] nests arrays or tables deeper than 3 levels"):
        check_shape({"a": [[[1]]]}, max_depth=3)
    with pytest.raises(SchemaError, match="more than 10 values"):
        check_shape({"a": list(range(20))}, max_values=10)
    with pytest.raises(SchemaError, match="got an object"):
        check_document(Table({"a": Field(Flag())}), {"a": {}}, "object")
    with pytest.raises(SchemaError, match="it must be an object, got an array"):
        check_document(Table(), [], "object")

"""Checked numbers and names for the command line: ranges, notation, one-line refusals; input files
read only when they are regular files of bounded size."""

import argparse
import math
import os
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from abc_traj.io.inputs import (
    MAX_OBSTACLES,
    ArgumentParser,
    BadInput,
    InputFileError,
    check_input_file,
    check_obstacle_count,
    output_folder,
    read_input_file,
    real,
    tolerate_terminal_encoding,
    whole,
)


def parser_with(name: str, kind, nargs=None) -> ArgumentParser:
    parser = ArgumentParser(prog="test")
    parser.add_argument(name, type=kind, nargs=nargs)
    return parser


def test_negative_numbers_in_scientific_notation_are_values_not_options():
    parser = parser_with("--start", real(-10, 10), nargs=2)
    assert parser.parse_args(["--start", "0.3", "-5e-1"]).start == [0.3, -0.5]
    assert parser.parse_args(["--start", "-1E+0", "-.5"]).start == [-1.0, -0.5]
    with pytest.raises(BadInput, match=r"must be a number in \[-10, 10\], got '-inf'"):
        parser.parse_args(["--start", "0", "-inf"])


def test_a_real_names_its_range_and_refuses_what_is_outside():
    parser = parser_with("--r", real(0, 1000, low_open=True, unit="m"))
    assert parser.parse_args(["--r", "1e3"]).r == 1000.0
    for text in ("0", "-1e-300", "1000.0001", "nan", "inf", "abc", ""):
        with pytest.raises(BadInput) as refused:
            parser.parse_args(["--r", text])
        message = str(refused.value)
        assert "\n" not in message
        assert f"argument --r: must be a number in (0, 1000] m, got '{text}'" in message


def test_whole_numbers_accept_integer_notations_and_refuse_the_rest():
    parser = parser_with("--evals", whole(2, 10_000_000))
    for text, value in (("20000", 20000), ("2e4", 20000), ("20_000", 20000), ("1E7", 10_000_000)):
        assert parser.parse_args(["--evals", text]).evals == value
    for text in ("1e20", "1000000000000", "1.5", "-1", "1", "many", "nan", "inf"):
        with pytest.raises(BadInput, match=f"must be a whole number from 2 to 10000000, got '{text}'"):
            parser.parse_args(["--evals", text])


def test_a_lone_double_dash_as_a_value_is_refused():
    with pytest.raises(BadInput, match=r"--x: must be a number in \[-1000, 1000\], got '--'"):
        parser_with("--x", real(-1e3, 1e3)).parse_args(["--x=--"])


@settings(max_examples=300, derandomize=True)
@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=12)))
def test_any_text_is_read_inside_the_range_or_refused_in_one_line(text):
    parser = parser_with("--x", real(-1e3, 1e3))
    try:
        value = parser.parse_args([f"--x={text}"]).x
    except BadInput as refused:
        assert "\n" not in str(refused) and "[-1000, 1000]" in str(refused)
    else:
        assert math.isfinite(value) and -1e3 <= value <= 1e3


@settings(max_examples=300, derandomize=True)
@given(st.integers(min_value=-(10**30), max_value=10**30))
def test_any_integer_is_read_inside_the_range_or_refused(number):
    parser = parser_with("--seed", whole(0, 2**32 - 1))
    for text in (str(number), f"{number:e}"):
        try:
            value = parser.parse_args([f"--seed={text}"]).seed
        except BadInput as refused:
            assert "from 0 to 4294967295" in str(refused)
        else:
            assert 0 <= value <= 2**32 - 1 and value == float(text)


def test_the_help_shows_each_range():
    parser = parser_with("--margin", real(0, 100, unit="m"))
    parser._actions[-1].help = "safety margin"
    assert "(allowed: [0, 100] m)" in parser.format_help()


@pytest.mark.parametrize("text", ["", "  ", "a\0b"])
def test_an_empty_or_impossible_folder_name_is_refused(text):
    with pytest.raises(argparse.ArgumentTypeError):
        output_folder(text)


def test_the_terminal_encoding_cannot_break_the_output(tmp_path, monkeypatch):
    import io

    stream = io.TextIOWrapper(io.BytesIO(), encoding="ascii")
    monkeypatch.setattr(sys, "stdout", stream)
    tolerate_terminal_encoding()
    print("45 N·m, 9.81 m/s²")
    stream.flush()
    assert stream.buffer.getvalue() == b"45 N?m, 9.81 m/s?\n"


# ------------------------------------------------------------------------------ input files
def test_a_regular_file_is_read_whole(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_bytes(b"robot = 'x'\r\n")
    assert read_input_file(path, 100) == b"robot = 'x'\r\n"
    check_input_file(path, 100)
    check_input_file(tmp_path / "missing.urdf", 100)  # its reader says so in its own words
    with pytest.raises(FileNotFoundError):
        read_input_file(tmp_path / "missing.toml", 100)


def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    for check in (read_input_file, check_input_file):
        with pytest.raises(InputFileError, match=r"^it is a named pipe \(FIFO\), not a regular file$"):
            check(fifo, 1 << 20)


@pytest.mark.parametrize("path, kind", [("/dev/zero", "a character device"), ("/", "a folder")])
def test_devices_and_folders_are_refused(path, kind):
    with pytest.raises(InputFileError, match=f"it is {kind}, not a regular file") as refused:
        read_input_file(path, 1 << 20)
    assert isinstance(refused.value, OSError)  # every reader's "cannot read ..." takes it


def test_a_file_over_the_limit_is_refused_also_when_its_size_says_nothing(tmp_path):
    path = tmp_path / "result.json"
    path.write_bytes(b"x" * 2049)
    with pytest.raises(InputFileError, match="^it is larger than 2048 bytes, the most read of such a file$"):
        read_input_file(path, 2048)
    with pytest.raises(InputFileError, match="larger than"):
        check_input_file(path, 2048)
    assert read_input_file(path, 2049) == b"x" * 2049
    status = "/proc/self/status"  # its size is 0, its text is not
    with pytest.raises(InputFileError, match="larger than"):
        read_input_file(status, 16)


def test_more_obstacles_than_the_cap_are_one_sentence():
    check_obstacle_count(MAX_OBSTACLES, "the command line")
    with pytest.raises(BadInput, match=f"the command line: {MAX_OBSTACLES + 1} obstacles, but at most "
                                       f"{MAX_OBSTACLES} are allowed"):
        check_obstacle_count(MAX_OBSTACLES + 1, "the command line")
    with pytest.raises(ValueError):
        check_obstacle_count(10_000, "tasks.csv line 2", ValueError)

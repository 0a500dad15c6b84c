"""Checked input: numbers with their allowed ranges, folder names, input files, the terminal.

Every subcommand builds its parser from :class:`ArgumentParser` and reads its numbers with
:func:`real` and :func:`whole`, so bad input always ends the same way: one sentence that names
the option and its allowed range, raised as :class:`BadInput` (exit code 2), before anything
runs or is written. Every input file (scene, result.json, URDF, task list) is read with
:func:`read_input_file` or, where a library opens it by name, checked with
:func:`check_input_file`: a regular file of bounded size, never a FIFO or a device that would
block or never end. Only the standard library is imported here, so a command can set up its
signal handling before the slow imports (numpy, Pinocchio) start.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import re
import stat
import sys
from collections.abc import Callable
from pathlib import Path

__all__ = [
    "EXIT_BAD_INPUT",
    "BadInput",
    "ArgumentParser",
    "HelpFormatter",
    "real",
    "whole",
    "points",
    "shape_values",
    "output_folder",
    "tolerate_terminal_encoding",
    "InputFileError",
    "MAX_SCENE_BYTES",
    "MAX_RESULT_BYTES",
    "MAX_URDF_BYTES",
    "MAX_TABLE_BYTES",
    "MAX_OBSTACLES",
    "check_input_file",
    "read_input_file",
    "check_obstacle_count",
    "shape_number",
    "COORDINATE_LIMIT",
    "COORDINATE_M",
    "ANGLE_RAD",
    "MARGIN_M",
    "JOINT_MARGIN",
    "WEIGHT",
    "TORQUE_LIMIT_NM",
    "SPEED_RAD_S",
    "GRAVITY_M_S2",
    "VIA_POINTS",
    "SAMPLES",
    "COLONY",
    "EVALS",
    "SEED",
    "LINK_RADII",
    "MODES",
    "UPDATES",
    "ELBOWS",
]

EXIT_BAD_INPUT = 2

# A negative number as the shell passes it, scientific notation and inf/nan included, so that
# "--start 0.3 -5e-1" reads -5e-1 as a value and not as an unknown option.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class BadInput(Exception):
    """An input problem: its message is one sentence for stderr, the exit code is 2."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description as written and ends each number option's help with its range."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = super()._get_help_string(action) or ""
        allowed = getattr(action.type, "allowed", None)
        return f"{text} (allowed: {allowed})" if allowed and text else text


class ArgumentParser(argparse.ArgumentParser):
    """argparse that raises :class:`BadInput` (one line), reads negative numbers in any
    notation and shows each number option's allowed range in ``--help``."""

    def __init__(self, *args, **kwargs) -> None:  # noqa: D107
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str):  # noqa: D401 - argparse API
        raise BadInput(f"{message} (see --help)")

    def _get_values(self, action: argparse.Action, arg_strings: list[str]):  # argparse API
        # Before Python 3.12 argparse drops a lone "--" given as an option's value ("--x=--") and
        # hands the option an empty list; it is the value, to be checked like any other.
        if action.option_strings and action.nargs is None and arg_strings == ["--"]:
            value = self._get_value(action, "--")
            self._check_value(action, value)
            return value
        return super()._get_values(action, arg_strings)


def _format(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else f"{value:g}"


def _range_text(low: float, high: float, low_open: bool, high_open: bool) -> str:
    if math.isinf(low) and math.isinf(high):
        return "any finite number"
    if math.isinf(high):
        return f"{'above' if low_open else 'at least'} {_format(low)}"
    if math.isinf(low):
        return f"{'below' if high_open else 'at most'} {_format(high)}"
    return f"{'(' if low_open else '['}{_format(low)}, {_format(high)}{')' if high_open else ']'}"


def real(
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
) -> Callable[[str], float]:
    """An argparse ``type`` for a finite number in a range (``low_open``: ``low`` itself excluded).

    The refusal says the range, e.g. "must be a number in (0, 1000] m, got '-1'". The returned
    function's ``allowed`` attribute holds that range text for help strings, its ``contains(value)``
    tells whether a number (not a text) is in the range.
    """
    allowed = _range_text(low, high, low_open, high_open) + (f" {unit}" if unit else "")

    def contains(value: float) -> bool:
        return math.isfinite(value) and (
            (value > low if low_open else value >= low) and (value < high if high_open else value <= high)
        )

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not contains(value):
            raise argparse.ArgumentTypeError(f"must be a number in {allowed}, got '{text}'")
        return value

    parse.__name__ = "number"
    parse.allowed = allowed
    parse.contains = contains  # the same range for values that are numbers already (scene files)
    return parse


def whole(low: int, high: int) -> Callable[[str], int]:
    """An argparse ``type`` for a whole number in [low, high]; "2e4" and "20_000" read as 20000.
    Its ``allowed`` attribute is the range text, its ``contains(value)`` checks an int."""
    allowed = f"{_format(low)} to {_format(high)}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            try:
                number = float(text)
                value = int(number) if math.isfinite(number) and number.is_integer() else None
            except ValueError:
                value = None
        if value is None or not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be a whole number from {allowed}, got '{text}'")
        return value

    parse.__name__ = "whole number"
    parse.allowed = allowed
    parse.contains = lambda value: low <= value <= high  # for values that are whole numbers already
    return parse


# The allowed range of every number of a plan (SI units), for the command line and scene files
# alike. Wide enough for any real arm, tight enough that no value overflows the cost, exhausts
# memory up front or runs for hours.
COORDINATE_LIMIT = 1e3  # m for points and lengths, degrees for a shape's angles
COORDINATE_M = real(-COORDINATE_LIMIT, COORDINATE_LIMIT, unit="m")
ANGLE_RAD = real(-100.0, 100.0, unit="rad")
MARGIN_M = real(0.0, 100.0, unit="m")
JOINT_MARGIN = real(0.0, 1.0, unit="rad")
WEIGHT = real(0.0, 1e6)
TORQUE_LIMIT_NM = real(0.0, 1e6, low_open=True, unit="N·m")
SPEED_RAD_S = real(0.0, 1e6, low_open=True, unit="rad/s")  # a joint's velocity limit
GRAVITY_M_S2 = real(-1e3, 1e3, unit="m/s²")
VIA_POINTS = whole(1, 20)
SAMPLES = whole(2, 1000)
COLONY = whole(4, 1000)
EVALS = whole(2, 10_000_000)
SEED = whole(0, 2**32 - 1)


# The allowed words of a plan's text settings (tests/test_scenes.py checks them against the planner's).
LINK_RADII = ("urdf", "none")  # abc_traj.planning.problem.LINK_RADII
MODES = ("penalty", "feasibility")  # abc_traj.planning.planner.MODES
UPDATES = ("batch", "sequential")  # the ABC's update of --method paper
ELBOWS = ("up", "down")


def shape_number(unit: str) -> Callable[[str], float]:
    """The argparse ``type`` of an obstacle shape's numbers: within ±COORDINATE_LIMIT in ``unit``
    (m; "" where lengths in m and angles in degrees mix)."""
    return COORDINATE_M if unit == "m" else real(-COORDINATE_LIMIT, COORDINATE_LIMIT, unit=unit)


def points(numbers: list[float], option: str, at_least: int) -> list[tuple[float, float]]:
    """Checked numbers x1 y1 x2 y2 ... of an option → (x, y) points; BadInput unless they pair up
    into at least ``at_least`` points."""
    if len(numbers) % 2 or len(numbers) < 2 * at_least:
        raise BadInput(f"{option} needs x y pairs for at least {at_least} points, got {len(numbers)} numbers")
    return list(zip(numbers[::2], numbers[1::2], strict=False))


def shape_values(shape, numbers: list[float], flag: str) -> dict:
    """A shape's numbers on the command line → its fields: numbers in the order of its
    ``json_fields``, a list of points taking the numbers that the other fields leave."""
    fixed = sum(spec.numbers or 0 for spec in shape.json_fields)
    values, at = {}, 0
    for spec in shape.json_fields:
        if spec.numbers is None:
            count = len(numbers) - fixed
            values[spec.name] = tuple(points(numbers[at:at + count], flag, spec.at_least))
        else:
            count = spec.numbers
            values[spec.name] = numbers[at] if count == 1 else tuple(numbers[at:at + count])
        at += count
    return values


def output_folder(text: str) -> Path:
    """An argparse ``type`` for an output folder: refuses the empty name (it would mean "here")."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a folder, got an empty name")
    if "\0" in text:
        raise argparse.ArgumentTypeError("must not contain a NUL character")
    return Path(text)


def tolerate_terminal_encoding() -> None:
    """Let stdout and stderr replace what the terminal's encoding cannot show (e.g. "N·m" in ASCII).

    Without this a user with ``PYTHONIOENCODING=ascii`` or a C locale gets a UnicodeEncodeError
    instead of the report.
    """
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            reconfigure(errors="replace")


# ------------------------------------------------------------------------------ input files
# The most read of each kind of file: far above any real one, far below what exhausts memory
# (a parsed JSON document takes about ten times its size).
MAX_SCENE_BYTES = 1 << 20  # a scene file (TOML)
MAX_RESULT_BYTES = 128 << 20  # a result.json, also as a scene
MAX_URDF_BYTES = 16 << 20
MAX_TABLE_BYTES = 16 << 20  # a batch task list

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


class InputFileError(OSError):
    """An input file that is not a regular file or is too large. An OSError, so that every
    reader's "cannot read ..." sentence takes its ``strerror``, "it is a named pipe (FIFO), ..."."""

    def __str__(self) -> str:
        return self.strerror


def _too_large(limit_bytes: int) -> InputFileError:
    limit = f"{limit_bytes >> 20} MiB" if limit_bytes % (1 << 20) == 0 else f"{limit_bytes} bytes"
    return InputFileError(errno.EFBIG, f"it is larger than {limit}, the most read of such a file")


def _check_status(status: os.stat_result, limit_bytes: int) -> None:
    if not stat.S_ISREG(status.st_mode):
        kind = next((name for is_kind, name in _KINDS if is_kind(status.st_mode)), "a special file")
        raise InputFileError(errno.EINVAL, f"it is {kind}, not a regular file")
    if status.st_size > limit_bytes:
        raise _too_large(limit_bytes)


def check_input_file(path: str | os.PathLike, limit_bytes: int) -> None:
    """Raise :class:`InputFileError` if ``path`` is something other than a regular file (a FIFO,
    a device, a folder) or one larger than ``limit_bytes``; for files that a library opens by
    name (the URDF parsers). Only the file's status is read: nothing is opened, nothing blocks.
    A path that does not exist passes: its reader says so in its own words."""
    try:
        status = os.stat(path)
    except FileNotFoundError:
        return
    _check_status(status, limit_bytes)


def read_input_file(path: str | os.PathLike, limit_bytes: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit_bytes``; else :class:`InputFileError`.

    The status is read before the file is opened (a FIFO opened for reading would wait for a
    writer, with signals unable to stop it; /dev/zero never ends), the file is opened without
    blocking and checked again (it may have been swapped in between), and at most one byte
    more than the limit is read (a file in /proc says it is empty). Other OSErrors (no such
    file, permission denied) are raised as they are.
    """
    _check_status(os.stat(path), limit_bytes)
    descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    try:
        _check_status(os.fstat(descriptor), limit_bytes)
        chunks, size = [], 0
        while size <= limit_bytes and (chunk := os.read(descriptor, min(1 << 20, limit_bytes + 1 - size))):
            chunks.append(chunk)
            size += len(chunk)
    finally:
        os.close(descriptor)
    if size > limit_bytes:
        raise _too_large(limit_bytes)
    return b"".join(chunks)


# Each obstacle costs about 2 MB and 15 ms in the up-front checks and time in every evaluation:
# 10 000 would need about 9 GB before the search starts.
MAX_OBSTACLES = 100


def check_obstacle_count(count: int, where: str, error: type[Exception] = BadInput) -> None:
    """Raise ``error`` (one sentence) if ``where`` (a command line, a scene, a table row) gives
    more than :data:`MAX_OBSTACLES` obstacles."""
    if count > MAX_OBSTACLES:
        raise error(f"{where}: {count} obstacles, but at most {MAX_OBSTACLES} are allowed "
                    "(each costs memory and time in every check)")

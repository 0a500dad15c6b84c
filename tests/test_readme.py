"""The README's example numbers against a run of the README's own commands.

The numbers are read from the README, never written here: whoever changes what a command gives
regenerates the README's numbers and nothing else. Each number is compared at the precision the
README prints it with, against the result.json that the command writes.
"""

import json
import re
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO

README = (REPO / "README.md").read_text(encoding="utf-8")


def section(heading: str) -> str:
    """The README's text from ``## heading`` to the next heading of that level."""
    match = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## )", README, re.DOTALL | re.MULTILINE)
    assert match, f"the README has no section '{heading}'"
    return match.group(1)


def commands(text: str) -> list[list[str]]:
    """The commands of the ```bash blocks in ``text``, one per block, continued lines joined."""
    return [shlex.split(block.replace("\\\n", " ")) for block in re.findall(r"```bash\n(.*?)\n```", text, re.DOTALL)]


def prose(text: str) -> str:
    """``text`` outside its code blocks, with every run of white space one space."""
    return " ".join(re.sub(r"```.*?```", " ", text, flags=re.DOTALL).split())


def numbers(pattern: str, text: str) -> tuple[str, ...]:
    match = re.search(pattern, prose(text))
    assert match, f"the README no longer says: {pattern}"
    return match.groups()


def as_written(value: float, written: str) -> str:
    """``value`` with as many decimals as ``written`` has."""
    return f"{value:.{len(written.partition('.')[2])}f}"


def run_readme_plan(argv: list[str], out: Path) -> dict:
    """Run a plan command as the README gives it (the venv's Python, from the repository's
    folder), with its --out in ``out``; returns the result.json it wrote."""
    assert argv[:2] == [".venv/bin/python", "scripts/plan.py"], argv
    assert "--out" in argv and "--no-replay" in argv, argv
    argv = [sys.executable, *argv[1:]]
    argv[argv.index("--out") + 1] = str(out)
    proc = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    document = json.loads((out / "result.json").read_text())
    assert (document["optimizer"]["seed"], document["optimizer"]["max_evals"]) == (0, 20_000)  # as the README says
    return document


def check(pairs: dict[str, tuple[float, str]]) -> None:
    wrong = {name: (as_written(value, written), written) for name, (value, written) in pairs.items()
             if as_written(value, written) != written}
    assert wrong == {}, f"the command gives (first) what the README says (second): {wrong}"


OBSTACLE = section("Example: the obstacle case")
OBSTACLE_COMMAND, SHAPES_COMMAND = commands(OBSTACLE)


@pytest.mark.slow
def test_the_obstacle_example_and_its_time_optimal_reference_give_the_readmes_numbers(tmp_path):
    document = run_readme_plan(OBSTACLE_COMMAND, tmp_path / "obstacle")
    f, coal_mm, capsules_mm = numbers(
        r"\(f = ([\d.]+), feasible, ([\d.]+) mm between the links' collision cylinders and the obstacle at the dense "
        r"check, ([\d.]+) mm for the capsules; seed 0, 20 000 evaluations", OBSTACLE)
    fastest_s, plan_s, saved_percent = numbers(
        r"For the obstacle example above the fastest timing of its path takes ([\d.]+) s against the plan's "
        r"([\d.]+) s, (\d+) % less", section("A time-optimal reference"))
    fitness, reference = document["fitness"], document["time_optimal"]
    assert fitness["feasible"] and reference["feasible"]
    check({
        "f": (fitness["f"], f),
        "coal clearance mm": (1000 * fitness["exact_clearance"]["clearance_m"], coal_mm),
        "capsule clearance mm": (1000 * fitness["min_clearance"], capsules_mm),
        "fastest timing s": (reference["duration_s"], fastest_s),
        "plan's time s": (reference["plan_duration_s"], plan_s),
        "time saved %": (100 * reference["saved_fraction"], saved_percent),
    })


@pytest.mark.slow
def test_the_shapes_example_gives_the_readmes_numbers(tmp_path):
    document = run_readme_plan(SHAPES_COMMAND, tmp_path / "shapes")
    f, coal_mm, capsules_mm = numbers(
        r"gives f = ([\d.]+), feasible, ([\d.]+) mm from the nearest obstacle \(coal; ([\d.]+) mm for the "
        r"capsules\) at the dense check \(seed 0, 20 000 evaluations", OBSTACLE)
    fitness = document["fitness"]
    assert fitness["feasible"]
    assert [obstacle["shape"] for obstacle in document["scenario"]["obstacles"]] == ["rectangle", "polygon", "capsule"]
    check({
        "f": (fitness["f"], f),
        "coal clearance mm": (1000 * fitness["exact_clearance"]["clearance_m"], coal_mm),
        "capsule clearance mm": (1000 * fitness["min_clearance"], capsules_mm),
    })


def test_the_exit_codes_the_readme_gives_are_the_commands():
    from abc_traj.cli.command import EXIT_BAD_INPUT, EXIT_FAILED
    from abc_traj.cli.main import EXIT_INFEASIBLE
    from abc_traj.io.outputs import Interrupted

    said = prose(README)
    assert "Exit codes: 0 for a feasible plan written;" in said
    assert f"; {EXIT_INFEASIBLE} when the plan written is not feasible" in said
    assert f"; {EXIT_BAD_INPUT} for bad input (nothing written); {EXIT_FAILED} when the files could not" in said
    on = {name: Interrupted(getattr(signal, name)).exit_code for name in ("SIGINT", "SIGTERM", "SIGHUP")}
    codes = f"{on['SIGINT']}, {on['SIGTERM']} and {on['SIGHUP']}"
    assert f"{codes} for Ctrl-C, SIGTERM and SIGHUP" in said

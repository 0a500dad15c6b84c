"""The study page: each scene's median gap to its best feasible run, and the summary per method,
also where a scene, or every scene, has no feasible run."""

from __future__ import annotations

import numpy as np

from abc_traj_studies.experiments import RunRecord
from abc_traj_studies.study_page import write_study


def _run(case: str, method: str, seed: int, f: float, feasible: bool) -> RunRecord:
    return RunRecord(case, method, seed, np.zeros(6), f, {}, feasible, 0.1, 0.0, 100, np.full(4, f), 1.0)


def _table(page: str, first_column: str) -> list[list[str]]:
    """The rows of the table whose header starts with ``first_column``, as their cells."""
    lines = page.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"| {first_column} |"))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows


def test_gaps_are_against_the_best_feasible_run_and_a_scene_without_one_has_none(tmp_path):
    records = [_run("2R free", "a", 0, 10.0, True), _run("2R free", "a", 1, 12.0, True),
               _run("2R free", "b", 0, 9.0, False), _run("2R free", "b", 1, 11.0, True),
               _run("2R obstacle", "a", 0, 20.0, False), _run("2R obstacle", "b", 0, 21.0, False)]
    page = write_study(records, tmp_path / "study.md", command="python x", budget=100, wall_time_s=1.0).read_text()
    scenes = _table(page, "scene")
    # best feasible f on 2R free is 10: a's median 11 is +10 %, b's median 10 is +0 % (its 9 is not feasible)
    assert scenes[0][1:] == ["+10.00 %, 2/2", "+0.00 %, 1/2"]
    assert scenes[1][1:] == ["– , 0/1", "– , 0/1"]
    summary = {row[0]: row[1:] for row in _table(page, "method")}
    # median and worst scene gap, then the runs' 90th percentile and worst (∞ for b's infeasible run)
    assert summary["a"][:4] == ["+10.00 %", "+10.00 %", "+20.00 %", "+20.00 %"]
    assert summary["b"][:4] == ["+0.00 %", "+0.00 %", "∞", "∞"]
    assert summary["a"][4] == "2/3" and summary["b"][4] == "1/3"


def test_a_page_where_no_run_is_feasible_says_so_instead_of_failing(tmp_path):
    records = [_run("2R free", "a", 0, 10.0, False), _run("2R obstacle", "a", 0, 20.0, False)]
    page = write_study(records, tmp_path / "study.md", command="python x", budget=100, wall_time_s=1.0,
                       families={"2R free": "family 1", "2R obstacle": "family 2"}).read_text()
    (summary,) = _table(page, "method")
    assert summary[:5] == ["a", "–", "–", "–", "–"] and summary[5] == "0/2"
    assert _table(page.split("Per family", 1)[1], "method") == [["a", "–", "–"]]

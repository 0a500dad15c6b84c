"""The experiment pipeline on a tiny budget: runs, best-known search and the results page."""

import json
import re

import numpy as np
import pytest

from abc_traj_studies.experiments import (
    CASES,
    DEFAULT_OPTIMISER,
    PAPER_OPTIMISER,
    POLISHED_OPTIMISER,
    best_known,
    brute_force_collision_free,
    problem_of,
    run_task,
    run_tasks,
)
from abc_traj_studies.results import write_results

BUDGET = 300
# every test here reads the records of one run of the study's optimisers on the paper's cases
pytestmark = pytest.mark.slow

COMPARED = (PAPER_OPTIMISER, POLISHED_OPTIMISER, "ABC sequential, feasibility", "scipy DE", "random search")


@pytest.fixture(scope="module")
def records():
    tasks = [(case, o, 0, BUDGET) for case in CASES for o in (PAPER_OPTIMISER, POLISHED_OPTIMISER)]
    tasks += [("2R obstacle", o, 0, BUDGET) for o in COMPARED[2:] + (DEFAULT_OPTIMISER,)]
    return run_tasks(tasks, processes=1)


def test_runs_are_deterministic_and_use_the_budget(records):
    again = run_task(("2R obstacle", PAPER_OPTIMISER, 0, BUDGET))
    first = next(r for r in records if r.case == "2R obstacle" and r.optimiser == PAPER_OPTIMISER)
    np.testing.assert_array_equal(again.x, first.x)
    assert again.f == first.f
    for r in records:
        assert r.nfev <= BUDGET
        if "feasibility" not in r.optimiser:  # Deb's best may rise when it turns feasible
            assert np.all(np.diff(r.history_f) <= 1e-12)  # best so far never rises
            assert r.history_f[-1] == pytest.approx(r.f, rel=1e-12)


def test_feasible_runs_are_collision_free_by_brute_force(records):
    for r in records:
        if r.case.endswith("obstacle") and r.feasible:
            assert brute_force_collision_free(r)


def test_best_known_search_improves_on_every_run_and_finds_the_2r_optimum(records):
    starts = {c: [(r.optimiser, r.x) for r in records if r.case == c] for c in ("2R free", "2R obstacle")}
    found = best_known(list(starts), starts, generations=30, restarts=1, processes=1, local_evals=1500)
    for case, best in found.items():
        assert best.f <= min(r.f for r in records if r.case == case) + 1e-12
    assert found["2R free"].f == pytest.approx(5.25652, abs=2e-4)


def test_results_page_has_the_tables_and_figures(records, tmp_path):
    starts = {c: [(r.optimiser, r.x) for r in records if r.case == c] for c in CASES}
    found = best_known(CASES, starts, generations=5, restarts=1, processes=1, local_evals=300)
    page = write_results(records, found, tmp_path, seeds=1, budget=BUDGET, command="python x", wall_time_s=1.0)
    text = page.read_text()
    for heading in ("## Table 1, reproduced", "## Best-known optima", "## Optimisers side by side",
                    "## What matches the paper"):
        assert heading in text
    for case in CASES:
        assert case in text
    saved = json.loads((tmp_path / "best_known.json").read_text())
    for case, b in found.items():  # the saved point decodes to the reported value
        x = np.array(saved[case]["x"])
        assert problem_of(case).decode(x).terms.f == pytest.approx(b.f, rel=1e-12)
        assert saved[case]["origin"] == b.origin
    for optimiser in COMPARED:
        assert f"| {optimiser} |" in text
    images = re.findall(r"\]\((figures/[^)]+\.png)\)", text)
    assert len(images) == 11
    for image in images:
        assert (tmp_path / image).stat().st_size > 10_000
    assert "11.2367" in text and "16.4495" in text  # the paper's numbers beside ours
    # the default against the better of its peers (here scipy DE alone), to the digits where they differ
    default, de = (next(r for r in records if r.case == "2R obstacle" and r.optimiser == o)
                   for o in (DEFAULT_OPTIMISER, "scipy DE"))
    assert (f"2R obstacle {default.f:.8f} ({int(default.feasible)}/1 feasible) against scipy DE's {de.f:.8f}"
            f" ({int(de.feasible)}/1)") in text

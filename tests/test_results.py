"""The results page's time-optimal section: its table and its place on the page."""

from abc_traj_studies.results import TIME_OPTIMAL_BEGIN, TIME_OPTIMAL_END, replace_section, time_optimal_section


def rows():
    done = [{"seed": s, "plan_s": 0.2, "feasible": True, "optimal_s": t, "saved": 1 - t / 0.2,
             "optimal_feasible": True, "speed_bound": False} for s, t in enumerate((0.05, 0.08, 0.1))]
    failed = [{"seed": 3, "plan_s": 0.4, "feasible": False, "error": "toppra finds no timing"}]
    return {"2R free": done + failed}


def test_the_section_gives_medians_and_the_command():
    section = time_optimal_section(rows(), "python scripts/time_optimal.py")
    assert section.startswith(TIME_OPTIMAL_BEGIN) and section.endswith(TIME_OPTIMAL_END)
    assert "`python scripts/time_optimal.py`" in section
    (row,) = [line for line in section.splitlines() if line.startswith("| 2R free")]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "3 of 4" and cells[3] == "3/3"
    assert cells[4] == "0.0800 (0.0500 – 0.1000)"
    assert cells[5] == "60 % (75 – 50 %)"  # saved share: median, then best – worst
    assert cells[6] == "3/3" and cells[7] == "0/3"
    assert "Runs without a reference: toppra finds no timing." in section


def test_the_section_replaces_its_earlier_version_and_nothing_else():
    page = "# Results\n\ntext before\n"
    first = replace_section(page, time_optimal_section(rows(), "old command"))
    assert first.startswith(page.rstrip("\n")) and "old command" in first
    second = replace_section(first + "text after\n", time_optimal_section(rows(), "new command"))
    assert "old command" not in second and "new command" in second
    assert second.count(TIME_OPTIMAL_BEGIN) == 1 and second.endswith("text after\n")

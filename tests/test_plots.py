"""The figures: the motion's links drawn as thick as the optimiser saw them."""

import numpy as np

from abc_traj.io import plots


def _drawn_links(monkeypatch, tmp_path, arm, link_radii_m):
    """The polygons of one motion.png (links and nothing else: no obstacles are given)."""
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    q = np.linspace([-1.5, 0.0], [0.0, 0.5], 40)
    run = plots.Run("2R", np.linspace(0, 1, 40), q, np.zeros_like(q), arm.chain_points(q))
    plots.plot_motion(run, tmp_path / "motion.png", snapshots=5, link_radii_m=link_radii_m)
    (figure,) = figures
    return figure.axes[0].patches


def test_links_with_a_radius_are_drawn_as_capsules_and_lines_as_lines(monkeypatch, tmp_path, arm2):
    capsules = _drawn_links(monkeypatch, tmp_path, arm2, np.array([0.0125, 0.0]))
    assert len(capsules) == 5  # one per snapshot, link 1 only
    outline = capsules[0].get_xy()
    width = np.ptp(outline @ np.array([np.sin(1.5), np.cos(1.5)]))  # across link 1 at q1 = −1.5
    assert abs(width - 0.025) < 1e-3
    assert len(_drawn_links(monkeypatch, tmp_path, arm2, None)) == 0


def test_the_convergence_of_a_plan_never_shows_a_best_that_rises(monkeypatch, tmp_path):
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    # Deb's best point so far: while none is feasible its f rises (less violating, higher f points
    # replace it); from evaluation 40 on it is feasible and its f falls.
    evals = np.arange(1, 101, dtype=float)
    violation = np.where(evals < 40, np.linspace(3.0, 0.1, 100), 0.0)
    best_f = np.where(evals < 40, np.linspace(100.0, 120.0, 100), np.linspace(60.0, 20.0, 100))
    plots.plot_feasible_convergence(evals, best_f, violation, tmp_path / "convergence.png")
    (figure,) = figures
    main, twin = figure.axes
    (f_line,) = [line for line in main.get_lines() if line.get_label() == "best feasible f so far"]
    (v_line,) = twin.get_lines()
    assert np.all(f_line.get_xdata() >= 40)
    assert np.all(np.diff(f_line.get_ydata()) <= 0) and np.all(np.diff(v_line.get_ydata()) <= 0)
    np.testing.assert_array_equal(v_line.get_xdata(), evals[evals < 40])
    assert any("first feasible at 40" in text.get_text() for text in main.texts)


def test_a_history_that_is_feasible_throughout_is_one_falling_curve(monkeypatch, tmp_path):
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    evals = np.arange(1, 11, dtype=float)
    plots.plot_feasible_convergence(evals, np.linspace(9.0, 5.0, 10), np.zeros(10), tmp_path / "c.png")
    (figure,) = figures
    assert len(figure.axes) == 1 and figure.axes[0].get_lines()[0].get_label() == "best f so far"


def test_the_convergence_of_a_retimed_plan_says_its_f_is_the_planned_timings(monkeypatch, tmp_path, arm2):
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    q = np.linspace([-1.5, 0.0], [0.0, 0.5], 40)
    run = plots.Run("2R, time-optimal", np.linspace(0, 0.09, 40), q, np.zeros_like(q), arm2.chain_points(q))
    history = (np.arange(1.0, 11.0), np.linspace(19.0, 15.5352, 10), np.zeros(10))
    options = {"joint_names": arm2.joint_names, "torque_limits_Nm": np.array([45.0, 20.0]),
               "limits_rad": (arm2.position_lower_rad, arm2.position_upper_rad), "segment_times_s": [],
               "history": history}
    plots.plot_plan(run, tmp_path, retimed_f=15.4581, **options)
    plots.plot_plan(run, tmp_path, retimed_f=float("nan"), **options)  # a retimed file that does not give it
    plots.plot_plan(run, tmp_path, **options)
    # the timing repair stretched the search's best point: the figure ends on the search's f and says so
    plots.plot_plan(run, tmp_path, stretched=(1.00049, 15.5401), **options)
    plots.plot_plan(run, tmp_path, stretched=(1.0, 15.5352), **options)
    titles = [figure.axes[0].get_title() for figure in figures[2::4]]
    assert titles[0].endswith("(the search's f, of the planned timing; the retimed motion shown: f = 15.4581)")
    assert titles[1].endswith("(the search's f, of the planned timing)")
    assert "planned timing" not in titles[2] and "\n" not in titles[2]
    assert titles[3].endswith("(the search's f; the plan, its timing stretched x1.00049 for the dense check:"
                              " f = 15.5401)")
    assert "\n" not in titles[4]

"""The figures: what each draws and says (links as thick as the optimiser saw them, axes fitted to the
motion with its limits, the timing the plan shown has) and the motion as a GIF or MP4."""

import numpy as np
import pytest

from abc_traj.io import plots


def _figures(monkeypatch) -> list:
    """The figures drawn, in order, instead of their PNGs."""
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    return figures


def _drawn_links(monkeypatch, tmp_path, arm, link_radii_m):
    """The polygons of one motion.png (links and nothing else: no obstacles are given)."""
    figures = _figures(monkeypatch)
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
    figures = _figures(monkeypatch)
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
    figures = _figures(monkeypatch)
    evals = np.arange(1, 11, dtype=float)
    plots.plot_feasible_convergence(evals, np.linspace(9.0, 5.0, 10), np.zeros(10), tmp_path / "c.png")
    (figure,) = figures
    assert len(figure.axes) == 1 and figure.axes[0].get_lines()[0].get_label() == "best f so far"


def test_the_convergence_of_a_retimed_plan_says_its_f_is_the_planned_timings(monkeypatch, tmp_path, arm2):
    figures = _figures(monkeypatch)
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


def test_the_torque_axis_fits_a_gentle_motion_and_names_the_limits_left_off_it(monkeypatch, tmp_path, arm2):
    figures = _figures(monkeypatch)
    t = np.linspace(0, 1, 40)
    tau = np.column_stack([1.2 * np.sin(3 * t), 0.4 * np.cos(3 * t)])  # peaks 1.2 and 0.4 N·m
    run = plots.Run("2R", t, np.zeros((40, 2)), tau, arm2.chain_points(np.zeros((40, 2))))
    plots.plot_torques([run], arm2.joint_names, np.array([45.0, 20.0]), tmp_path / "t.png")
    plots.plot_torques([run], arm2.joint_names, np.array([1.0, np.inf]), tmp_path / "t.png")
    gentle, over = (figure.axes[0] for figure in figures)
    peak = np.abs(tau).max()
    # limits of 45 and 20 N·m would squash a 1.2 N·m motion: the axis fits the motion, a note names them
    assert gentle.get_ylim() == (-1.1 * peak, 1.1 * peak)
    notes = [text.get_text() for text in gentle.texts]
    assert "limits off this axis: shoulder ±45 N·m (peak 3 %), elbow ±20 N·m (peak 2 %)" in notes
    assert not gentle.collections and "dashed" not in gentle.get_title()
    # a limit the motion passes is drawn, and the torque beyond it shaded: from 1 to 1.2 N·m
    assert over.get_ylim() == (-1.1 * peak, 1.1 * peak) and "dashed: limits" in over.get_title()
    (shading,) = over.collections
    assert shading.get_label() == "over the limit"
    heights = shading.get_paths()[0].vertices[:, 1]
    assert heights.min() >= 1.0 - 1e-12 and heights.max() == peak


def test_the_joint_limits_legend_is_in_no_joints_colour(monkeypatch, tmp_path, arm2):
    figures = _figures(monkeypatch)
    q = np.linspace([-1.5, 0.0], [0.0, 0.5], 40)
    run = plots.Run("2R", np.linspace(0, 1, 40), q, np.zeros_like(q), arm2.chain_points(q))
    plots.plot_joint_angles([run], arm2.joint_names, tmp_path / "q.png",
                            limits_rad=(arm2.position_lower_rad, arm2.position_upper_rad))
    legend = figures[0].axes[0].get_legend()
    entries = dict(zip([text.get_text() for text in legend.get_texts()], legend.get_lines(), strict=True))
    assert entries["shoulder"].get_color() == "C0" and entries["elbow"].get_color() == "C1"
    assert entries["joint limits (in each joint's colour)"].get_color() == "0.3"


def test_a_plan_with_its_velocities_draws_them_against_the_velocity_limits(monkeypatch, tmp_path, arm2):
    figures = _figures(monkeypatch)
    t = np.linspace(0, 1, 40)
    q = np.column_stack([np.sin(np.pi * t), 0.2 * t])
    qd = np.column_stack([np.pi * np.cos(np.pi * t), np.full(40, 0.2)])  # the shoulder peaks at π rad/s
    run = plots.Run("2R", t, q, np.zeros_like(q), arm2.chain_points(q), qd)
    options = {"joint_names": arm2.joint_names, "torque_limits_Nm": np.array([45.0, 20.0]),
               "limits_rad": (arm2.position_lower_rad, arm2.position_upper_rad), "segment_times_s": [0.5, 0.5],
               "history": (np.arange(1.0, 4.0), np.array([3.0, 2.0, 1.0]))}
    written = plots.plot_plan(run, tmp_path, velocity_limits_rad_s=np.array([3.0, np.inf]), **options)
    assert [path.name for path in written] == ["joint_angles.png", "velocities.png", "torques.png",
                                               "convergence.png", "motion.png"]
    velocities = figures[1].axes[0]
    assert velocities.get_ylabel() == "joint velocity (rad/s)" and "dashed: limits" in velocities.get_title()
    np.testing.assert_array_equal(velocities.lines[0].get_ydata(), qd[:, 0])
    (shading,) = velocities.collections  # the shoulder beyond its 3 rad/s, near t = 0 and t = 1
    assert shading.get_label() == "over the limit"
    # a run without velocities (a saved result of an earlier version) has no velocity figure
    older = plots.Run("2R", t, q, np.zeros_like(q), arm2.chain_points(q))
    assert "velocities.png" not in [path.name for path in plots.plot_plan(older, tmp_path, **options)]


def _quarter_turn(arm, frames: int) -> plots.Run:
    """The 2R arm's shoulder from hanging down to pointing along +x, the elbow straight."""
    t = np.linspace(0.0, 1.0, frames)
    q = np.column_stack([np.linspace(-np.pi / 2, 0.0, frames), np.zeros(frames)])
    return plots.Run("quarter turn", t, q, np.zeros_like(q), arm.chain_points(q))


def _arm_pixels(image) -> np.ndarray:
    """(row, column) of the pixels in the arm's colour (matplotlib's C0, #1f77b4)."""
    rgb = np.asarray(image.convert("RGB"), int)
    return np.argwhere(np.abs(rgb - [31, 119, 180]).sum(axis=2) < 60)


def test_the_gif_shows_the_arm_where_each_frame_puts_it(tmp_path, arm2):
    from PIL import Image

    run = _quarter_turn(arm2, 3)
    path = plots.write_motion_video(tmp_path / "motion.gif", run.t_s, [run], fps=5, speed=0.5)
    with Image.open(path) as gif:
        assert gif.n_frames == 3 and gif.size == (600, 600)
        centres = []
        for k in (0, 2):
            gif.seek(k)
            pixels = _arm_pixels(gif)
            assert len(pixels) > 500, f"frame {k} shows no arm"
            centres.append(pixels.mean(axis=0))
    (row0, col0), (row2, col2) = centres
    assert row0 > 300 + 60 and abs(col0 - col2) > 100 and col2 > col0  # down first (below the centre), then right
    assert [p.name for p in tmp_path.iterdir()] == ["motion.gif"]  # no temporary file left


def test_the_mp4_has_a_frame_per_motion_time(tmp_path, arm2):
    import imageio_ffmpeg

    run = _quarter_turn(arm2, 10)
    path = plots.write_motion_video(tmp_path / "motion.mp4", run.t_s, [run], fps=10)
    assert path.read_bytes()[4:8] == b"ftyp"  # an MP4 (ISO base media) file
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert frames == 10 and seconds == pytest.approx(1.0, abs=0.11)


def test_an_mp4_without_any_ffmpeg_says_what_to_install(monkeypatch, tmp_path):
    import sys

    monkeypatch.setattr(plots.shutil, "which", lambda name: None)
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # as if it were not installed
    with pytest.raises(plots.VideoWriterMissing, match=r"install it on PATH .*pip install 'abc-traj\[video\]'"):
        plots.check_video_writer(tmp_path / "motion.mp4")
    plots.check_video_writer(tmp_path / "motion.gif")  # a GIF needs only Pillow

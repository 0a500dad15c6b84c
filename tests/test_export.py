"""Exports for a controller: read back and held to the plan's polynomials' boundary conditions,
its own samples and Pinocchio's torques."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import PLANAR_2R, REPO, abc_traj

from abc_traj.io import export
from abc_traj.io.saved import load_result


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """A 2R plan with an obstacle, written by the plan command."""
    out = tmp_path_factory.mktemp("export") / "plan"
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "plan.py"), str(PLANAR_2R), "--evals", "1500",
                           "--obstacle", "0.30", "-0.30", "0.05", "--no-replay", "--quiet", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode in (0, 3), proc.stderr
    return out / "result.json"


def _points(path: Path) -> dict:
    document = yaml.safe_load(path.read_text())
    points = document["points"]
    return {
        "names": document["joint_names"],
        "t": np.array([p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in points]),
        **{key: np.array([p[key] for p in points], float)
           for key in ("positions", "velocities", "accelerations", "effort")},
    }


def test_the_ros_trajectory_at_a_rate_keeps_the_plans_boundary_conditions(planned, tmp_path):
    proc = abc_traj("export", planned, "--format", "ros", "--rate", 250, "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    document = json.loads(planned.read_text())
    solution = document["solution"]
    read = _points(tmp_path / "trajectory.yaml")
    assert read["names"] == document["robot"]["joints"] == ["shoulder", "elbow"]
    duration = sum(solution["segment_times"])
    t = read["t"]
    np.testing.assert_allclose(t[:-1], np.arange(len(t) - 1) / 250, atol=1e-9)  # every 4 ms from the start ...
    assert t[-1] == pytest.approx(duration, abs=1e-9) and t[-1] - t[-2] <= 1 / 250 + 1e-9  # ... and the end
    # The motion starts at rest at q_start and ends at rest at q_goal (docs/METHOD.md §2).
    np.testing.assert_allclose(read["positions"][0], solution["q_start"], atol=1e-12)
    np.testing.assert_allclose(read["positions"][-1], solution["q_goal"], atol=1e-9)
    for key in ("velocities", "accelerations"):
        np.testing.assert_allclose(read[key][[0, -1]], 0.0, atol=1e-9)
    # Resampled points lie on the planned motion: near its dense samples' straight-line interpolation.
    samples = document["samples"]
    between = np.array([np.interp(t, samples["t"], column) for column in np.asarray(samples["q"]).T]).T
    np.testing.assert_allclose(read["positions"], between, atol=1e-4)
    assert "effort" in (tmp_path / "trajectory.yaml").read_text()


def test_at_the_plans_own_samples_the_export_is_the_saved_motion(planned, tmp_path):
    proc = abc_traj("export", planned, "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    samples = json.loads(planned.read_text())["samples"]
    read = _points(tmp_path / "trajectory.yaml")
    np.testing.assert_allclose(read["t"], samples["t"], atol=1e-9)
    np.testing.assert_allclose(read["positions"], samples["q"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(read["velocities"], samples["qd"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(read["accelerations"], samples["qdd"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(read["effort"], samples["tau"], rtol=1e-9, atol=1e-9)  # Pinocchio's RNEA, as planned


def test_the_via_points_angles_and_velocities_are_met_at_their_times(planned):
    saved = load_result(planned)
    solution = saved.document["solution"]
    via_time = solution["segment_times"][0]
    motion = export.exported_motion(saved, rate_hz=1 / via_time)  # the grid's second point is the via point
    np.testing.assert_allclose(motion.t_s[1], via_time, rtol=1e-12)
    np.testing.assert_allclose(motion.q_rad[1], solution["via_q"][0], atol=1e-9)
    np.testing.assert_allclose(motion.qd_rad_s[1], solution["via_qd"][0], atol=1e-9)


def test_the_csv_export_at_a_rate_has_a_row_per_point_with_units(planned, tmp_path):
    proc = abc_traj("export", planned, "--format", "csv", "--rate", 100, "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "trajectory.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][:3] == ["t_s", "q_shoulder_rad", "q_elbow_rad"] and rows[0][-2:] == ["tip_x_m", "tip_y_m"]
    duration = sum(json.loads(planned.read_text())["solution"]["segment_times"])
    grid = int(np.floor(duration * 100 + 1e-9)) + 1  # 0, 10 ms, ... within the motion
    on_grid = abs(duration * 100 - round(duration * 100)) <= 1e-9
    assert len(rows) - 1 == grid + (not on_grid)  # and its end, where that is not on the grid
    assert float(rows[-1][0]) == pytest.approx(duration, rel=1e-9)
    assert [float(v) for v in rows[-1][-2:]] == pytest.approx(json.loads(planned.read_text())["scenario"]["goal"],
                                                              abs=1e-6)


def test_a_retimed_motion_is_resampled_through_its_own_samples(planned, tmp_path):
    """A time-optimal motion has no polynomials: the spline through its angles and velocities."""
    document = json.loads(planned.read_text())
    t = np.asarray(document["samples"]["t"])
    scale = 0.5  # the same path twice as fast: q(t/0.5), its velocities doubled
    document["retimed_samples"] = {"t": (t * scale).tolist(), "q": document["samples"]["q"],
                                   "qd": (np.asarray(document["samples"]["qd"]) / scale).tolist(),
                                   "tau": document["samples"]["tau"]}
    retimed = tmp_path / "result.json"
    retimed.write_text(json.dumps(document))
    saved = load_result(retimed, PLANAR_2R)
    motion = export.exported_motion(saved, rate_hz=1000)
    trajectory_q = export.exported_motion(load_result(planned), rate_hz=500).q_rad  # the plan at t/scale
    count = min(len(motion.t_s), len(trajectory_q)) - 1
    np.testing.assert_allclose(motion.q_rad[:count], trajectory_q[:count], atol=1e-6)


def test_ros_time_carries_nanoseconds_into_seconds():
    assert export.ros_time(1.5) == (1, 500_000_000)
    assert export.ros_time(0.9999999999) == (1, 0)
    assert export.ros_time(0.0) == (0, 0)


@pytest.mark.parametrize("args, message", [
    (["--rate", "0"], "must be a number of Hz in (0, 100000]"),
    (["--rate", "nan"], "must be a number of Hz in (0, 100000]"),
    (["--rate", "fast"], "must be a number of Hz, not 'fast'"),
    (["--format", "mat"], "invalid choice: 'mat'"),
])
def test_bad_export_options_are_one_line_exit_2_and_write_nothing(planned, tmp_path, args, message):
    out = tmp_path / "out"
    proc = abc_traj("export", planned, "--out", out, *args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert not out.exists()


def test_a_retimed_result_without_velocities_is_refused_in_one_sentence(planned, tmp_path):
    document = json.loads(planned.read_text())
    document["retimed_samples"] = {key: document["samples"][key] for key in ("t", "q", "tau")}
    retimed = tmp_path / "result.json"
    retimed.write_text(json.dumps(document))
    proc = abc_traj("export", retimed, "--urdf", PLANAR_2R, "--out", tmp_path / "out")
    assert proc.returncode == 2
    assert "its samples have no velocities (qd)" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()

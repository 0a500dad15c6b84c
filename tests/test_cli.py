"""The command line end to end, through a subprocess, as a user runs it."""

import json
import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import ERD_ROBOTS, HUMAN_ARM, PLANAR_2R, REPO, abc_traj, child_signals

from abc_traj.model.robot import PlanarArm
from abc_traj.planning.planner import REPAIR_MIN_EVALS, REPAIR_SHARE
from abc_traj.planning.problem import PlanningProblem

PLAN = REPO / "scripts" / "plan.py"
OUTPUTS = {
    "result.json",
    "trajectory.csv",
    "joint_angles.png",
    "velocities.png",
    "torques.png",
    "convergence.png",
    "motion.png",
    "replay.html",
}
SPEC_KEYS = {
    "robot": {"urdf", "joints", "tip", "plane"},
    "scenario": {"start", "goal", "obstacles", "weights", "torque_limits", "gravity"},
    "optimizer": {"name", "colony_size", "max_evals", "limit", "seed", "nfev", "wall_time_s"},
    "solution": {"x", "q_start", "q_goal", "via_q", "via_qd", "segment_times"},
    "fitness": {"f", "f_f", "f_ot", "f_q", "f_c", "t_T", "f_ob", "min_clearance", "feasible"},
    "samples": {"t", "q", "qd", "qdd", "tau", "tip"},
    "history": {"nfev", "best_f"},
}
# The free-workspace 2R optimum: wait 0.1 s at the start, turn stretched in 0.1 s.
KNOWN_OPTIMUM_X = np.array([-np.pi / 2, 0.0, 0.0, 0.0, 0.1, 0.1])


def run_plan(*args, cwd=None):
    return subprocess.run(
        [sys.executable, str(PLAN), *map(str, args), "--no-replay", "--quiet"],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


def load_result(out: Path) -> dict:
    assert {p.name for p in out.iterdir()} == OUTPUTS
    return json.loads((out / "result.json").read_text())


def check_samples(document: dict, urdf: Path) -> None:
    """Dense samples rise from 0 to t_T, start at q_start, end at q_goal at rest, τ = RNEA."""
    for section, keys in SPEC_KEYS.items():
        assert keys <= set(document[section]), section
    samples = {k: np.array(v) for k, v in document["samples"].items()}
    t = samples["t"]
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert t[-1] == pytest.approx(document["fitness"]["t_T"], rel=1e-12)
    assert t[-1] == pytest.approx(sum(document["solution"]["segment_times"]), rel=1e-12)
    np.testing.assert_allclose(samples["q"][0], document["solution"]["q_start"], atol=1e-12)
    np.testing.assert_allclose(samples["q"][-1], document["solution"]["q_goal"], atol=1e-8)
    np.testing.assert_allclose(samples["qd"][[0, -1]], 0.0, atol=1e-7)
    np.testing.assert_allclose(samples["qdd"][[0, -1]], 0.0, atol=1e-6)
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    for k in range(0, len(t), 25):
        expected = pin.rnea(model, data, samples["q"][k], samples["qd"][k], samples["qdd"][k])
        np.testing.assert_allclose(samples["tau"][k], expected, atol=1e-9)
    arm = PlanarArm(urdf)
    np.testing.assert_allclose(samples["tip"], arm.tip_position(samples["q"]), atol=1e-12)
    np.testing.assert_allclose(samples["tip"][-1], document["scenario"]["goal"], atol=1e-6)


@pytest.mark.slow
def test_2r_small_budget_end_to_end(tmp_path):
    out = tmp_path / "out"
    proc = run_plan(PLANAR_2R, "--evals", 500, "--out", out)
    assert proc.returncode == 0, proc.stderr
    document = load_result(out)
    check_samples(document, PLANAR_2R)
    # The hybrid never exceeds the budget and spends its search share in full; what the timing
    # repair did not need of its reserve is left unspent.
    assert document["optimizer"]["method"] == "hybrid"
    repair_reserve = max(int(REPAIR_SHARE * 500), min(REPAIR_MIN_EVALS, 500 // 4))
    assert 500 - repair_reserve <= document["optimizer"]["nfev"] <= 500
    assert document["scenario"]["start"] == [0.0, -0.6096]
    assert "straight down at full reach" in proc.stdout
    for term in ("f_ot", "f_q", "f_c", "t_T", "feasible", "min clearance", "peak torque", "evaluations"):
        assert term in proc.stdout
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header.startswith("t_s,q_shoulder_rad,q_elbow_rad,qd_shoulder")
    assert header.endswith("tau_elbow_Nm,tip_x_m,tip_y_m")


@pytest.mark.slow
def test_3r_human_arm_at_the_papers_points(tmp_path):
    out = tmp_path / "out"
    proc = run_plan(HUMAN_ARM, "--start", 0, -0.76, "--goal", 0.76, 0, "--evals", 400, "--out", out)
    assert proc.returncode == 0, proc.stderr
    document = load_result(out)
    check_samples(document, HUMAN_ARM)
    assert len(document["solution"]["x"]) == 9


@pytest.mark.slow
def test_same_seed_same_result(tmp_path):
    docs = []
    for name in ("a", "b"):
        proc = run_plan(PLANAR_2R, "--evals", 300, "--seed", 7, "--out", tmp_path / name)
        assert proc.returncode == 0, proc.stderr
        docs.append(load_result(tmp_path / name))
    assert docs[0]["solution"]["x"] == docs[1]["solution"]["x"]
    assert docs[0]["history"] == docs[1]["history"]


@pytest.mark.slow
def test_free_2r_with_the_papers_budget_reaches_the_known_optimum(tmp_path, arm2):
    # the paper's model: no velocity limits (the optimum turns the shoulder at 29.5 rad/s)
    known = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), velocity_limits_rad_s="none").fitness(KNOWN_OPTIMUM_X)[0]
    proc = run_plan(PLANAR_2R, "--velocity-limits", "none", "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    document = load_result(tmp_path / "out")
    assert 0.97 * 20_000 <= document["optimizer"]["nfev"] <= 20_000
    assert document["fitness"]["f"] == pytest.approx(known, rel=1e-3)
    assert document["fitness"]["feasible"]


@pytest.mark.slow
def test_the_default_plan_keeps_the_urdfs_velocity_limits_and_shows_its_speeds(tmp_path):
    proc = subprocess.run([sys.executable, str(PLAN), PLANAR_2R, "--no-replay", "--out", tmp_path / "out"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    document = load_result(tmp_path / "out")
    assert document["scenario"]["velocity_limits"] == [10.0, 10.0]  # robots/planar_2r.urdf's
    assert document["fitness"]["feasible"]
    speeds = np.abs(np.array(document["samples"]["qd"])).max(axis=0)
    assert np.all(speeds <= 10.0) and speeds[0] > 9.9  # the fastest plan rides the shoulder's limit
    np.testing.assert_allclose(document["fitness"]["peak_velocity"], speeds)
    assert re.search(r"peak speed +shoulder 10 / 10 rad/s, elbow [0-9.e-]+ / 10 rad/s", proc.stdout)
    # the timing repair stretched the search's best point for the dense check: the report and the
    # progress bar (which follow the search) give both the search's f and the plan's
    scale, searched = document["optimizer"]["time_scale"], document["history"]["best_f"][-1]
    assert scale > 1 and document["fitness"]["f"] > searched
    planned = document["fitness"]["f"]
    assert (f"stretched x{scale:.6g} so that the dense check keeps the torque and velocity limits"
            f" (the search's best f: {searched:.6g})") in proc.stdout
    assert f"best feasible f {searched:.6g}, the plan's {planned:.6g} (timing x{scale:.6g})" in proc.stderr
    replanned = run_plan("--scene", tmp_path / "out" / "result.json", "--velocity-limits", "none",
                         "--out", tmp_path / "free")
    assert replanned.returncode == 0, replanned.stderr
    assert load_result(tmp_path / "free")["fitness"]["f"] < document["fitness"]["f"]  # the limit costs time


@pytest.mark.slow
def test_obstacle_case_is_feasible_with_positive_clearance(tmp_path):
    proc = run_plan(PLANAR_2R, "--obstacle", 0.30, -0.30, 0.05, "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    document = load_result(tmp_path / "out")
    fitness = document["fitness"]
    assert fitness["feasible"]
    assert fitness["min_clearance"] > 0
    # The dense samples in the file are clear of the true circle too (checked independently).
    arm = PlanarArm(PLANAR_2R)
    chain = arm.chain_points(np.array(document["samples"]["q"]))
    s = np.linspace(0, 1, 50)[:, None]
    for a, b in zip(chain[:, :-1].reshape(-1, 2), chain[:, 1:].reshape(-1, 2), strict=True):
        points = a + s * (b - a)
        assert np.min(np.linalg.norm(points - [0.30, -0.30], axis=1)) > 0.05


@pytest.mark.slow
def test_double_pendulum_runs_without_torque_limits(tmp_path):
    urdf = ERD_ROBOTS / "double_pendulum_description/urdf/double_pendulum.urdf"
    proc = run_plan(urdf, "--evals", 200, "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert "no torque limit is given" in proc.stdout
    document = load_result(tmp_path / "out")
    assert document["scenario"]["torque_limits"] == [None, None]
    assert document["fitness"]["f_ot"] == 0.0
    with_limits = run_plan(urdf, "--evals", 200, "--torque-limits", 0.5, 0.5, "--out", tmp_path / "limited")
    limited = json.loads((tmp_path / "limited/result.json").read_text())
    assert limited["scenario"]["torque_limits"] == [0.5, 0.5]
    # 0 for a feasible plan, 3 for one that is not (so tight, it is not)
    assert with_limits.returncode == (0 if limited["fitness"]["feasible"] else 3) == 3, with_limits.stderr


def test_weights_by_name_change_the_defaults(tmp_path):
    proc = run_plan(PLANAR_2R, "--evals", 300, "--weights", "f_q=3", "t_T=0.5", "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    document = json.loads((tmp_path / "out/result.json").read_text())
    assert document["scenario"]["term_weights"] == {"f_ot": 1.0, "f_q": 3.0, "f_c": 2.0, "t_T": 0.5}
    assert document["scenario"]["weights"] == [1.0, 3.0, 2.0, 0.5]
    fitness = document["fitness"]
    weighted = fitness["f_ot"] + 3 * fitness["f_q"] + 2 * fitness["f_c"] + 0.5 * fitness["t_T"]
    assert fitness["f_f"] == pytest.approx(weighted)
    assert "f_q  " in proc.stdout and "(weight 3)" in proc.stdout


@pytest.mark.slow
def test_robots_of_example_robot_data_are_listed_and_planned_by_name(tmp_path):
    listed = subprocess.run([sys.executable, str(PLAN), "--list-robots"], capture_output=True, text=True)
    assert listed.returncode == 0, listed.stderr
    assert "erd:double_pendulum_simple" in listed.stdout and "2 joints" in listed.stdout
    proc = run_plan("erd:double_pendulum_simple", "--evals", 300, "--no-replay", "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    document = json.loads((tmp_path / "out/result.json").read_text())
    assert document["robot"]["urdf"].endswith("double_pendulum_simple.urdf")
    assert document["scenario"]["joint_margin_rad"] == 0.01


def test_every_shape_plans_and_its_result_carries_the_shape(tmp_path):
    out = tmp_path / "out"
    proc = run_plan(PLANAR_2R, "--obstacle", 0.45, 0.3, 0.03, "--rectangle", 0.3, -0.3, 0.08, 0.03, 30,
                    "--polygon", -0.3, 0.3, -0.2, 0.3, -0.25, 0.4, "--capsule", 0.4, 0.4, 0.5, 0.45, 0.02,
                    "--evals", 3000, "--out", out)
    assert proc.returncode == 0, proc.stderr
    obstacles = load_result(out)["scenario"]["obstacles"]
    assert [o["shape"] for o in obstacles] == ["circle", "rectangle", "polygon", "capsule"]
    assert obstacles[0] == {"shape": "circle", "center": [0.45, 0.3], "radius": 0.03}
    assert obstacles[1] == {"shape": "rectangle", "center": [0.3, -0.3], "width": 0.08, "height": 0.03,
                            "angle_deg": 30.0}
    replotted = abc_traj("plot", out / "result.json", "--out", tmp_path / "figures")  # read back and drawn
    assert replotted.returncode == 0, replotted.stderr
    assert (tmp_path / "figures" / "motion.png").stat().st_size > 0
    again = run_plan("--scene", out / "result.json", "--evals", 3000, "--out", tmp_path / "again")
    assert again.returncode == 0, again.stderr
    assert load_result(tmp_path / "again")["scenario"]["obstacles"] == obstacles
    assert load_result(tmp_path / "again")["solution"]["x"] == load_result(out)["solution"]["x"]  # same seed, same plan


def test_help_explains_options_with_units():
    proc = subprocess.run([sys.executable, str(PLAN), "--help"], capture_output=True, text=True)
    assert proc.returncode == 0
    for option in ("--start", "--start-q", "--goal", "--goal-q", "--obstacle", "--rectangle", "--polygon", "--capsule",
                   "--via-points", "--colony",
                   "--evals", "--seed", "--weights", "--torque-limits", "--samples", "--mode", "--margin",
                   "--tip", "--elbow", "--out", "--no-replay"):
        assert option in proc.stdout
    assert "N·m" in proc.stdout and "rad" in proc.stdout and " m" in proc.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["missing.urdf"], "no such file"),
        ([], "give the robot"),
        (["erd:nothing"], "no robot named 'nothing'"),
        ([PLANAR_2R, "--joint-margin", -0.1], "--joint-margin"),
        ([ERD_ROBOTS / "ur_description/urdf/ur5_robot.urdf"], "not a planar arm"),
        ([PLANAR_2R, "--goal", 0.9, 0.0], "reaches only"),
        ([PLANAR_2R, "--start", 0.0, -0.9], "reaches only"),
        ([PLANAR_2R, "--obstacle", 0.0, -0.4, 0.05], "overlaps the arm in its start pose"),
        ([PLANAR_2R, "--obstacle", 0.5, 0.0, 0.05], "overlaps the arm in its goal pose"),
        ([PLANAR_2R, "--obstacle", 0.3, -0.3, -0.05], "radius must be positive"),
        ([PLANAR_2R, "--obstacle", 0.3, -0.3, 0.0], "radius must be positive"),
        ([PLANAR_2R, "--goal", "nan", 0.0], "must be a number in [-1000, 1000] m, got 'nan'"),
        ([PLANAR_2R, "--obstacle", 0.3, "nan", 0.05], "must be a number in [-1000, 1000] m"),
        ([PLANAR_2R, "--goal", 0.5], "expected 2 arguments"),
        ([PLANAR_2R, "--obstacle", 0.3, -0.3], "expected 3 arguments"),
        ([PLANAR_2R, "--rectangle", 0.3, -0.3, 0.0, 0.1, 0], "--rectangle 0.3 -0.3 0 0.1 0: a rectangle's width"),
        ([PLANAR_2R, "--rectangle", 0.0, -0.4, 0.1, 0.1, 45], "overlaps the arm in its start pose"),
        ([PLANAR_2R, "--rectangle", 0.3, -0.3, 0.1, 0.1], "expected 5 arguments"),
        ([PLANAR_2R, "--polygon", 0.3, -0.3, 0.4, -0.3, 0.35], "--polygon needs x y pairs for at least 3 points"),
        ([PLANAR_2R, "--polygon", 0.2, -0.2, 0.4, -0.2, 0.2, -0.4, 0.4, -0.4], "must go round a convex shape"),
        ([PLANAR_2R, "--polygon", 0.3, "inf", 0.4, -0.3, 0.35, -0.2], "must be a number in [-1000, 1000] m"),
        ([PLANAR_2R, "--capsule", 0.3, -0.3, 0.4, -0.2, 0], "a capsule's radius must be positive"),
        ([PLANAR_2R, "--start-q", 0.1], "needs 2 numbers"),
        ([PLANAR_2R, "--torque-limits", 45, 20, 10], "needs 2 numbers"),
        ([PLANAR_2R, "--velocity-limits", 10, 10, 10], "--velocity-limits needs 2 numbers"),
        ([PLANAR_2R, "--velocity-limits", 0, 10], "must be a number in (0, 1000000] rad/s, got '0'"),
        ([PLANAR_2R, "--time-limit", 0], "argument --time-limit: must be a number in (0, 1000000] s, got '0'"),
        ([PLANAR_2R, "--weights", 1, 2, 2], "--weights takes four numbers"),
        ([PLANAR_2R, "--weights", "jerk=1"], "no cost term named 'jerk'"),
        ([PLANAR_2R, "--weights", "f_q=-1"], "argument --weights f_q: must be a number in [0, 1000000]"),
        ([PLANAR_2R, "--colony", 7], "even"),
        ([PLANAR_2R, "--evals", "many"], "must be a whole number from 2 to 10000000, got 'many'"),
        ([PLANAR_2R, "--samples", 1], "must be a whole number from 2 to 1000"),
        ([PLANAR_2R, "--tip", "hand"], "no frame 'hand'"),
        ([HUMAN_ARM, "--elbow", "up"], "2-link arms"),
        ([PLANAR_2R, "--mode", "greedy"], "invalid choice"),
        ([PLANAR_2R, "--method", "simplex"],
         "invalid choice: 'simplex' (choose from 'hybrid', 'paper', 'feasibility', 'polish', 'sequential', 'ABC', "),
        ([PLANAR_2R, "--method", "scipy DE", "--colony", 10], "--colony sets the bee colony of --method hybrid, "
         "paper and its variants, not of --method scipy DE"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "out"
    proc = run_plan(*args, "--out", out, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert message in lines[0]
    assert "Traceback" not in proc.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_broken_xml_is_one_line(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    proc = run_plan(broken, "--out", tmp_path / "out")
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "not valid XML" in proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_polish_spends_its_share_inside_the_budget(tmp_path):
    # the paper's model: its penalised f knows no velocity limits, so its short run would break them
    proc = run_plan(PLANAR_2R, "--method", "paper", "--evals", 600, "--polish", "--velocity-limits", "none",
                    "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    optimizer = load_result(tmp_path / "out")["optimizer"]
    assert optimizer["nfev"] <= 600 and optimizer["polish"] is True
    assert 0 < optimizer["polish_nfev"] <= 60


def served_url(proc: subprocess.Popen) -> str:
    """The live replay's URL, once the command has printed it."""
    for line in proc.stdout:
        match = re.search(r"(http://127\.0\.0\.1:\d+/static/)", line)
        if match:
            return match.group(1)
    pytest.fail(f"no replay URL printed: {proc.stderr.read()}")


@pytest.mark.slow
def test_live_replay_is_served_on_loopback_until_ctrl_c(tmp_path):
    """Without --no-replay: the URL is printed, the page is served, Ctrl-C ends it cleanly."""
    proc = subprocess.Popen(
        [sys.executable, str(PLAN), str(PLANAR_2R), "--evals", "200", "--quiet", "--out", str(tmp_path / "out")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=child_signals(),
    )
    try:
        url = served_url(proc)
        page = urllib.request.urlopen(url, timeout=10).read().decode()
        assert "<html" in page.lower()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, proc.stderr.read()
    with pytest.raises(OSError):
        urllib.request.urlopen(url, timeout=2)


def start_long_plan(out: Path, *ignored: signal.Signals) -> subprocess.Popen:
    """A plan with a budget far beyond the test's patience, once its optimisation has begun."""
    proc = subprocess.Popen(
        [sys.executable, str(PLAN), str(PLANAR_2R), "--evals", "10000000", "--no-replay", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=child_signals(*ignored),
    )
    for line in proc.stdout:  # the optimisation starts after this line
        if line.startswith("decision vector"):
            break
    time.sleep(1.0)
    return proc


def test_ctrl_c_during_the_optimisation_writes_nothing(tmp_path):
    out = tmp_path / "out"
    proc = start_long_plan(out)
    try:
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert "interrupted (SIGINT)" in stderr and "Traceback" not in stderr
    assert not out.exists()


@pytest.mark.slow
def test_started_with_ctrl_c_ignored_it_stays_ignored_and_sigterm_still_ends_it_cleanly(tmp_path):
    """As under nohup or in a shell script's background job: SIGINT is ignored, SIGTERM is not.
    The command stops at the first signal it takes, so SIGINT then SIGTERM ends it by SIGTERM
    (143) only if SIGINT was ignored (it would be 130)."""
    out = tmp_path / "out"
    proc = start_long_plan(out, signal.SIGINT)
    try:
        proc.send_signal(signal.SIGINT)
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, stderr
    assert "interrupted (SIGTERM)" in stderr and "Traceback" not in stderr
    assert not out.exists()


@pytest.mark.slow
def test_the_live_replay_of_a_command_started_with_ctrl_c_ignored_stops_on_sigterm(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, str(PLAN), str(PLANAR_2R), "--evals", "200", "--quiet", "--out", str(tmp_path / "out")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=child_signals(signal.SIGINT),
    )
    try:
        url = served_url(proc)
        proc.send_signal(signal.SIGINT)
        time.sleep(1.0)  # time enough to stop, were SIGINT not ignored
        assert proc.poll() is None, proc.stderr.read()
        assert "<html" in urllib.request.urlopen(url, timeout=10).read().decode().lower()
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    assert "Stopping the replay server." in stdout and "Traceback" not in stderr
    with pytest.raises(OSError):
        urllib.request.urlopen(url, timeout=2)


@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGHUP])
def test_the_live_replay_keeps_an_ignored_ctrl_c_ignored_and_stops_on_sigterm_or_sighup(default_signals, capsys,
                                                                                        stop):
    from abc_traj.cli.command import _serve
    from abc_traj.io.outputs import SignalGuard

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    seen = {}

    def serve():  # stands in for the live server, which waits for KeyboardInterrupt
        seen[signal.SIGINT] = signal.getsignal(signal.SIGINT)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.1)
        os.kill(os.getpid(), stop)
        time.sleep(5.0)
        pytest.fail(f"{stop.name} did not stop the server")

    with SignalGuard() as guard:
        assert _serve("abc-traj-plan", serve, guard) == 0
    assert seen == {signal.SIGINT: signal.SIG_IGN} and guard.received == stop
    assert "Stopping the replay server." in capsys.readouterr().out
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


# ------------------------------------------------------------------------- abc-traj command
FIRST_FORMAT = REPO / "tests" / "data" / "result_format_0_1_0.json"  # result.json of version 0.1.0


@pytest.mark.slow
def test_report_gives_the_resolved_joint_angles_and_the_time_optimal_reference(tmp_path):
    proc = run_plan(PLANAR_2R, "--evals", 300, "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    document = load_result(tmp_path / "out")
    start_q = re.search(r"start q +shoulder (\S+), elbow (\S+) rad +\(from the start point\)", proc.stdout)
    assert start_q and [float(v) for v in start_q.groups()] == pytest.approx(document["solution"]["q_start"], abs=1e-4)
    assert re.search(r"goal q +shoulder \S+, elbow \S+ rad +\(from the goal point\)", proc.stdout)
    reference = document["time_optimal"]
    assert reference["applied"] is False and reference["duration_s"] < document["fitness"]["t_T"]
    line = re.search(r"time-optimal +(\S+) s on the same path, torque and velocity limits \(toppra\): (\S+) s, (\d+) %",
                     proc.stdout)
    assert line and float(line.group(1)) == pytest.approx(reference["duration_s"], rel=1e-3)
    assert int(line.group(3)) == round(100 * reference["saved_fraction"])


@pytest.mark.slow
def test_a_horizontal_plane_is_not_called_straight_down(tmp_path):
    flat = tmp_path / "flat_2r.urdf"
    flat.write_text(PLANAR_2R.read_text().replace('rpy="1.5707963267948966 0 0"', 'rpy="0 0 0"'))  # joint axes up
    assert PlanarArm(flat).plane.normal @ [0, 0, 1] == pytest.approx(1.0)
    proc = run_plan(flat, "--evals", 100, "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert "straight down" not in proc.stdout and "straight out" not in proc.stdout
    assert "start: (0, -0.6096) m, along -y (the plane is not vertical" in proc.stdout
    vertical = run_plan(PLANAR_2R, "--evals", 100, "--out", tmp_path / "vertical")
    assert "straight down at full reach" in vertical.stdout


@pytest.mark.slow
def test_replay_of_an_earlier_format_and_a_new_result_writes_one_page(tmp_path):
    new = tmp_path / "new"
    assert run_plan(PLANAR_2R, "--evals", 200, "--out", new).returncode == 0
    proc = abc_traj("replay", FIRST_FORMAT, new / "result.json", "--no-serve", "--out", tmp_path / "page", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "page").iterdir()) == ["replay.html"]
    text = (tmp_path / "page" / "replay.html").read_text()
    config_script = re.search(r'<script type="application/json" id="replay-config">(.*?)</script>', text, re.S)
    config = json.loads(config_script.group(1))
    # the earlier file names no method (the paper's ABC planned it); the new one names the default's
    labels = [p["label"].split(" (")[0] for p in config["panels"]]
    assert labels == ["planar_2r, abc seed 0", "planar_2r, hybrid seed 0"]
    assert len({p["colour"] for p in config["panels"]}) == 2
    assert "feasible NO (dense check)" in config["panels"][0]["lines"]
    durations = [json.loads(f.read_text())["fitness"]["t_T"] for f in (FIRST_FORMAT, new / "result.json")]
    assert config["motion_s"] == pytest.approx(max(durations))  # one time axis, as long as the longest


@pytest.mark.parametrize(
    "args, message",
    [
        (["replay", "missing.json", "--no-serve"], "cannot replay 'missing.json': no such file"),
        (["replay", "broken.json", "--no-serve"], "cannot replay 'broken.json': it is not valid JSON"),
        (["plot", "broken.json"], "cannot plot 'broken.json': it is not valid JSON"),
        (["export", "broken.json"], "cannot export 'broken.json': it is not valid JSON"),
        (["replay", "--no-serve"], "the following arguments are required: RESULT.json"),
        (["draw"], "unknown command 'draw'"),
        ([], "a command is needed"),
    ],
)
def test_saved_results_that_cannot_be_read_are_one_line_exit_2(tmp_path, args, message):
    (tmp_path / "broken.json").write_text('{"robot": ')
    proc = abc_traj(*args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.json"]


def test_plot_redraws_the_figures_of_a_saved_result(tmp_path):
    proc = abc_traj("plot", FIRST_FORMAT, "--out", tmp_path / "figures")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == [
        "convergence.png", "joint_angles.png", "motion.png", "torques.png", "velocities.png"]


@pytest.mark.slow
def test_abc_traj_plan_is_abc_traj_plan(tmp_path):
    proc = abc_traj("plan", PLANAR_2R, "--evals", 100, "--no-replay", "--quiet", "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in (tmp_path / "out").iterdir()} == OUTPUTS


def test_every_registered_optimiser_is_a_method_and_a_missing_dependency_is_one_sentence(monkeypatch):
    from abc_traj.cli.args import build_parser, build_problem
    from abc_traj.io.inputs import BadInput
    from abc_traj.optimize import registry as optimisers

    monkeypatch.setattr(optimisers, "_REGISTRY", dict(optimisers._REGISTRY))  # leave the registry as it was
    optimisers.register("pattern search", requires="no_module_of_this_name")(optimisers.get("random search"))
    parser = build_parser()
    (method,) = [action for action in parser._actions if action.dest == "method"]
    assert list(method.choices) == ["hybrid", "paper", "feasibility", "polish", "sequential", *optimisers.names()]
    args = parser.parse_args([str(PLANAR_2R), "--method", "pattern search"])
    with pytest.raises(BadInput, match="--method pattern search needs the Python module no_module_of_this_name"):
        build_problem(args)


@pytest.mark.parametrize("argv, message", [
    (["--method", "polish", "--update", "sequential"], "--mode, --update and --polish choose variants"),
    (["--method", "polish", "--colony", "20", "--evals", "10"], "--polish leaves 90% of --evals to the ABC"),
])
def test_a_named_variant_is_refused_with_settings_that_contradict_it(argv, message):
    from abc_traj.cli.args import build_parser, build_problem
    from abc_traj.io.inputs import BadInput

    with pytest.raises(BadInput, match=message):
        build_problem(build_parser().parse_args([str(PLANAR_2R), *argv]))


@pytest.mark.slow
def test_a_registered_optimiser_plans_from_the_command_line_and_its_result_plans_again(tmp_path):
    from abc_traj.planning.hybrid import repair_evaluations

    out = tmp_path / "out"
    proc = run_plan(PLANAR_2R, "--method", "random search", "--evals", 300, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "method random search, 300 evaluations" in proc.stdout and "ABC colony" not in proc.stdout
    document = load_result(out)
    # the search has all but the timing repair's share, the repair at least one dense check (10) of that share
    searched = 300 - repair_evaluations(300)
    assert document["optimizer"]["method"] == "random search" and searched + 10 <= document["optimizer"]["nfev"] <= 300
    again = run_plan("--scene", out / "result.json", "--out", tmp_path / "again")
    assert again.returncode == 0, again.stderr
    assert load_result(tmp_path / "again")["solution"]["x"] == document["solution"]["x"]


def test_a_plan_written_that_is_not_feasible_exits_with_3(tmp_path):
    # Holding the 2R arm's goal pose against gravity alone needs 1.05 and 0.26 N·m: no motion keeps these.
    proc = run_plan(PLANAR_2R, "--evals", 200, "--torque-limits", 0.5, 0.2, "--out", tmp_path / "out")
    assert proc.returncode == 3, proc.stderr
    assert "the plan written is not feasible (exit code 3" in proc.stderr and "Traceback" not in proc.stderr
    fitness = load_result(tmp_path / "out")["fitness"]
    assert fitness["feasible"] is False and len(fitness["no_feasible_motion"]) == 2
    assert proc.stdout.count("no motion can be feasible: holding the goal pose against gravity alone") == 4


@pytest.mark.slow
def test_a_retimed_plan_reports_the_retimed_motions_numbers_with_the_planned_timings_beside(tmp_path):
    out = tmp_path / "out"
    proc = run_plan(PLANAR_2R, "--obstacle", 0.30, -0.30, 0.05, "--evals", 300, "--retime", "--out", out)
    assert proc.returncode == 0, proc.stderr
    document = load_result(out)
    planned, retimed = document["fitness"], document["retimed_fitness"]
    reference = document["time_optimal"]
    assert SPEC_KEYS["fitness"] <= set(retimed) and SPEC_KEYS["fitness"] <= set(planned)  # keys only added
    assert retimed["t_T"] == reference["duration_s"] == pytest.approx(document["retimed_samples"]["t"][-1])
    assert retimed["t_T"] < planned["t_T"] / 5 and retimed["feasible"] and retimed["infeasibility"] == []
    assert retimed["peak_torque"] == reference["peak_torque"] != planned["peak_torque"]
    coal, coal_planned = retimed["exact_clearance"], planned["exact_clearance"]
    assert 0 < coal["time_s"] < retimed["t_T"] < coal_planned["time_s"]  # on the retimed clock
    assert 0 < retimed["min_clearance_time_s"] < retimed["t_T"]

    def line(label: str) -> str:
        (found,) = [row for row in proc.stdout.splitlines() if row.startswith(f"  {label} ")]
        return found

    assert line("f").split()[1] == f"{retimed['f']:.6g}" and line("f").endswith(f"planned timing: {planned['f']:.6g}")
    assert line("t_T").split()[1] == f"{retimed['t_T']:.6g}"
    assert line("t_T").endswith(f"planned timing: {planned['t_T']:.6g}")
    peaks, peaks_planned = line("peak torque").split("planned timing:")
    assert f"shoulder {retimed['peak_torque'][0]:.3g} / 45 N·m" in peaks
    assert f"shoulder {planned['peak_torque'][0]:.3g} / 45 N·m" in peaks_planned
    clearance = proc.stdout.split("  min clearance  ")[1].splitlines()
    assert f"{coal['clearance_m'] * 1000:.2f} mm" in clearance[0] and f"at t = {coal['time_s']:.4g} s" in clearance[0]
    assert clearance[2].strip().startswith("planned timing:")
    assert f"at t = {coal_planned['time_s']:.4g} s" in clearance[2]
    # abc-traj replay gives the same numbers on its page's panel and on the terminal
    replayed = abc_traj("replay", out / "result.json", "--no-serve", "--out", tmp_path / "page")
    assert replayed.returncode == 0, replayed.stderr
    assert f"  t_T {retimed['t_T']:.4g} s" in replayed.stdout and f"t = {coal['time_s']:.4g} s" in replayed.stdout
    assert f"planned timing: f {planned['f']:.4g}, t_T {planned['t_T']:.4g} s, feasible yes" in replayed.stdout


# --------------------------------------------------------------------------- result.json checked first
FIRST_RESULT = REPO / "tests" / "data" / "result_format_0_1_0.json"


def _in_process(argv: list[str]) -> tuple[int, str]:
    """``abc-traj ARGV`` run in this process: its exit code and stderr (an uncaught exception
    fails the test with its traceback)."""
    import contextlib
    import io

    from abc_traj.cli import tool_main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = tool_main(argv)
    return code, err.getvalue()


@pytest.mark.parametrize("change, message", [
    (lambda d: d["fitness"].update(peak_torque=["a", "b"]), "fitness.peak_torque[1] must be a number, got a string"),
    (lambda d: d.update(time_optimal={"duration_s": "long"}), "time_optimal.duration_s must be a number, got a str"),
    (lambda d: d["scenario"].update(obstacles={"shape": "circle"}), "scenario.obstacles must be an array"),
    (lambda d: d["scenario"].update(gravity=[0, 0, "down"]), "scenario.gravity[3] must be a number in"),
    (lambda d: d["samples"].update(q=[[0.0, 0.0]] * 100), "its samples disagree in length"),
    (lambda d: d["history"].update(nfev="all"), "history.nfev must be an array"),
    (lambda d: d["samples"].update(t=[0.0, 1e12], q=[[0, 0], [1, 1]], tau=[[0, 0], [0, 0]]),
     "its motion lasts 1e+12 s"),
])
@pytest.mark.parametrize("command", ["replay", "plot"])
def test_replay_and_plot_refuse_a_result_that_does_not_fit_its_schema_in_one_sentence(tmp_path, command, change,
                                                                                     message):
    document = json.loads(FIRST_RESULT.read_text())
    change(document)
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    extra = ["--no-serve"] if command == "replay" else []
    code, error = _in_process([command, str(path), *extra, "--out", str(tmp_path / "out")])
    assert code == 2 and len(error.strip().splitlines()) == 1 and message in error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]


def _mutations():
    from hypothesis import strategies as st

    scalars = st.one_of(st.none(), st.integers(-10, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                        st.booleans(), st.text(max_size=6))
    values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(
        st.sampled_from(["urdf", "shape", "center", "radius", "seed", "x"]), inner, max_size=3), max_leaves=6)
    places = [("robot", "urdf"), ("robot", "tip"), ("robot", "joints"), ("scenario", "goal"), ("scenario", "margin_m"),
              ("scenario", "obstacles"), ("scenario", "torque_limits"), ("scenario", "weights"), ("scenario", "mode"),
              ("scenario", "gravity"), ("scenario", "via_points"), ("optimizer", "seed"), ("optimizer", "method"),
              ("optimizer", "max_evals"), ("optimizer", "colony_size"), ("solution", "q_start"), ("solution", "z"),
              ("fitness", "f"), ("fitness", "peak_torque"), ("samples", "t"), ("samples", "q"), ("history", "best_f"),
              ("scenario",), ("solution",), ("optimizer",), ("time_optimal",)]
    return st.lists(st.tuples(st.sampled_from(places), st.booleans(), values), min_size=1, max_size=2)


@pytest.mark.slow
def test_a_result_of_any_shape_replays_and_plans_again_or_is_one_sentence_and_exit_2(tmp_path_factory):
    from hypothesis import HealthCheck, given, settings

    base = json.loads(FIRST_RESULT.read_text())
    base["robot"]["urdf"] = str(PLANAR_2R)

    @settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(changes=_mutations())
    def check(changes):
        document = json.loads(json.dumps(base))
        for place, drop, value in changes:
            container = document
            for key in place[:-1]:
                container = container.setdefault(key, {}) if isinstance(container, dict) else {}
            if isinstance(container, dict):
                if drop:
                    container.pop(place[-1], None)
                else:
                    container[place[-1]] = value
        folder = tmp_path_factory.mktemp("result")
        path = folder / "result.json"
        path.write_text(json.dumps(document))
        for argv in (["replay", str(path), "--no-serve", "--out", str(folder / "replay")],
                     ["plan", "--scene", str(path), "--evals", "200", "--samples", "8", "--no-replay", "--quiet",
                      "--out", str(folder / "plan")]):
            code, error = _in_process(argv)
            assert "Traceback" not in error
            if code == 2:
                assert len(error.strip().splitlines()) == 1 and ": error: " in error
            else:
                assert code in (0, 3), error

    check()


def test_a_scene_file_is_never_command_line_text(tmp_path, monkeypatch):
    """A scene's values are values, not options: a robot or tip that reads like an option is a
    file name or a frame name."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.toml").write_text('robot = "--out=7"\n')
    code, error = _in_process(["plan", "--scene", "scene.toml", "--no-replay", "--quiet", "--out", "out"])
    assert code == 2 and len(error.strip().splitlines()) == 1 and "--out=7" in error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_replay_writes_the_motion_as_a_gif_and_an_mp4_beside_the_page(tmp_path):
    from PIL import Image

    proc = abc_traj("replay", FIRST_FORMAT, "--no-serve", "--out", tmp_path / "page", "--gif", tmp_path / "a.gif",
                    "--mp4", tmp_path / "a.mp4", "--fps", 4)
    assert proc.returncode == 0, proc.stderr
    frames = int(re.search(r"a\.gif: (\d+) frames at 4 frames a second, ([\d.]+)× real time", proc.stdout).group(1))
    assert frames > 2 and (tmp_path / "page" / "replay.html").exists()
    with Image.open(tmp_path / "a.gif") as gif:
        assert gif.n_frames == frames
    assert (tmp_path / "a.mp4").read_bytes()[4:8] == b"ftyp"


@pytest.mark.parametrize("args, message", [
    (["--gif", "motion.png"], "--gif 'motion.png' must name a .gif file"),
    (["--mp4", "motion.gif"], "--mp4 'motion.gif' must name a .mp4 file"),
    (["--gif", "a/b/motion.gif"], "--gif 'a/b': its parent folder"),
    (["--gif", "m.gif", "--fps", "0"], "must be a number of frames a second in [1, 60]"),
])
def test_bad_video_options_are_one_line_exit_2_and_write_nothing(tmp_path, args, message):
    proc = abc_traj("replay", FIRST_FORMAT, "--no-serve", "--out", "page", *args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert list(tmp_path.iterdir()) == []

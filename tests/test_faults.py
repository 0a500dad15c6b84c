"""Faults a hostile user can cause, against the command line's contract.

The contract: bad input ends with exit code 2 and one sentence on stderr, no traceback, nothing
written; SIGINT or SIGTERM at any instant leaves no staging folder and either the earlier
result in --out untouched or the complete new one. Every case starts from an earlier good
result in --out and checks that it survives.
"""

from __future__ import annotations

import ctypes
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import PLANAR_2R, REPO, broken_2r, child_signals
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from abc_traj.cli import main

PLAN = REPO / "scripts" / "plan.py"
OUTPUTS = {"result.json", "trajectory.csv", "joint_angles.png", "velocities.png", "torques.png", "convergence.png",
           "motion.png", "replay.html"}
SMALL_RUN = ["--evals", "300", "--no-replay", "--quiet"]


def strict_load(text: str) -> dict:
    """json.loads that refuses NaN and Infinity (they are not JSON)."""
    def refuse(token):
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def earlier_result(tmp_path_factory) -> dict[str, bytes]:
    """The files of a good earlier run (seed 1), made once."""
    out = tmp_path_factory.mktemp("earlier") / "out"
    proc = subprocess.run([sys.executable, str(PLAN), str(PLANAR_2R), *SMALL_RUN, "--seed", "1", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    files = snapshot(out)
    assert set(files) == OUTPUTS
    strict_load(files["result.json"].decode())
    return files


@pytest.fixture
def out(tmp_path, earlier_result) -> Path:
    """--out holding the earlier result."""
    folder = tmp_path / "out"
    folder.mkdir()
    for name, data in earlier_result.items():
        (folder / name).write_bytes(data)
    return folder


def assert_refused(code: int, stderr: str, message: str) -> None:
    lines = stderr.strip().splitlines()
    assert code == 2, stderr
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    assert message in lines[0], lines[0]


def run_main(capfd, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    captured = capfd.readouterr()
    return code, captured.out, captured.err


# ------------------------------------------------------------------------- broken URDFs
MASS1 = "link[@name='link1']/inertial/mass"
SHOULDER, ELBOW = "joint[@name='shoulder']", "joint[@name='elbow']"


@pytest.mark.slow
@pytest.mark.parametrize(
    "changes, message",
    [
        ([(MASS1, "value", "-0.175")], "the mass -0.175 kg is negative"),
        ([("link[@name='link1']/inertial/inertia", "izz", "-1e-3")], "negative principal moment"),
        ([(MASS1, "value", "nan")], 'value="nan" must be a finite number'),
        ([(MASS1, "value", "abc")], 'value="abc" must be a finite number'),
        ([(f"{SHOULDER}/limit", "lower", "2"), (f"{SHOULDER}/limit", "upper", "1")],
         "the lower position limit 2 rad is above the upper one 1 rad"),
        ([(f"{ELBOW}/axis", "xyz", "0 0 0")], "the axis (0, 0, 0) has no direction"),
        ([(f"{ELBOW}/origin", "xyz", "0.3048 nan 0")], "must be 3 finite numbers"),
        ([(f"{ELBOW}/limit", "effort", "inf")], "must be a finite number"),
        ([(ELBOW, "name", "shoulder")], "joint 'shoulder' is not unique"),
        ([(SHOULDER, None, None)], "Pinocchio cannot build a model"),  # base_link and link1: two roots
        ([("*", None, None)], "Pinocchio cannot build a model"),
    ],
)
def test_a_broken_urdf_is_one_sentence_and_the_earlier_result_survives(tmp_path, out, earlier_result,
                                                                        capfd, changes, message):
    urdf = broken_2r(tmp_path, *changes)
    code, _, stderr = run_main(capfd, urdf, *SMALL_RUN, "--out", out)
    assert_refused(code, stderr, message)
    assert snapshot(out) == earlier_result


def test_what_a_urdf_leaves_out_is_said_before_the_run(tmp_path, capfd):
    urdf = broken_2r(tmp_path, ("link[@name='link2']/inertial", None, None))
    code, stdout, stderr = run_main(capfd, urdf, *SMALL_RUN, "--out", tmp_path / "out")
    assert code == 0, stderr
    assert "link(s) link2 have no mass in the URDF" in stdout


# --------------------------------------------------------------------------------- numbers
@pytest.mark.slow
@pytest.mark.parametrize(
    "args, message",
    [
        (["--seed", "-1"], "--seed: must be a whole number from 0 to 4294967295, got '-1'"),
        (["--evals", "1000000000000"], "--evals: must be a whole number from 2 to 10000000"),
        (["--evals", "1e20"], "--evals: must be a whole number from 2 to 10000000, got '1e20'"),
        (["--via-points", "100000"], "--via-points: must be a whole number from 1 to 20"),
        (["--samples", "10000000"], "--samples: must be a whole number from 2 to 1000"),
        (["--colony", "1e9"], "--colony: must be a whole number from 4 to 1000"),
        (["--method", "paper", "--evals", "6", "--colony", "12", "--polish"],
         "--polish leaves 90% of --evals to the ABC"),
        (["--weights", "1e308", "1e308", "1e308", "1e308"], "--weights: must be a number in [0, 1000000]"),
        (["--gravity", "0", "0", "-1e300"], "--gravity: must be a number in [-1000, 1000] m/s², got '-1e300'"),
        (["--margin", "-1e-3"], "--margin: must be a number in [0, 100] m"),
        (["--torque-limits", "45", "-2e1"], "--torque-limits: must be a number in (0, 1000000] N·m"),
        (["--start-q", "1e400", "0"], "--start-q: must be a number in [-100, 100] rad"),
        (["--obstacle", "0.015", "-0.3", "0.01"], "and the safety margin 0.01 m overlaps the arm in its start pose"),
        (["--obstacle", "0.3", "-0.3", "0.05", "--margin", "100"], "overlaps the arm in its start pose"),
    ],
)
def test_a_number_out_of_range_says_the_range_and_the_earlier_result_survives(out, earlier_result, capfd,
                                                                               args, message):
    code, _, stderr = run_main(capfd, PLANAR_2R, *SMALL_RUN, *args, "--out", out)
    assert_refused(code, stderr, message)
    assert snapshot(out) == earlier_result


@pytest.mark.slow
def test_negative_numbers_in_scientific_notation_are_read_as_numbers(tmp_path, capfd):
    code, _, stderr = run_main(capfd, PLANAR_2R, *SMALL_RUN, "--start", "0.3", "-5e-1",
                               "--gravity", "0", "0", "-9.81e0", "--out", tmp_path / "out")
    assert code == 0, stderr
    document = strict_load((tmp_path / "out" / "result.json").read_text())
    assert document["scenario"]["start"] == [0.3, -0.5]
    assert document["scenario"]["gravity"] == [0.0, 0.0, -9.81]


# ---------------------------------------------------------------------------------- folders
def drop_root_file_permissions() -> None:
    """In the child: without CAP_DAC_OVERRIDE / CAP_DAC_READ_SEARCH, root obeys permission bits."""
    if os.geteuid() == 0:
        libc = ctypes.CDLL(None, use_errno=True)
        for capability in (1, 2):
            if libc.prctl(24, capability, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
                raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def run_plan(*args, cwd=None, env=None, preexec_fn=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(PLAN), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, preexec_fn=preexec_fn, timeout=300)


def test_an_empty_out_is_refused_and_nothing_is_written_here(tmp_path, capfd, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, stderr = run_main(capfd, PLANAR_2R, *SMALL_RUN, "--out", "")
    assert_refused(code, stderr, "--out: must name a folder, got an empty name")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda base: (base / "file").write_text("x") and base / "file", "exists and is not a folder"),
        (lambda base: (base / "file").write_text("x") and base / "file" / "out", "does not exist"),
        (lambda base: base / "missing" / "out", "its parent folder"),
        (lambda base: (base / "link").symlink_to(base / "nowhere") or base / "link", "symbolic link to"),
        (lambda base: (base / "loop").symlink_to(base / "loop") or base / "loop" / "out", "cannot write there"),
        (lambda base: base / ("x" * 300), "File name too long"),
    ],
)
def test_a_folder_problem_is_one_sentence(tmp_path, capfd, make, message):
    target = make(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    code, _, stderr = run_main(capfd, PLANAR_2R, *SMALL_RUN, "--out", target)
    assert_refused(code, stderr, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.slow
@pytest.mark.parametrize("locked", ["out", "parent"])
def test_an_unwritable_folder_is_refused_and_the_earlier_result_survives(tmp_path, out, earlier_result, locked):
    target = out if locked == "out" else tmp_path / "new" / "out"
    target.parent.mkdir(exist_ok=True)
    folder = out if locked == "out" else target.parent
    folder.chmod(0o555)
    try:
        proc = run_plan(PLANAR_2R, *SMALL_RUN, "--out", target, preexec_fn=drop_root_file_permissions)
    finally:
        folder.chmod(0o755)
    assert_refused(proc.returncode, proc.stderr, "Permission denied")
    assert snapshot(out) == earlier_result
    assert not target.exists() or locked == "out"


@pytest.mark.slow
def test_an_ascii_terminal_gets_the_report_with_replacement_characters(tmp_path):
    env = dict(os.environ, PYTHONIOENCODING="ascii")
    proc = run_plan(PLANAR_2R, *SMALL_RUN, "--out", tmp_path / "out", env=env)
    assert proc.returncode == 0, proc.stderr
    assert "N?m" in proc.stdout and "Traceback" not in proc.stderr
    assert set(p.name for p in (tmp_path / "out").iterdir()) == OUTPUTS


# ---------------------------------------------------------------------------------- signals
def handles_sigterm(pid: int) -> bool:
    """True once the process has a SIGTERM handler (Linux: the SigCgt mask in /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(re.search(r"^SigCgt:\s*([0-9a-f]+)", status, re.MULTILINE).group(1), 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


def staging_left(folder: Path) -> list[str]:
    return [p.name for p in folder.rglob(".abc-traj*")]


# Which point of the run a signal hits is drawn from this seed; "write" aims at the last phase
# (plots, replay page, moving the files), the rest at any instant from the start.
SIGNAL_CASES = [(signum, phase, k) for signum in (signal.SIGINT, signal.SIGTERM)
                for phase, count in (("any", 2), ("write", 4)) for k in range(count)]


@pytest.mark.slow
@pytest.mark.parametrize("signum, phase, k", SIGNAL_CASES,
                         ids=[f"{signal.Signals(s).name}-{p}-{k}" for s, p, k in SIGNAL_CASES])
def test_a_signal_at_a_random_instant_leaves_the_earlier_or_the_complete_new_result(
        tmp_path, out, earlier_result, signum, phase, k):
    rng = np.random.default_rng([signum, k, phase == "write"])
    proc = subprocess.Popen(
        [sys.executable, str(PLAN), str(PLANAR_2R), "--evals", "2000", "--seed", "2", "--no-replay",
         "--quiet", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=child_signals(),
    )
    try:
        if phase == "any":  # any instant once the program handles signals (before that, Python starts)
            while not handles_sigterm(proc.pid) and proc.poll() is None:
                time.sleep(0.001)
            time.sleep(rng.uniform(0.0, 4.0))
        else:
            for line in proc.stdout:  # the report's last line comes just before the files are written
                if line.lstrip().startswith("evaluations"):
                    break
            time.sleep(rng.uniform(0.0, 1.5))
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "Traceback" not in stderr, stderr
    assert len(stderr.strip().splitlines()) <= 1, stderr
    # A signal that lands after the results are in place, while Python shuts down (it restores
    # the default handlers then), ends the process by the signal itself: -signum.
    assert proc.returncode in (0, 128 + signum, -signum), (proc.returncode, stderr)
    assert staging_left(out.parent) == []
    now = snapshot(out)
    assert set(now) == OUTPUTS
    changed = {name for name in OUTPUTS if now[name] != earlier_result[name]}
    assert changed in (set(), OUTPUTS), f"a mix of old and new files: {sorted(changed)} changed"
    if changed:
        assert proc.returncode in (0, -signum)
        assert strict_load(now["result.json"].decode())["optimizer"]["seed"] == 2
    else:
        assert proc.returncode == 128 + signum and "nothing written" in stderr


# ---------------------------------------------------------------------------- fresh machine
def test_the_readme_test_command_sets_up_a_fresh_machine_and_ci_runs_it_verbatim():
    """One command does the whole set-up (venv, test extra, Chromium) and CI runs exactly it."""
    readme = (REPO / "README.md").read_text()
    block = re.search(r"Run the tests.*?```bash\n(.*?)\n```", readme, re.DOTALL).group(1).strip()
    assert block in (REPO / ".ci" / "run").read_text().splitlines()
    script = REPO / block.split()[-1]
    assert block == f"bash {script.relative_to(REPO)}"
    text = script.read_text()
    for step in ("python3 -m venv .venv", "pip install -q -e '.[test]'", "apt-get install -y -qq chromium",
                 ".venv/bin/ruff check .", "-m pytest"):
        assert step in text, step


# ---------------------------------------------------------------------------- special files
ABC_TRAJ = Path(sys.executable).parent / "abc-traj"
FIRST_FORMAT = REPO / "tests" / "data" / "result_format_0_1_0.json"  # a result.json of version 0.1.0

# (what is given, the command with the special file at {}, the start of the refusal)
SPECIAL_INPUTS = {
    "scene": ([sys.executable, PLAN, "--scene", "{}", *SMALL_RUN], "cannot read the scene file"),
    "urdf": ([sys.executable, PLAN, "{}", *SMALL_RUN], "cannot read URDF"),
    "replay": ([ABC_TRAJ, "replay", "{}", "--no-serve"], "cannot replay"),
    "plot": ([ABC_TRAJ, "plot", "{}"], "cannot plot"),
    "replay --urdf": ([ABC_TRAJ, "replay", FIRST_FORMAT, "--urdf", "{}", "--no-serve", "--out", "page"], "its URDF"),
    "batch table": ([ABC_TRAJ, "batch", "{}", "--quiet"], "cannot read the task list"),
    "batch robot": ([ABC_TRAJ, "batch", "tasks.csv", "--quiet"], "the robot file"),
}


@pytest.mark.slow
@pytest.mark.parametrize("given, special", [(given, "fifo") for given in SPECIAL_INPUTS]
                         + [("scene", "/dev/zero"), ("replay", "/dev/zero"), ("batch robot", "/dev/zero")])
def test_a_fifo_or_a_device_as_an_input_file_is_one_sentence_at_once(tmp_path, given, special):
    """A FIFO opened for reading would wait for a writer, deaf to SIGINT and SIGTERM; /dev/zero never ends."""
    path = Path(special)
    if special == "fifo":
        path = tmp_path / "special.json" if given in ("replay", "plot") else tmp_path / "special.toml"
        os.mkfifo(path)
    (tmp_path / "tasks.csv").write_text(f"robot,start,goal\n{path},0 -0.6,0.6 0\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    command, message = SPECIAL_INPUTS[given]
    proc = subprocess.run([str(part).replace("{}", str(path)) for part in command], capture_output=True, text=True,
                          cwd=tmp_path, timeout=60)
    assert_refused(proc.returncode, proc.stderr, message)
    assert "not a regular file" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before


# ----------------------------------------------------------------------------------- sizes
def test_more_obstacles_than_allowed_are_refused_before_the_checks_that_cost_memory(tmp_path, capfd):
    far = ["--obstacle", "5", "5", "0.001"] * 101
    code, _, stderr = run_main(capfd, PLANAR_2R, *SMALL_RUN, *far, "--out", tmp_path / "out")
    assert_refused(code, stderr, "101 obstacles, but at most 100 are allowed")
    assert not (tmp_path / "out").exists()


def test_an_out_path_too_long_for_its_files_is_refused_before_planning(tmp_path, capfd):
    parent = tmp_path
    while len(os.fsencode(parent)) < 3800:
        parent = parent / ("d" * 200)
    parent.mkdir(parents=True)
    out = parent / ("o" * (4050 - len(os.fsencode(parent))))
    code, stdout, stderr = run_main(capfd, PLANAR_2R, *SMALL_RUN, "--out", out)
    assert_refused(code, stderr, "the path is too long")
    assert "decision vector" not in stdout  # refused up front, not after the plan
    assert list(parent.iterdir()) == []


# ------------------------------------------------------------------------ a failing terminal
@pytest.mark.slow
@pytest.mark.parametrize("stdout", ["a full disk", "a pipe closed after one line", "closed"])
def test_a_report_that_stdout_cannot_take_loses_no_plan(tmp_path, stdout):
    out = tmp_path / "out"
    command = [sys.executable, str(PLAN), str(PLANAR_2R), *SMALL_RUN, "--out", str(out)]
    if stdout == "a full disk":
        with open("/dev/full", "w") as full:
            proc = subprocess.run(command, stdout=full, stderr=subprocess.PIPE, text=True, timeout=300)
        stderr = proc.stderr
    elif stdout == "closed":
        proc = subprocess.run(command, stderr=subprocess.PIPE, text=True, timeout=300,
                              preexec_fn=lambda: os.close(1))
        stderr = proc.stderr
    else:  # as "plan.py ... | head -1" does
        proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert proc.stdout.readline().startswith("robot:")
        proc.stdout.close()
        stderr = proc.stderr.read()
        proc.wait(timeout=300)
    assert "Traceback" not in stderr, stderr
    lines = stderr.strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1, stderr
    assert "the report could not be written to stdout" in lines[0] and f"the results are in {out}/" in lines[0]
    assert set(snapshot(out)) == OUTPUTS
    strict_load((out / "result.json").read_text())


# ------------------------------------------------------------- signals in every command
def start(command: list, *, stdout=subprocess.PIPE) -> subprocess.Popen:
    return subprocess.Popen([str(part) for part in command], stdout=stdout, stderr=subprocess.PIPE, text=True,
                            preexec_fn=child_signals())


def finish(proc: subprocess.Popen) -> tuple[str, str]:
    try:
        return proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()


FIGURES = {"joint_angles.png", "torques.png", "convergence.png", "motion.png"}
SAVED_CASES = [(command, signum, k) for command in ("replay", "plot")
               for signum, count in ((signal.SIGINT, 1), (signal.SIGTERM, 2), (signal.SIGHUP, 1)) for k in range(count)]


@pytest.mark.slow
@pytest.mark.parametrize("command, signum, k", SAVED_CASES,
                         ids=[f"{c}-{signal.Signals(s).name}-{k}" for c, s, k in SAVED_CASES])
def test_a_signal_at_a_random_instant_of_replay_or_plot_leaves_the_earlier_or_the_new_files(
        tmp_path, earlier_result, command, signum, k):
    """plot writes next to the user's result.json by default; replay into its --out."""
    saved = tmp_path / "saved"
    saved.mkdir()
    for name, data in earlier_result.items():
        (saved / name).write_bytes(data)
    folder, names = (saved, FIGURES) if command == "plot" else (tmp_path / "page", {"replay.html"})
    folder.mkdir(exist_ok=True)
    (folder / "replay.html").write_bytes(earlier_result["replay.html"])
    inodes = {name: (folder / name).stat().st_ino for name in names}
    extra = ["--no-serve", "--out", folder] if command == "replay" else []
    proc = start([ABC_TRAJ, command, saved / "result.json", *extra])
    rng = np.random.default_rng([signum, k, command == "plot"])
    guarded = False
    while proc.poll() is None and not (guarded := handles_sigterm(proc.pid)):
        time.sleep(0.001)
    assert guarded, "the command ended without ever guarding against signals"
    time.sleep(rng.uniform(0.0, 3.0))
    proc.send_signal(signum)
    _, stderr = finish(proc)
    assert "Traceback" not in stderr, stderr
    assert len(stderr.strip().splitlines()) <= 1, stderr
    assert proc.returncode in (0, 128 + signum, -signum), (proc.returncode, stderr)
    assert [p.name for p in tmp_path.rglob(".*")] == []  # no staging folder, no temporary file
    replaced = {name for name in names if (folder / name).stat().st_ino != inodes[name]}
    assert replaced in (set(), names), f"a mix of old and new files: {sorted(replaced)} replaced"
    if proc.returncode == 128 + signum:
        assert replaced == set() and "nothing written" in stderr
    else:
        assert replaced == names


@pytest.mark.slow
def test_sighup_while_planning_is_handled_as_sigterm(tmp_path, out, earlier_result):
    proc = start([sys.executable, PLAN, PLANAR_2R, "--evals", "10000000", "--no-replay", "--out", out])
    for line in proc.stdout:  # the optimisation starts after this line
        if line.startswith("decision vector"):
            break
    time.sleep(1.0)
    proc.send_signal(signal.SIGHUP)  # the terminal closed
    _, stderr = finish(proc)
    assert proc.returncode == 129 and "interrupted (SIGHUP); nothing written" in stderr, stderr
    assert "Traceback" not in stderr
    assert snapshot(out) == earlier_result and staging_left(out.parent) == []


@pytest.mark.slow
@pytest.mark.parametrize("command", ["plan", "replay"])
def test_sighup_while_serving_stops_the_live_server(tmp_path, command):
    import urllib.request

    if command == "plan":
        proc = start([sys.executable, PLAN, PLANAR_2R, "--evals", "200", "--quiet", "--out", tmp_path / "out"])
    else:
        proc = start([ABC_TRAJ, "replay", FIRST_FORMAT, "--out", tmp_path / "page"])
    try:
        for line in proc.stdout:
            match = re.search(r"(http://127\.0\.0\.1:\d+/static/)", line)
            if match:
                break
        else:
            pytest.fail(f"no replay URL printed: {proc.stderr.read()}")
        url = match.group(1)
        assert "<html" in urllib.request.urlopen(url, timeout=10).read().decode().lower()
        proc.send_signal(signal.SIGHUP)
        stdout, stderr = finish(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and "Traceback" not in stderr, stderr
    assert "Stopping the replay server." in stdout
    with pytest.raises(OSError):  # the server process is gone with it
        urllib.request.urlopen(url, timeout=2)
    assert staging_left(tmp_path) == []


@pytest.mark.slow
def test_the_live_server_ends_with_its_command_even_when_that_is_killed(tmp_path):
    import urllib.request

    proc = start([ABC_TRAJ, "replay", FIRST_FORMAT, "--out", tmp_path / "page"])
    try:
        url = next(m.group(1) for line in proc.stdout if (m := re.search(r"(http://127\.0\.0\.1:\d+/static/)", line)))
        proc.kill()  # no handler runs, no atexit hook
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            urllib.request.urlopen(url, timeout=1)
        except OSError:
            return
        time.sleep(0.2)
    pytest.fail("the live server outlived its command")


# ------------------------------------------------------------------ degenerate geometry
# Shapes as a hostile user writes them: slivers, needles, specks, repeated and collinear vertices,
# capsules whose ends nearly meet, sizes of rounding noise. Each is refused in one sentence or made
# robust; none may reach native code (coal, the compiled kernels) in a form that crashes it.
SLIVER = ["--polygon", "0.3", "-0.3", "0.5", "-0.3", "0.4", "-0.299999999"]  # 1e-9 m thick: coal's hull crashed
THICKNESS_M = st.sampled_from([0.0, 1e-300, 1e-15, 1e-12, 1e-9, 1e-7, 9.99e-7, 1.5e-6, 1e-5, 0.02])


@st.composite
def degenerate_shapes(draw) -> tuple[str, list[float]]:
    """A shape's option and numbers: (shape, [numbers of its command-line option])."""
    x, y = draw(st.floats(-0.5, 0.5)), draw(st.floats(-0.5, 0.5))
    length = draw(st.sampled_from([0.0, 1e-9, 1e-6, 0.05, 0.2]))
    turn = draw(st.floats(0, 2 * np.pi))
    thin = draw(THICKNESS_M)
    u, v = np.array([np.cos(turn), np.sin(turn)]), np.array([-np.sin(turn), np.cos(turn)])
    kind = draw(st.sampled_from(["triangle", "needle", "repeats", "collinear", "rectangle", "capsule", "circle"]))
    start, end = np.array([x, y]), np.array([x, y]) + length * u
    if kind == "triangle":  # a sliver: its apex `thin` off the base
        points = [start, end, 0.5 * (start + end) + thin * v]
    elif kind == "needle":
        points = [start, end, end + thin * v, start + thin * v]
    elif kind == "repeats":  # a triangle with a vertex given twice, or nearly so
        points = [start, start + thin * u, end, end + 0.05 * v]
    elif kind == "collinear":  # a vertex on an edge, or `thin` off it
        points = [start, 0.5 * (start + end) - thin * v, end, end + 0.05 * v]
    if kind in ("triangle", "needle", "repeats", "collinear"):
        return "--polygon", [float(c) for point in points for c in point]
    if kind == "rectangle":
        return "--rectangle", [x, y, length, thin, float(np.degrees(turn))]
    if kind == "capsule":
        return "--capsule", [*start, *end, thin]
    return "--obstacle", [x, y, thin]


def _shape(option: str, numbers: list[float]):
    from abc_traj.batch.runner import _obstacle

    name = {"--polygon": "polygon", "--rectangle": "rectangle", "--capsule": "capsule", "--obstacle": "circle"}[option]
    return _obstacle((name, *numbers))


def _one_sentence(error: str) -> None:
    assert error and "\n" not in error.strip() and "Traceback" not in error, error


@settings(max_examples=200, derandomize=True, deadline=None)
@given(degenerate_shapes())
def test_a_degenerate_shape_is_refused_in_one_sentence_or_measured_by_coal_and_the_kernels(arm2, shape):
    """The shape as the command line, scene files and the batch's task lists make it (one
    constructor), then every native measure of it: coal's clearance and the compiled kernels."""
    from abc_traj.motion import fused
    from abc_traj.motion.collision import exact_clearance

    try:
        obstacle = _shape(*shape)
    except ValueError as exc:
        _one_sentence(str(exc))
        return
    q = np.array([[-1.5, 0.0], [0.3, 0.8], [-0.6, -1.2]])
    exact = exact_clearance(arm2, [obstacle], q, np.arange(3.0))
    assert exact is not None and np.isfinite(exact.clearance_m) and abs(exact.clearance_m) < 2
    vertices, _, normals, offsets, reach, inflated_sizes, sizes, _, _ = fused.compiled_obstacles([obstacle], 0.01)
    assert all(np.all(np.isfinite(a)) for a in (vertices, normals, offsets, reach, inflated_sizes, sizes))
    assert np.all(sizes > 0)


@pytest.mark.slow
# capfd is shared by the examples: each reads what it printed, so nothing carries over
@settings(max_examples=4, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(shape=degenerate_shapes())
@example(shape=("--polygon", [0.3, -0.3, 0.5, -0.3, 0.4, -0.3 + 1.5e-6]))  # the thinnest taken: planned
@example(shape=("--capsule", [0.3, -0.3, 0.3 + 1e-9, -0.3, 0.05]))  # ends that nearly meet: a disc
def test_degenerate_shapes_are_planned_batched_and_replayed_or_refused_in_one_sentence(
        tmp_path_factory, capfd, earlier_result, shape):
    from abc_traj.batch.runner import BadBatchInput, plan_task, tasks_from_csv
    from abc_traj.cli import tool_main

    option, numbers = shape
    tmp = tmp_path_factory.mktemp("shape")
    capfd.readouterr()
    # plan
    code, _, err = run_main(capfd, PLANAR_2R, option, *numbers, "--evals", "60", "--no-replay", "--quiet",
                            "--seed", "0", "--out", tmp / "plan")
    assert code in (0, 2, 3), err
    if code == 2:
        _one_sentence(err)
        assert not (tmp / "plan").exists()
    # batch: the task list is read and the plan run in this process, as a worker runs it
    name = {"--polygon": "polygon ", "--rectangle": "rectangle ", "--capsule": "capsule ", "--obstacle": ""}[option]
    tasks = tmp / "tasks.csv"
    cell = name + " ".join(map(repr, numbers))
    tasks.write_text(f"robot,start,goal,obstacles\n{PLANAR_2R},0 -0.6096,0.6096 0,{cell}\n")
    try:
        (task,) = tasks_from_csv(tasks, [0], ["paper"], evals=60)
    except BadBatchInput as exc:
        _one_sentence(str(exc))
        assert code == 2  # refused alike
    else:
        row, document = plan_task(task)
        assert row["status"] == "ok" or (row["status"] == "error" and "\n" not in row["error"]), row["error"]
    # replay: a result.json that holds the shape
    document = strict_load(earlier_result["result.json"].decode())
    document["scenario"]["obstacles"] = [_shape_dict(option, numbers)]
    saved = tmp / "result.json"
    saved.write_text(json.dumps(document))
    replayed = tool_main(["replay", str(saved), "--no-serve", "--out", str(tmp / "replay")])
    err = capfd.readouterr().err
    assert replayed in (0, 2), err
    if replayed == 2:
        _one_sentence(err)


def _shape_dict(option: str, numbers: list[float]) -> dict:
    """The JSON form of a shape as it is given, unchecked (as a hostile result.json holds it)."""
    if option == "--polygon":
        return {"shape": "polygon", "vertices": [numbers[i:i + 2] for i in range(0, len(numbers), 2)]}
    if option == "--rectangle":
        return {"shape": "rectangle", "center": numbers[:2], "width": numbers[2], "height": numbers[3],
                "angle_deg": numbers[4]}
    if option == "--capsule":
        return {"shape": "capsule", "start": numbers[:2], "end": numbers[2:4], "radius": numbers[4]}
    return {"shape": "circle", "center": numbers[:2], "radius": numbers[2]}


@pytest.mark.slow
@pytest.mark.parametrize("command", ["plan", "batch"])
def test_a_sliver_polygon_is_refused_in_one_sentence_not_a_crash(tmp_path, command):
    """A convex polygon 1 nm thick: coal's hull of it crashed the process (exit 139), and on a
    batch every worker in turn."""
    if command == "plan":
        argv = [str(PLAN), str(PLANAR_2R), *SLIVER, *SMALL_RUN, "--out", str(tmp_path / "out")]
    else:
        tasks = tmp_path / "tasks.csv"
        tasks.write_text(f"robot,start,goal,obstacles\n{PLANAR_2R},0 -0.6096,0.6096 0,polygon {' '.join(SLIVER[1:])}\n")
        argv = [str(REPO / "scripts" / "batch.py"), str(tasks), "--evals", "300", "--quiet", "--workers", "1",
                "--out", str(tmp_path / "out")]
    proc = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2, proc.stderr[-2000:]
    _one_sentence(proc.stderr)
    assert "a polygon must enclose an area at least 1e-06 m thick" in proc.stderr
    assert not (tmp_path / "out").exists()

"""Many plans on Dask: task lists, the embedded cluster, resuming, failures, and a real cluster
of a ``dask scheduler`` and two ``dask worker`` processes of which one is killed mid-batch."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import PLANAR_2R, REPO, child_signals

from abc_traj.batch import runner as batch
from abc_traj.batch.runner import TIMING_COLUMNS, PlanTask, read_table, run_batch, tasks_from_csv
from abc_traj.cli import batch as batch_cli
from abc_traj.model.robot import PlanarArm
from abc_traj.planning.planner import plan
from abc_traj.planning.problem import PlanningProblem

EVALS = 300
SEEDS = [0, 1, 2, 3]


def _write_tasks(folder: Path) -> Path:
    """Three scenes: free, obstacle, and a goal out of reach (every plan of it fails)."""
    path = folder / "tasks.csv"
    robot = os.path.relpath(PLANAR_2R, folder)
    path.write_text(
        "name,robot,start,goal,obstacles\n"
        f"free,{robot},0 -0.6096,0.6096 0,\n"
        f"obstacle,{robot},0 -0.6096,0.6096 0,0.30 -0.30 0.05\n"
        f"out of reach,{robot},0 -0.6096,1.0 0,\n"
    )
    return path


@pytest.fixture(scope="module")
def task_list(tmp_path_factory) -> list[PlanTask]:
    return tasks_from_csv(_write_tasks(tmp_path_factory.mktemp("tasks")), SEEDS, ["paper"], evals=EVALS)


@pytest.fixture(scope="module")
def embedded(task_list, tmp_path_factory):
    """The task list on the embedded LocalCluster with two workers."""
    out = tmp_path_factory.mktemp("embedded")
    summary = run_batch(task_list, out, workers=2)
    return out, summary


def _refuse(token: str):
    raise ValueError(f"not JSON: {token}")


def _results(rows: list[dict]) -> list[dict]:
    """Rows without the columns that time the run."""
    return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in rows]


# --------------------------------------------------------------------------- task lists
def test_csv_rows_times_seeds_times_methods(tmp_path):
    tasks = tasks_from_csv(_write_tasks(tmp_path), [3, 5], ["paper", "polish"], evals=1000, colony=20)
    assert len(tasks) == 3 * 2 * 2
    assert [(t.name, t.seed, t.method) for t in tasks[:4]] == [
        ("free", 3, "paper"), ("free", 3, "polish"), ("free", 5, "paper"), ("free", 5, "polish")]
    obstacle = tasks[4]
    assert obstacle.obstacles == ((0.30, -0.30, 0.05),) and obstacle.goal == (0.6096, 0.0)
    assert Path(obstacle.robot) == PLANAR_2R.resolve()  # relative to the CSV's folder
    assert all(t.evals == 1000 and t.colony == 20 for t in tasks)
    assert len({t.key for t in tasks}) == len(tasks)  # each plan its own folder
    again = tasks_from_csv(tmp_path / "tasks.csv", [3, 5], ["paper", "polish"], evals=1000, colony=20)
    assert [t.key for t in again] == [t.key for t in tasks]  # stable: a re-run finds its plans


def test_csv_rows_take_obstacles_of_every_shape_and_the_links_thickness(tmp_path):
    from abc_traj.motion.obstacles import Capsule, Circle, ConvexPolygon, Rectangle

    path = tmp_path / "tasks.csv"
    path.write_text("robot,start,goal,obstacles,link_radius\n"
                    f"{PLANAR_2R},0 -0.6096,0.6096 0,0.3 -0.3 0.05; rectangle -0.3 0.3 0.1 0.04 30; "
                    "polygon -0.3 -0.3 -0.2 -0.3 -0.25 -0.2; capsule 0.35 0.3 0.45 0.35 0.03,none\n")
    (task,) = tasks_from_csv(path, [0], ["hybrid"], evals=EVALS)
    assert task.link_radius == "none"
    assert [batch._obstacle(o) for o in task.obstacles] == [
        Circle((0.3, -0.3), 0.05), Rectangle((-0.3, 0.3), 0.1, 0.04, 30.0),
        ConvexPolygon(((-0.3, -0.3), (-0.2, -0.3), (-0.25, -0.2))), Capsule((0.35, 0.3), (0.45, 0.35), 0.03)]
    row, document = batch.plan_task(task)
    assert row["status"] == "ok", row["error"]
    assert [o["shape"] for o in document["scenario"]["obstacles"]] == ["circle", "rectangle", "polygon", "capsule"]
    assert document["scenario"]["link_radius"] == "none"
    # the table's cell reads back as the same obstacles
    assert batch._obstacles(row["obstacles"], "again") == task.obstacles


def test_tasks_in_python_accept_joint_angles():
    task = PlanTask(str(PLANAR_2R), start_q=(0.0, 0.0), goal_q=(1.0, 0.5), evals=EVALS)
    assert task.method == "hybrid" and task.colony is None  # the planner's defaults
    row, document = batch.plan_task(task)
    assert row["status"] == "ok", row["error"]
    assert document["solution"]["q_goal"] == pytest.approx([1.0, 0.5])
    assert row["f"] == document["fitness"]["f"]


@pytest.mark.parametrize("method", ["scipy DE", "random search"])
def test_a_task_plans_with_a_registered_optimiser_as_the_planner_does(method):
    """The colony of a task list (--colony) is the bee colonies' alone: the optimiser plans without it."""
    task = PlanTask(str(PLANAR_2R), (0, -0.6096), (0.6096, 0), method=method, evals=EVALS, seed=4, colony=20)
    assert task.colony is None  # its row says so
    row, document = batch.plan_task(task)
    assert row["status"] == "ok", row["error"]
    direct = plan(PlanningProblem(PlanarArm(PLANAR_2R), (0, -0.6096), (0.6096, 0)), method=method, max_evals=EVALS,
                  seed=4)
    assert document["optimizer"]["method"] == row["method"] == method
    assert row["x"] == " ".join(repr(float(v)) for v in direct.solution.x)
    assert row["f"] == direct.solution.terms.f and 0 < row["nfev"] <= EVALS


@pytest.mark.parametrize(
    "csv_text, argv, message",
    [
        (None, [], "cannot read the task list"),
        ("robot,start,goal,colour\n{robot},0 -0.6,0.6 0,red\n", [], "knows only the columns"),
        ("robot,start,goal\n{robot},0 -0.6 1,0.6 0\n", [], "must be 2 finite numbers"),
        ("robot,start,goal\n{robot},0 x,0.6 0\n", [], "must be numbers"),
        ("robot,start,goal\nmissing.urdf,0 -0.6,0.6 0\n", [], "does not exist"),
        ("robot,start\n{robot},0 -0.6\n", [], "needs its start and its goal"),
        ("robot,start,goal\n", [], "has no rows"),
        ("robot,start,goal,obstacles\n{robot},0 -0.6,0.6 0,star 0 0 1\n", [], "unknown obstacle shape 'star'"),
        ("robot,start,goal,obstacles\n{robot},0 -0.6,0.6 0,rectangle 0.3 0.3 0.1\n", [],
         "a rectangle takes the numbers CX CY W H ANGLE of --rectangle, got 3"),
        ("robot,start,goal,obstacles\n{robot},0 -0.6,0.6 0,capsule 0 0 1 1 -0.1\n", [], "radius must be positive"),
        ("robot,start,goal,link_radius\n{robot},0 -0.6,0.6 0,thick\n", [], "unknown link_radius 'thick'"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--methods", "paper,fastest"], "unknown method"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--seeds", "2-x"], "seeds are whole numbers"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--colony", "7"], "colony must be an even"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--table", "plans.xlsx"], ".csv or .parquet"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--scheduler", "tcp://127.0.0.1:9"],
         "cannot reach the dask scheduler at tcp://127.0.0.1:9: Connection refused"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--scheduler", "tcp://127.0.0.1:1"], "Connection refused"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--scheduler", "tcp://127.0.0.1:99999"], "port from 1 to 65535"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--scheduler", "bogus"], "is not tcp://HOST:PORT"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--scheduler="], "is not tcp://HOST:PORT"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--scheduler", "http://127.0.0.1:8786"], "must start with tcp://"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--seeds", "0-99999999"],
         "name 100000000 seeds, more than the 100000 plans a batch may hold"),
        ("robot,start,goal\n{robot},0 -0.6,0.6 0\n", ["--seeds", "0-49999", "--methods", "paper,polish,hybrid"],
         "1 task row × 50000 seeds × 3 methods make 150000 plans, more than the 100000 a batch may hold"),
        ("robot,start,goal\nnot_xml.urdf,0 -0.6,0.6 0\n", [], "not_xml.urdf' is not valid XML"),
        ("robot,start,goal,obstacles\n{robot},0 -0.6,0.6 0,polygon 0.3 -0.3 0.5 -0.3 0.4 -0.299999999\n", [],
         "a polygon must enclose an area at least 1e-06 m thick"),
    ],
)
def test_bad_input_is_one_line_and_exit_2_with_nothing_written(tmp_path, capsys, csv_text, argv, message):
    tasks = tmp_path / "tasks.csv"
    if csv_text is not None:
        tasks.write_text(csv_text.format(robot=PLANAR_2R))
    (tmp_path / "not_xml.urdf").write_text("robot: 2R\n")
    out = tmp_path / "out"
    code = batch_cli.main([str(tasks), "--out", str(out), "--quiet", *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("abc-traj batch: error: ") and message in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()  # not even an empty folder


@pytest.mark.parametrize(
    "obstacles, argv, message",
    [
        ("", ["--table", "../outside.csv"], "the table must be a file name in the output folder"),
        ("", ["--table", "{tmp}/outside.csv"], "the table must be a file name in the output folder"),
        (";".join(["5 5 0.001"] * 101), [], "tasks.csv line 2: 101 obstacles, but at most 100 are allowed"),
    ],
)
def test_a_table_outside_out_or_too_many_obstacles_are_refused_before_planning(tmp_path, capsys, obstacles, argv,
                                                                                message):
    tasks = tmp_path / "tasks.csv"
    tasks.write_text(f"robot,start,goal,obstacles\n{PLANAR_2R},0 -0.6,0.6 0,{obstacles}\n")
    out = tmp_path / "out"
    argv = [a.format(tmp=tmp_path) for a in argv]
    code = batch_cli.main([str(tasks), "--out", str(out), "--quiet", "--evals", "200", "--workers", "1", *argv])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("abc-traj batch: error: ") and message in err, err
    assert len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tasks.csv"]


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_or_sighup_stops_a_batch_as_ctrl_c_does(tmp_path, signum):
    tasks = _write_tasks(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen([str(Path(sys.executable).parent / "abc-traj"), "batch", str(tasks), "--evals",
                             "10000000", "--workers", "1", "--quiet", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=child_signals())
    try:
        deadline = time.monotonic() + 120
        while not out.exists() and time.monotonic() < deadline:  # made once the cluster answers
            time.sleep(0.1)
        time.sleep(1.0)
        proc.send_signal(signum)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signum, stderr
    # the last line is ours (a worker of the closing cluster may log a lost heartbeat before it)
    assert stderr.strip().splitlines()[-1] == (
        f"abc-traj batch: interrupted ({signal.Signals(signum).name}); finished plans are kept in {out}/plans and "
        "a re-run goes on from there")


@pytest.mark.parametrize("fault, message", [
    ("out under a file", "the output folder {tmp}/file/out cannot be made: {tmp}/file is not a folder"),
    ("table is a folder", "the table {tmp}/out/plans.csv exists and is a folder"),
    ("plans is a file", "the plans' folder {tmp}/out/plans exists and is not a folder"),
    ("read-only", "the output folder {tmp}/out cannot be written: {tmp}/out is read-only"),
])
def test_folder_faults_are_one_line_and_exit_2_with_nothing_written(tmp_path, capsys, monkeypatch, fault, message):
    tasks = tmp_path / "tasks.csv"
    tasks.write_text(f"robot,start,goal\n{PLANAR_2R},0 -0.6,0.6 0\n")
    out = tmp_path / "out"
    (tmp_path / "file").write_text("")
    if fault == "out under a file":
        out = tmp_path / "file" / "out"
    elif fault == "table is a folder":
        (out / "plans.csv").mkdir(parents=True)
    elif fault == "plans is a file":
        out.mkdir()
        (out / "plans").write_text("")
    else:  # as root every folder can be written: the check is os.access's
        out.mkdir()
        real_access = os.access
        monkeypatch.setattr(batch.os, "access", lambda path, mode: Path(path) != out and real_access(path, mode))
    before = sorted(tmp_path.rglob("*"))
    code = batch_cli.main([str(tasks), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == f"abc-traj batch: error: {message.format(tmp=tmp_path)}"
    assert sorted(tmp_path.rglob("*")) == before


def test_row_files_are_strict_json_and_a_failed_write_is_one_sentence(tmp_path, monkeypatch, capsys):
    row = {**batch._task_columns(PlanTask(str(PLANAR_2R), (0, -0.6), (0.6, 0))), "status": "ok", "f": float("inf"),
           "min_clearance_m": float("nan")}
    batch._record(tmp_path, row, None)
    written = json.loads((tmp_path / "plans" / row["key"] / "row.json").read_text(), parse_constant=_refuse)
    assert written["f"] is None and written["min_clearance_m"] is None
    assert batch._finished_row(tmp_path, PlanTask(str(PLANAR_2R), (0, -0.6), (0.6, 0)))["key"] == row["key"]

    def full(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(batch, "write_json", full)
    with pytest.raises(batch.BatchWriteError, match=r"^cannot write .*: No space left on device$"):
        batch._record(tmp_path, row, None)
    monkeypatch.setattr(batch_cli, "run_batch", lambda *args, **kwargs: batch._record(tmp_path, row, None))
    tasks = tmp_path / "tasks.csv"
    tasks.write_text(f"robot,start,goal\n{PLANAR_2R},0 -0.6,0.6 0\n")
    assert batch_cli.main([str(tasks), "--out", str(tmp_path / "o"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("abc-traj batch: error: cannot write") and len(err.strip().splitlines()) == 1


def test_the_end_line_counts_lost_workers_and_plans_run_again(tmp_path, monkeypatch, capsys):
    summary = batch.BatchSummary(tmp_path / "plans.csv", planned=3, skipped=0, failed=0, wall_time_s=1.0, feasible=3,
                                 lost_workers=1, retries=2)
    monkeypatch.setattr(batch_cli, "run_batch", lambda *args, **kwargs: summary)
    tasks = tmp_path / "tasks.csv"
    tasks.write_text(f"robot,start,goal\n{PLANAR_2R},0 -0.6,0.6 0\n")
    assert batch_cli.main([str(tasks), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert capsys.readouterr().out.strip() == (f"3 planned (0 failed), 0 already finished, 3 of 3 feasible; 1 worker "
                                               f"lost, 2 plans run again; wrote {tmp_path / 'plans.csv'}")


@pytest.mark.slow
def test_ctrl_c_while_the_cluster_starts_is_one_line_and_exit_130(tmp_path):
    """SIGINT arrives while the embedded cluster's workers start (from inside their start)."""
    tasks = tmp_path / "tasks.csv"
    tasks.write_text(f"robot,start,goal\n{PLANAR_2R},0 -0.6,0.6 0\n")
    script = f"""
import os, signal, sys
from distributed.deploy.spec import SpecCluster
from abc_traj.cli import batch
start_workers = SpecCluster._correct_state_internal
async def interrupted(self):  # the first call starts the workers (later ones stop them)
    SpecCluster._correct_state_internal = start_workers
    os.kill(os.getpid(), signal.SIGINT)
    return await start_workers(self)
SpecCluster._correct_state_internal = interrupted
sys.exit(batch.main([{str(tasks)!r}, "--out", {str(tmp_path / "out")!r}, "--quiet", "--workers", "1"]))
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                          preexec_fn=child_signals())
    assert proc.returncode == 130, proc.stderr
    kept = f"finished plans are kept in {tmp_path / 'out'}/plans and a re-run goes on from there"
    assert proc.stderr.strip().splitlines() == [f"abc-traj batch: interrupted (SIGINT); {kept}"]
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- the embedded cluster
@pytest.mark.slow
def test_every_plan_once_in_task_order_with_its_result(embedded, task_list):
    out, summary = embedded
    assert (summary.planned, summary.skipped, summary.failed) == (12, 0, 4)
    assert summary.feasible == sum(row["feasible"] == "True" for row in read_table(out / "plans.csv"))
    rows = read_table(out / "plans.csv")
    assert [r["key"] for r in rows] == [t.key for t in task_list]
    for row, task in zip(rows, task_list, strict=True):
        if task.name == "out of reach":  # recorded with its error; the others went on
            assert row["status"] == "error" and "UnreachableError" in row["error"] and "1 m" in row["error"]
            assert not (out / "plans" / task.key / "result.json").exists()
            continue
        assert row["status"] == "ok"
        document = json.loads((out / row["result"]).read_text())
        assert float(row["f"]) == document["fitness"]["f"]
        assert row["feasible"] == str(document["fitness"]["feasible"])
        exact = document["fitness"]["exact_clearance"]  # coal's check: with obstacles only
        assert row["exact_clearance_m"] == ("" if exact is None else repr(exact["clearance_m"]))
        assert (exact is None) == (task.name == "free")
        # clearances are empty in free space, and every row.json is strict JSON
        assert (row["min_clearance_m"] == row["swept_clearance_m"] == "") == (task.name == "free")
        json.loads((out / "plans" / row["key"] / "row.json").read_text(), parse_constant=_refuse)
        assert int(row["nfev"]) == document["optimizer"]["nfev"] <= EVALS
        assert document["optimizer"]["seed"] == task.seed


@pytest.mark.slow
def test_a_worker_plans_as_this_process_does(embedded, task_list):
    out, _ = embedded
    task = next(t for t in task_list if t.name == "obstacle" and t.seed == 2)
    problem = PlanningProblem(PlanarArm(task.robot, num_threads=1), task.start, task.goal, obstacles=task.obstacles)
    here = plan(problem, method="paper", max_evals=task.evals, seed=task.seed)
    document = json.loads((out / "plans" / task.key / "result.json").read_text())
    assert document["fitness"]["f"] == here.solution.terms.f
    np.testing.assert_array_equal(document["solution"]["x"], here.solution.x)


@pytest.mark.slow
def test_a_rerun_skips_finished_plans_and_tries_failed_ones_again(embedded, task_list, tmp_path):
    out, _ = embedded
    finished = {t.key: (out / "plans" / t.key / "result.json").stat().st_mtime_ns
                for t in task_list if t.name != "out of reach"}
    before = read_table(out / "plans.csv")
    seen = []
    summary = run_batch(task_list, out, workers=1, table="plans.parquet", progress=seen.append)
    assert (summary.planned, summary.skipped, summary.failed) == (4, 8, 4)
    assert len(seen) == 12  # the progress counts finished plans too
    for key, mtime in finished.items():
        assert (out / "plans" / key / "result.json").stat().st_mtime_ns == mtime
    parquet = read_table(out / "plans.parquet")
    assert [r["key"] for r in parquet] == [r["key"] for r in before]
    ok = [(p, c) for p, c in zip(parquet, before, strict=True) if c["status"] == "ok"]
    assert all(p["f"] == float(c["f"]) and p["x"] == c["x"] for p, c in ok)


@pytest.mark.slow
def test_command_line_plans_and_exits_1_when_a_plan_failed(tmp_path, capsys):
    tasks = _write_tasks(tmp_path)
    code = batch_cli.main([str(tasks), "--seeds", "0", "--evals", "200", "--workers", "1",
                           "--out", str(tmp_path / "o")])
    captured = capsys.readouterr()
    assert code == 1
    feasible = sum(row["feasible"] == "True" for row in read_table(tmp_path / "o" / "plans.csv"))
    assert f"3 planned (1 failed), 0 already finished, {feasible} of 3 feasible" in captured.out
    assert "failed: out of reach seed 0 hybrid: UnreachableError" in captured.err  # the default method
    assert "plans: 100%" in captured.err and "3/3" in captured.err  # the progress bar
    assert len(read_table(tmp_path / "o" / "plans.csv")) == 3
    script = subprocess.run([sys.executable, str(REPO / "scripts" / "batch.py"), str(tasks), "--seeds", "0",
                             "--evals", "200", "--out", str(tmp_path / "o"), "--quiet"],
                            capture_output=True, text=True, timeout=300)
    assert script.returncode == 1 and "1 planned (1 failed), 2 already finished" in script.stdout


# --------------------------------------------------------------------------- a real cluster
def _dask(*args: str, log: Path) -> subprocess.Popen:
    command = [str(Path(sys.executable).with_name("dask")), *args]
    # A process group of its own, so that killing it kills the worker and nothing else.
    return subprocess.Popen(command, stdout=log.open("w"), stderr=subprocess.STDOUT, process_group=0)


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


@pytest.mark.slow
def test_real_cluster_survives_a_killed_worker_with_every_plan_once(embedded, task_list, tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    processes = [_dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                       "--scheduler-file", str(scheduler_file), log=tmp_path / "scheduler.log")]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = {}
        for name in ("worker-a", "worker-b"):
            workers[name] = _dask("worker", address, "--name", name, "--nthreads", "1", "--no-nanny",
                                  "--host", "127.0.0.1", "--no-dashboard", log=tmp_path / f"{name}.log")
        processes += workers.values()
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)

        killed = {}
        state = {}

        def kill_a_busy_worker(row: dict) -> None:
            """After the first plan, kill a worker while it is planning (SIGKILL, no goodbye)."""
            if killed:
                return
            client = state["client"]
            info = client.scheduler_info()["workers"]
            for address_, keys in client.processing().items():
                name = info[address_]["name"]
                if keys and name in workers:
                    os.killpg(workers[name].pid, signal.SIGKILL)
                    workers[name].wait()
                    killed[name] = keys
                    return

        out = tmp_path / "cluster"
        summary = run_batch(task_list, out, scheduler=address, progress=kill_a_busy_worker,
                            on_start=lambda client: state.update(client=client))
        assert killed, "no worker was busy after the first plan"
        (name, keys), = killed.items()
        assert workers[name].returncode == -signal.SIGKILL and len(keys) >= 1
        assert (summary.planned, summary.failed) == (12, 4)
        # the lost worker and the plans it was running are counted, and so is the time they ran there
        assert summary.lost_workers == 1 and summary.retries >= 1
        rows = read_table(out / "plans.csv")
        assert [r["key"] for r in rows] == [t.key for t in task_list]  # every plan exactly once
        assert len({r["key"] for r in rows}) == len(rows)
        assert _results(rows) == _results(read_table(embedded[0] / "plans.csv"))
        for row in rows:
            if row["status"] == "ok":
                document = json.loads((out / row["result"]).read_text())
                reference = json.loads((embedded[0] / row["result"]).read_text())
                assert document["solution"] == reference["solution"]
                assert document["samples"] == reference["samples"]
    finally:
        for process in reversed(processes):
            _stop(process)


def test_a_task_is_the_scene_its_command_line_gives():
    from abc_traj.cli.args import build_parser, scene_of

    task = PlanTask(str(PLANAR_2R), (0, -0.6096), (0.6096, 0), obstacles=((0.3, -0.3, 0.05),
                    ("rectangle", 0.1, 0.4, 0.2, 0.1, 15.0)), link_radius="none", seed=3, evals=300)
    argv = [str(PLANAR_2R), "--start", "0", "-0.6096", "--goal", "0.6096", "0", "--obstacle", "0.3", "-0.3", "0.05",
            "--rectangle", "0.1", "0.4", "0.2", "0.1", "15", "--link-radius", "none", "--seed", "3", "--evals", "300"]
    parser = build_parser()
    assert task.scene() == scene_of(parser, parser.parse_args(argv), argv)

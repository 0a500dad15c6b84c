"""Many plans on Dask: a task list, and running it on the engine of :mod:`abc_traj.batch.dask_engine`.

:func:`run_batch` plans a list of :class:`PlanTask` (robot, start, goal, obstacles, seed, method,
budget) and writes, under its output folder::

    plans/<key>/result.json   the plan's result document (as ``abc-traj-plan`` writes it)
    plans/<key>/row.json      its row of the table, written last: the plan is finished
    plans.csv                 (or .parquet) one row per task, in task order

``<key>`` is a hash of the task's fields, so a re-run finds the plans it already has and skips
them (resumable); a plan that failed is recorded with its error, does not stop the others, and is
tried again on a re-run. Every file is written by the client, whole and then renamed into place,
so workers need no shared file system and an interrupted run leaves no half-written file
(:mod:`abc_traj.io.outputs` writes them).

Tasks come from a CSV (:func:`tasks_from_csv`, one row per start/goal/obstacle set, times seeds,
times methods) or are built in Python; :mod:`abc_traj.cli.batch` is ``abc-traj batch``. A task is
plain data: a new field needs a default, a parser in :data:`CSV_COLUMNS`, and its place in
:meth:`PlanTask.scene`, which :func:`plan_task` sets up as the command line sets up its scene.
"""

from __future__ import annotations

import contextlib
import csv
import functools
import hashlib
import io
import json
import math
import os
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..config import DEFAULTS
from ..io.inputs import (
    MAX_SCENE_BYTES,
    MAX_TABLE_BYTES,
    MAX_URDF_BYTES,
    InputFileError,
    check_input_file,
    check_obstacle_count,
    read_input_file,
)
from ..io.outputs import atomic_path, write_csv, write_json
from ..planning import methods
from .dask_engine import Attempts, BadBatchInput, map_tasks

if TYPE_CHECKING:
    from ..io.scenes import Scene

__all__ = [
    "PlanTask",
    "BatchSummary",
    "BadBatchInput",
    "BatchWriteError",
    "MAX_TASKS",
    "map_tasks",
    "plan_task",
    "expand",
    "tasks_from_csv",
    "run_batch",
    "read_table",
]

# --------------------------------------------------------------------------- plan tasks
Point = tuple[float, float]
MAX_TASKS = 100_000  # plans in one batch: days of work on a small cluster, and a task list that fits in memory


class BatchWriteError(OSError):
    """A batch's files could not be written (the message is one sentence)."""


@dataclass(frozen=True)
class PlanTask:
    """One motion to plan: robot, endpoints, obstacles, optimiser method, seed and budget.

    Give the start as a tip point (m, plane coordinates) or as joint angles (rad), and likewise
    the goal; obstacles are (cx, cy, r) circles in m, or (shape, numbers...) for any shape of
    :data:`abc_traj.motion.obstacles.SHAPES`, its numbers those of its command-line option. ``robot``
    is a URDF path that the workers can read. ``method`` is any name of
    :func:`abc_traj.planning.methods.names`; ``colony`` is that of the bee colony methods (None for the others).
    """

    robot: str
    start: Point | None = None
    goal: Point | None = None
    start_q: tuple[float, ...] | None = None
    goal_q: tuple[float, ...] | None = None
    obstacles: tuple[tuple, ...] = ()
    link_radius: str = DEFAULTS.link_radius  # "none": line links (see abc_traj.planning.problem.LINK_RADII)
    seed: int = DEFAULTS.seed
    method: str = DEFAULTS.method
    evals: int = DEFAULTS.max_evals
    colony: int | None = None  # None: the method's default
    name: str = ""

    def __post_init__(self) -> None:
        from ..planning.planner import default_colony_size
        from ..planning.problem import LINK_RADII

        if self.link_radius not in LINK_RADII:
            raise BadBatchInput(f"unknown link_radius {self.link_radius!r}; choose from {', '.join(LINK_RADII)}")
        if self.method not in methods.names():
            raise BadBatchInput(f"unknown method {self.method!r}; choose from {', '.join(methods.names())}")
        if methods.requirement(self.method):
            raise BadBatchInput(f"the method {self.method!r} needs the Python module "
                                f"{methods.requirement(self.method)}, which is not installed")
        if not methods.runs_colony(self.method):  # a task list's colony is the bee colonies' alone
            object.__setattr__(self, "colony", None)
        if self.colony is not None and (self.colony < 4 or self.colony % 2):
            raise BadBatchInput(f"the colony must be an even number of at least 4, got {self.colony}")
        if self.evals < (self.colony or default_colony_size(self.method)) // 2:
            raise BadBatchInput(f"the budget must be at least half the colony in evaluations, got {self.evals}")
        if (self.start is None) == (self.start_q is None) or (self.goal is None) == (self.goal_q is None):
            raise BadBatchInput(
                f"task {self.name or self.robot!r} needs its start and its goal, each as a point or as joint angles"
            )

    def scene(self) -> Scene:
        """The task as a scene (ValueError with one sentence on a bad obstacle)."""
        from ..io.scenes import Scene

        return Scene(robot=self.robot, start=self.start, goal=self.goal, start_q=self.start_q, goal_q=self.goal_q,
                     obstacles=tuple(_obstacle(o) for o in self.obstacles), link_radius=self.link_radius,
                     seed=self.seed, method=self.method, evals=self.evals, colony=self.colony)

    @property
    def key(self) -> str:
        """A stable name of the task, from all its fields: its folder under ``plans/``."""
        text = json.dumps(asdict(self), sort_keys=True)
        digest = hashlib.sha256(text.encode()).hexdigest()[:16]
        label = "".join(c if c.isalnum() or c in "-_" else "-" for c in self.name)[:40]
        return f"{label}-{digest}" if label else digest


@functools.lru_cache(maxsize=8)
def _arm(urdf: str):
    from ..model.robot import PlanarArm

    return PlanarArm(urdf, num_threads=1)  # one RNEA thread: each worker process has one core


def plan_task(task: PlanTask) -> tuple[dict, dict | None]:
    """Plan one task (in a worker) → (its table row, its result document or None on failure).

    Any error of the plan itself (an unreadable robot, an unreachable goal, ...) is caught and
    becomes the row's ``error``, so it never stops the other plans.
    """
    row = _task_columns(task)
    started = time.perf_counter()
    try:
        from ..planning.planner import finite_or_none, plan, result_dict
        from ..planning.scene_problem import problem_from_scene

        made = problem_from_scene(task.scene(), arm=_arm(task.robot))
        result = plan(made.problem, **made.settings.plan_arguments())
    except Exception as exc:  # noqa: BLE001 - recorded in the table, the batch goes on
        cause = exc.__cause__ or exc  # the planner's own error (UnreachableError ...) that a BadInput says
        row.update(_failure(f"{type(cause).__name__}: {exc}"), wall_time_s=time.perf_counter() - started)
        return row, None
    document = result_dict(result)
    fitness, solution = document["fitness"], result.solution
    row.update(
        status="ok", error="",
        **{k: fitness[k] for k in ("f", "f_ot", "f_q", "f_c", "t_T", "f_ob")},
        feasible=bool(fitness["feasible"]),
        # empty (None) without obstacles, as the README says, not inf (which row.json's JSON cannot hold)
        min_clearance_m=finite_or_none(solution.min_clearance_m),
        swept_clearance_m=finite_or_none(solution.swept_clearance_m),
        exact_clearance_m=None if result.exact_clearance is None else result.exact_clearance.clearance_m,
        peak_torque_Nm=_numbers(solution.peak_torque_Nm),
        x=_numbers(solution.x),
        nfev=int(result.optimizer.nfev),
        wall_time_s=time.perf_counter() - started,
    )
    return row, document


RESULT_COLUMNS = ("status", "error", "f", "f_ot", "f_q", "f_c", "t_T", "f_ob", "feasible", "min_clearance_m",
                  "swept_clearance_m", "exact_clearance_m", "peak_torque_Nm", "x", "nfev", "wall_time_s", "result")
TIMING_COLUMNS = ("wall_time_s",)  # the only columns that differ between two runs of a plan


def _numbers(values: Iterable[float] | None) -> str:
    return "" if values is None else " ".join(repr(float(v)) for v in values)


def _task_columns(task: PlanTask) -> dict:
    return {
        "key": task.key, "name": task.name, "robot": task.robot,
        "start": _numbers(task.start), "goal": _numbers(task.goal),
        "start_q": _numbers(task.start_q), "goal_q": _numbers(task.goal_q),
        "obstacles": "; ".join(_obstacle_text(o) for o in task.obstacles), "link_radius": task.link_radius,
        "method": task.method, "seed": task.seed, "evals": task.evals, "colony": task.colony,
    }


def _failure(error: str) -> dict:
    empty = dict.fromkeys(RESULT_COLUMNS)
    return {**empty, "status": "error", "error": error}


# --------------------------------------------------------------------------- task lists
def _floats(text: str, count: int | None, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.replace(",", " ").split())
    except ValueError:
        raise BadBatchInput(f"{what} must be numbers separated by spaces, got {text!r}") from None
    if not all(math.isfinite(v) for v in values) or (count is not None and len(values) != count):
        raise BadBatchInput(f"{what} must be {count or 'some'} finite numbers, got {text!r}")
    return values


def _obstacle(item: tuple):
    """A task's obstacle: (cx, cy, r) a circle, (shape, numbers...) any shape, its numbers those
    of its command-line option; ValueError with one sentence on a bad one."""
    from ..io.inputs import BadInput, shape_values
    from ..motion.obstacles import SHAPES

    name, numbers = (item[0], [float(v) for v in item[1:]]) if isinstance(item[0], str) else ("circle", list(item))
    if name not in SHAPES:
        raise ValueError(f"unknown obstacle shape '{name}' (known: {', '.join(SHAPES)})")
    shape, option = SHAPES[name], SHAPES[name].cli_option
    fixed = sum(spec.numbers or 0 for spec in shape.json_fields)
    if len(numbers) < fixed or (len(numbers) > fixed and all(spec.numbers for spec in shape.json_fields)):
        names = option.metavar if isinstance(option.metavar, str) else " ".join(option.metavar)
        raise ValueError(f"a {name} takes the numbers {names} of {option.flag}, got {len(numbers)}")
    try:
        return shape(**shape_values(shape, numbers, name))
    except BadInput as exc:
        raise ValueError(str(exc)) from None


def _obstacle_text(item: tuple) -> str:
    return f"{item[0]} {_numbers(item[1:])}" if isinstance(item[0], str) else _numbers(item)


def _obstacles(text: str, what: str) -> tuple[tuple, ...]:
    """Obstacles separated by ';': "cx cy r" a circle, or a shape's name and its numbers
    ("rectangle cx cy w h angle_deg", "polygon x1 y1 x2 y2 x3 y3 ...", "capsule x1 y1 x2 y2 r")."""
    found = []
    for part in (p.strip() for p in text.split(";")):
        if not part:
            continue
        shape, _, numbers = part.partition(" ") if part[0].isalpha() else ("circle", "", part)
        values = _floats(numbers, None, f"{what} ({shape})")
        item = values if shape == "circle" else (shape, *values)
        try:
            _obstacle(item)
        except ValueError as exc:
            raise BadBatchInput(f"{what}: {exc}") from None
        found.append(item)
    return tuple(found)


# CSV column → (task field, parser of the cell). Empty cells keep the field's default.
CSV_COLUMNS: dict[str, Callable[[str, str], Any]] = {
    "name": lambda text, what: text,
    "robot": lambda text, what: text,
    "start": lambda text, what: _floats(text, 2, what),
    "goal": lambda text, what: _floats(text, 2, what),
    "start_q": lambda text, what: _floats(text, None, what),
    "goal_q": lambda text, what: _floats(text, None, what),
    "obstacles": _obstacles,
    "link_radius": lambda text, what: text.strip(),
}


def expand(scenes: Iterable[dict], seeds: Iterable[int], methods: Iterable[str], **settings: Any) -> list[PlanTask]:
    """Every scene (a dict of :class:`PlanTask` fields) × seed × method, as tasks in that order;
    BadBatchInput for more than :data:`MAX_TASKS` (counted before they are made)."""
    scenes, seeds, methods = list(scenes), list(seeds), list(methods)
    count = len(scenes) * len(seeds) * len(methods)
    if count > MAX_TASKS:
        rows = f"{len(scenes)} task row{'s' * (len(scenes) != 1)}"
        raise BadBatchInput(f"{rows} × {len(seeds)} seeds × {len(methods)} methods make {count} plans, more than "
                            f"the {MAX_TASKS} a batch may hold")
    return [PlanTask(**scene, seed=seed, method=method, **settings)
            for scene in scenes for seed in seeds for method in methods]


def tasks_from_csv(path: Path, seeds: Iterable[int], methods: Iterable[str], **settings: Any) -> list[PlanTask]:
    """Tasks from a CSV with a header row: ``robot`` and ``start``/``start_q``, ``goal``/``goal_q``
    ("x y" in m, or one angle per joint in rad), optional ``obstacles`` ("cx cy r; cx cy r", or a
    shape's name and its numbers: "rectangle cx cy w h angle_deg; polygon x1 y1 ...") and
    ``name``; each row × seeds × methods. A relative robot path is relative to the CSV's folder."""
    path = Path(path)
    try:
        reader = csv.DictReader(io.StringIO(read_input_file(path, MAX_TABLE_BYTES).decode("utf-8"), newline=""))
        header = reader.fieldnames or []
        rows = list(reader)
    except OSError as exc:
        raise BadBatchInput(f"cannot read the task list {path}: {exc.strerror or exc}") from None
    except (csv.Error, UnicodeDecodeError) as exc:
        raise BadBatchInput(f"the task list {path} is not a readable CSV: {exc}") from None
    unknown = [c for c in header if c not in CSV_COLUMNS]
    if unknown or "robot" not in header:
        raise BadBatchInput(f"the task list {path} needs a 'robot' column and knows only the columns "
                            f"{', '.join(CSV_COLUMNS)}; got {', '.join(header) or 'none'}")
    if not rows:
        raise BadBatchInput(f"the task list {path} has no rows")
    scenes = []
    for line, row in enumerate(rows, start=2):
        if None in row:
            raise BadBatchInput(f"{path} line {line} has more cells than the header")
        scene = {c: CSV_COLUMNS[c](text.strip(), f"{path} line {line}, column {c}")
                 for c, text in row.items() if text and text.strip()}
        robot = Path(scene.get("robot", ""))
        robot = robot if robot.is_absolute() else path.parent / robot
        if not robot.exists():
            raise BadBatchInput(f"{path} line {line}: the robot file {robot} does not exist")
        try:
            check_input_file(robot, MAX_URDF_BYTES)
        except InputFileError as exc:
            raise BadBatchInput(f"{path} line {line}: the robot file {robot}: {exc}") from None
        check_obstacle_count(len(scene.get("obstacles", ())), f"{path} line {line}", BadBatchInput)
        scene["robot"] = str(robot.resolve())
        _check_robot(scene["robot"], f"{path} line {line}")
        scenes.append(scene)
    return expand(scenes, seeds, methods, **settings)


def _check_robot(urdf: str, where: str) -> None:
    """BadBatchInput unless ``urdf`` is a planar arm (here, where every plan of it would fail)."""
    try:
        _arm(urdf)
    except ValueError as exc:  # RobotModelError and the planar arm's own checks: one sentence each
        raise BadBatchInput(f"{where}: {exc}") from None


# --------------------------------------------------------------------------- the batch
@dataclass(frozen=True)
class BatchSummary:
    """What a :func:`run_batch` call did."""

    table: Path
    planned: int  # plans computed by this call
    skipped: int  # plans already finished by an earlier call
    failed: int  # plans that ended with an error in this call
    wall_time_s: float  # from submitting the plans to the last result (cluster start-up excluded)
    feasible: int = 0  # plans of the whole table (this call's and earlier ones') that are feasible
    lost_workers: int = 0  # workers that died while this call ran (their plans ran again elsewhere)
    retries: int = 0  # plans run again after their worker died, once for each time


def _finished_row(out: Path, task: PlanTask) -> dict | None:
    try:
        row = json.loads(read_input_file(out / "plans" / task.key / "row.json", MAX_SCENE_BYTES))
    except (OSError, ValueError):
        return None
    return row if row.get("status") == "ok" else None


def _check_out(out: Path, table: Path) -> None:
    """BadBatchInput with one sentence unless ``out`` can be made or written in and ``table`` and
    the plans' folder in it written (before the cluster starts, so that nothing is written)."""
    if out.exists() and not out.is_dir():
        raise BadBatchInput(f"the output folder {out} exists and is not a folder")
    existing = next(folder for folder in (out, *out.absolute().parents) if folder.exists())
    if not existing.is_dir():
        raise BadBatchInput(f"the output folder {out} cannot be made: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise BadBatchInput(f"the output folder {out} cannot be written: {existing} is read-only")
    for path, kind in ((table, "table"), (out / "plans", "plans' folder")):
        if path.exists() and path.is_dir() != (kind == "plans' folder"):
            raise BadBatchInput(f"the {kind} {path} exists and is {'' if path.is_dir() else 'not '}a folder")


@contextlib.contextmanager
def _writing(what: Path) -> Iterator[None]:
    """BatchWriteError with one sentence for an OSError while ``what`` is written."""
    try:
        yield
    except BatchWriteError:
        raise
    except OSError as exc:
        raise BatchWriteError(f"cannot write {what}: {exc.strerror or exc}") from None


def _record(out: Path, row: dict, document: dict | None) -> None:
    folder = out / "plans" / row["key"]
    with _writing(folder):
        if document is not None:
            write_json(folder / "result.json", document)
            row["result"] = str(Path("plans") / row["key"] / "result.json")
        write_json(folder / "row.json", row)  # strict JSON (null where not finite), last: marks the plan finished


def _write_table(path: Path, rows: list[dict]) -> None:
    with _writing(path):
        if path.suffix == ".parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            with atomic_path(path) as temporary:
                pq.write_table(pa.Table.from_pylist(rows), temporary)
            return
        columns = list(rows[0])
        write_csv(path, columns, ([row.get(column) for column in columns] for row in rows))


def read_table(path: Path) -> list[dict]:
    """The rows of a batch table (CSV or Parquet) as dicts; CSV cells are strings."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path).to_pylist()
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def run_batch(
    tasks: Sequence[PlanTask],
    out: Path,
    *,
    table: str = "plans.csv",
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[dict], object] | None = None,
    on_start: Callable[[Any], object] | None = None,
) -> BatchSummary:
    """Plan every task not yet finished in ``out`` on Dask and write the table (see the module).

    ``progress`` is called in this process with every row: first those finished earlier, then
    each new one as its plan ends; ``on_start`` with the dask client just before the plans are
    submitted (the reported wall time starts after it).
    """
    out = Path(out)
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        raise BadBatchInput("the task list holds the same task more than once")
    if Path(table).suffix not in (".csv", ".parquet"):
        raise BadBatchInput(f"the table must be a .csv or .parquet file name, got {table!r}")
    if Path(table).name != table:  # "../x.csv" or "/tmp/x.csv" would be written outside out
        raise BadBatchInput(f"the table must be a file name in the output folder, without a folder, got {table!r}")
    _check_out(out, out / table)
    rows: list[dict | None] = [_finished_row(out, t) for t in tasks]
    todo = [i for i, row in enumerate(rows) if row is None]
    if progress is not None:
        for row in rows:
            if row is not None:
                progress(row)
    failed = 0
    started = []
    attempts = Attempts()

    def start(client) -> None:
        with _writing(out):  # only once the cluster answers: nothing written before
            out.mkdir(parents=True, exist_ok=True)
        if on_start is not None:
            on_start(client)
        started.append(time.perf_counter())

    for j, row_and_document, error in map_tasks(plan_task, [tasks[i] for i in todo], scheduler=scheduler,
                                                 workers=workers, on_start=start, attempts=attempts):
        if error is None:
            row, document = row_and_document
        else:  # the plan never returned: its workers died, or it could not be sent
            row, document = {**_task_columns(tasks[todo[j]]), **_failure(f"{type(error).__name__}: {error}")}, None
        # the time of the attempts whose worker died counts too
        row["wall_time_s"] = (row["wall_time_s"] or 0.0) + attempts.lost_time_s(j)
        _record(out, row, document)
        failed += row["status"] != "ok"
        rows[todo[j]] = row
        if progress is not None:
            progress(row)
    wall = time.perf_counter() - started[0] if started else 0.0
    path = out / table
    if rows:
        with _writing(out):
            out.mkdir(parents=True, exist_ok=True)
        _write_table(path, rows)
    feasible = sum(bool(row and row.get("feasible")) for row in rows)
    return BatchSummary(path, planned=len(todo), skipped=len(tasks) - len(todo), failed=failed, wall_time_s=wall,
                        feasible=feasible, lost_workers=attempts.lost_workers, retries=attempts.retries)

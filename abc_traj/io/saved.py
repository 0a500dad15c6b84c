"""Saved plans: reading a ``result.json`` back, to replay or redraw it without planning again.

:func:`load_result` accepts every format ``result.json`` has had (keys are only ever added), and
refuses anything else with a :class:`SavedResultError` whose message is one sentence naming the
file, the field, the type wanted and the type found: the file is checked against
:func:`result_schema` (docs/SCENES.md) before any value is used. :func:`panel_lines` gives the
lines of a plan's numbers that the replay page shows next to the motion, those of the motion
shown (:func:`shown_fitness`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..model.robot import PlanarArm, RobotModelError, example_robot_data_dir
from ..motion.constraints import DESCRIPTIONS
from ..motion.obstacles import SHAPES, Obstacle
from . import inputs
from .inputs import MAX_RESULT_BYTES, MAX_URDF_BYTES, InputFileError, check_input_file, read_input_file
from .schema import Array, Either, Field, Flag, Nullable, Number, SchemaError, Spec, Table, Text, Whole, check_document

__all__ = ["SavedResultError", "SavedResult", "load_result", "check_result", "result_schema", "found_urdf",
           "panel_lines", "shown_fitness", "describe_infeasibility", "MAX_REPLAY_SPAN_S"]

_PACKAGE_ROBOTS = Path(__file__).resolve().parents[2] / "robots"
_ERD_MARKER = "example-robot-data/robots/"


class SavedResultError(ValueError):
    """A saved result cannot be read back (the message is one sentence naming the file)."""


@dataclass(frozen=True)
class SavedResult:
    """A plan read back from its ``result.json``.

    ``t_s`` (N,) s, ``q_rad`` (N, n) rad and ``tau_Nm`` (N, n) N·m are the dense samples of the
    file — of the time-optimal motion when the plan was retimed (``retimed``); ``chain_m``
    (N, n + 1, 2) are the joint origins and tip in plane coordinates (m), recomputed from the robot.
    ``document`` is the whole file as read.
    """

    path: Path
    document: dict
    arm: PlanarArm
    t_s: np.ndarray
    q_rad: np.ndarray
    tau_Nm: np.ndarray
    chain_m: np.ndarray
    obstacles: tuple[Obstacle, ...]
    margin_m: float
    start: np.ndarray | None
    goal: np.ndarray | None
    torque_limits_Nm: np.ndarray
    retimed: bool = False
    link_radii_m: np.ndarray | None = None  # (n,) m, the links' capsule radii; None: lines (older files)
    velocity_limits_rad_s: np.ndarray | None = None  # (n,) rad/s, inf: none (older files: none)
    qd_rad_s: np.ndarray | None = None  # (N, n) rad/s, the samples' velocities; None where the file has none

    @property
    def label(self) -> str:
        """A short name: the robot, the method that planned and its seed, and the file's folder."""
        opt = self.document.get("optimizer", {})
        seed = opt.get("seed")
        # "name" is "abc" in every file; "method", in all but the first format's, says which planned it
        what = f"{opt.get('method') or opt.get('name', '?')}" + (f" seed {seed}" if seed is not None else "")
        timing = ", time-optimal" if self.retimed else ""
        return f"{self.arm.urdf_path.stem}, {what}{timing} ({self.path.parent.name or self.path.name})"

    @property
    def segment_times_s(self) -> np.ndarray:
        """Durations (s) of the trajectory's segments (empty if the file has none)."""
        return np.asarray(self.document.get("solution", {}).get("segment_times", []), float)


# --------------------------------------------------------------------------- the schema of result.json
MAX_SAMPLES = 1_000_000  # dense samples of one motion; a plan writes at most about 200 000
MAX_REPLAY_SPAN_S = 3600.0  # a motion longer than this is no plan of ours, and its frames would fill memory
_FINITE = inputs.real()
_SPAN = inputs.real(0.0, MAX_REPLAY_SPAN_S, unit="s")
_JOINTS = 64  # joints of an arm, at most


def point_spec() -> Array:
    """A point of the plane, (x, y) in m."""
    return Array(Number(inputs.COORDINATE_M), length=2)


def angles_spec() -> Array:
    """Joint angles, one per joint, in rad."""
    return Array(Number(inputs.ANGLE_RAD), min_length=1, max_length=_JOINTS)


def cost_term_names() -> list[str]:
    """The cost terms' names, those a user registered included: the keys of weights by name."""
    from ..motion.cost import TERMS

    return list(TERMS)


class ObstacleSpec(Spec):
    """An obstacle's table (its JSON form, :meth:`~abc_traj.motion.obstacles.Obstacle.as_dict`):
    ``shape`` (default circle, as in files from before the shapes) and that shape's fields, each
    number within ±COORDINATE_LIMIT, no other key; checked into the obstacle itself."""

    wanted = "a table with a shape and its fields"

    def check(self, value: Any, where: str) -> Obstacle:
        shapes = Text(tuple(SHAPES))
        if not isinstance(value, dict):
            raise self.refuse(value, where)
        name = shapes.check(value.get("shape", "circle"), f"{where}.shape")
        cls = SHAPES[name]
        number = Number(inputs.shape_number(cls.cli_option.unit))
        table = {"shape": Field(shapes)}
        for spec in cls.json_fields:
            if spec.numbers == 1:
                kind = number
            elif spec.numbers is None:
                kind = Array(Array(number, length=2), min_length=spec.at_least, max_length=inputs.MAX_OBSTACLES)
            else:
                kind = Array(number, length=spec.numbers)
            table[spec.name] = Field(kind, required=spec.default is None)
        values = Table(table, what=f"a {name}").check(value, where)
        values.pop("shape", None)
        try:
            return cls(**values)
        except (TypeError, ValueError) as exc:
            raise SchemaError(f"{where} is not a valid {name}: {exc}") from None


OBSTACLE = ObstacleSpec()


def _samples() -> Table:
    rows = Array(Array(Number(_FINITE), min_length=1, max_length=_JOINTS), min_length=1, max_length=MAX_SAMPLES)
    return Table({"t": Field(Array(Number(_FINITE), min_length=1, max_length=MAX_SAMPLES), required=True),
                  "q": Field(rows, required=True), "tau": Field(rows, required=True), "qd": Field(rows)}, open=True)


def result_schema(methods: Sequence[str] | Callable[[], Sequence[str]] | None = None) -> Table:
    """The schema of a ``result.json`` (docs/SCENES.md): every key a reader uses, by type. Its
    tables are open, because later versions add keys, except the obstacles' (a shape's fields
    exactly). ``methods``: the planning methods' names, or None for any name."""
    shown = Nullable(Number())  # a number only shown: null where it was not finite
    text = Text(max_length=1000)
    robot = Table({
        "urdf": Field(Text(), required=True),
        "joints": Field(Array(Text(max_length=256), min_length=1, max_length=_JOINTS)),
        "tip": Field(Nullable(Text(max_length=256))),
        "tip_from_geometry": Field(Flag()),
    }, open=True)
    scenario = Table({
        "start": Field(Nullable(point_spec())),
        "goal": Field(Nullable(point_spec())),
        "obstacles": Field(Array(OBSTACLE, max_length=inputs.MAX_OBSTACLES)),
        "margin_m": Field(Number(inputs.MARGIN_M)),
        "link_radius": Field(Text(inputs.LINK_RADII)),
        "link_radii_m": Field(Nullable(Array(Number(inputs.real(0.0, inputs.COORDINATE_LIMIT, unit="m")),
                                             min_length=1, max_length=_JOINTS))),
        "joint_margin_rad": Field(Number(inputs.JOINT_MARGIN)),
        "weights": Field(Array(Number(inputs.WEIGHT), length=4)),
        "term_weights": Field(Table(other=Number(inputs.WEIGHT), names=cost_term_names, what="weights by term name")),
        "torque_limits": Field(Array(Nullable(Number(inputs.TORQUE_LIMIT_NM)), min_length=1, max_length=_JOINTS)),
        # rad/s, null: no limit for that joint (files from before the velocity limits have none)
        "velocity_limits": Field(Array(Nullable(Number(inputs.SPEED_RAD_S)), min_length=1, max_length=_JOINTS)),
        "gravity": Field(Array(Number(inputs.GRAVITY_M_S2), length=3)),
        "via_points": Field(Whole(inputs.VIA_POINTS)),
        "samples_per_segment": Field(Whole(inputs.SAMPLES)),
        "mode": Field(Text(inputs.MODES)),
    }, open=True)
    optimizer = Table({
        "name": Field(Text(max_length=256)),
        "method": Field(Text(methods)),
        "seed": Field(Nullable(Whole(inputs.SEED))),
        "max_evals": Field(Whole(inputs.EVALS)),
        "colony_size": Field(Whole(inputs.whole(0, 1000))),  # 0: a method without a bee colony
        "update": Field(Text((*inputs.UPDATES, ""))),  # "": a method without a bee colony
        "polish": Field(Either((Flag(), Number(inputs.real(0.0, 1.0))))),  # or the budget's share
    }, open=True)
    solution = Table({
        "q_start": Field(angles_spec()),
        "q_goal": Field(angles_spec()),
        "z": Field(Array(Number(_FINITE), max_length=_JOINTS)),
        "segment_times": Field(Array(Number(_SPAN), max_length=1000)),
    }, open=True)
    interval = Table({key: Field(shown) for key in ("start_s", "end_s", "worst_s", "amount")}, open=True)
    infeasibility = Table({
        "constraint": Field(text), "where": Field(text), "unit": Field(Text(max_length=32)),
        "time_s": Field(shown), "amount": Field(shown), "limit": Field(shown),
        "intervals": Field(Nullable(Array(interval, max_length=MAX_SAMPLES))),
    }, open=True)
    fitness = Table({
        **{key: Field(shown) for key in ("f", "f_f", "f_ob", "f_ot", "f_q", "f_c", "t_T", "min_clearance")},
        "feasible": Field(Flag()),
        "infeasibility": Field(Nullable(Array(infeasibility, max_length=10_000))),
        "no_feasible_motion": Field(Nullable(Array(text, max_length=1000))),
        "exact_clearance": Field(Nullable(Table({
            "clearance_m": Field(shown), "link": Field(text), "time_s": Field(shown),
            "obstacle": Field(Nullable(Whole(inputs.whole(0, inputs.MAX_OBSTACLES)))),
        }, open=True))),
        "peak_torque": Field(Nullable(Array(shown, max_length=_JOINTS))),
        "peak_velocity": Field(Nullable(Array(shown, max_length=_JOINTS))),
    }, open=True)
    time_optimal = Table({"duration_s": Field(shown), "applied": Field(Flag()), "feasible": Field(Nullable(Flag())),
                          "error": Field(text), "min_clearance": Field(shown),
                          "peak_torque": Field(Nullable(Array(shown, max_length=_JOINTS)))}, open=True)
    history = Table({key: Field(Array(shown, max_length=MAX_SAMPLES)) for key in ("nfev", "best_f", "best_violation")},
                    open=True)
    return Table({
        "robot": Field(robot, required=True),
        "scenario": Field(scenario), "optimizer": Field(optimizer), "solution": Field(solution),
        "fitness": Field(fitness), "time_optimal": Field(Nullable(time_optimal)), "history": Field(history),
        "samples": Field(_samples()), "retimed_samples": Field(_samples()),
        "retimed_fitness": Field(fitness),  # the retimed motion's numbers, as the plan's
    }, open=True)


def check_result(document: Any, methods: Sequence[str] | Callable[[], Sequence[str]] | None = None) -> dict:
    """The values of a result.json document, checked by :func:`result_schema` (SchemaError, one
    sentence without the file's name, on the first that does not fit)."""
    return check_document(result_schema(methods), document, "object")


def _read(path: Path) -> Any:
    try:
        return json.loads(read_input_file(path, MAX_RESULT_BYTES).decode("utf-8"))
    except FileNotFoundError:
        raise SavedResultError(f"cannot replay '{path}': no such file") from None
    except IsADirectoryError:
        raise SavedResultError(f"cannot replay '{path}': it is a folder, not a result.json") from None
    except UnicodeDecodeError:
        raise SavedResultError(f"cannot replay '{path}': it is not a text file") from None
    except json.JSONDecodeError as exc:
        raise SavedResultError(f"cannot replay '{path}': it is not valid JSON ({exc.msg}, line {exc.lineno})") from None
    except RecursionError:
        raise SavedResultError(f"cannot replay '{path}': it nests arrays or objects too deeply to be read") from None
    except ValueError:  # Python refuses to read a whole number of more than 4300 digits
        raise SavedResultError(f"cannot replay '{path}': it holds a whole number too long to read "
                               "(more than 4300 digits)") from None
    except OSError as exc:
        raise SavedResultError(f"cannot replay '{path}': {exc.strerror}") from None


def _urdf_candidates(recorded: str, result_path: Path) -> list[Path]:
    """Where the robot of a result may be: as recorded, next to the result, among our robots."""
    given = Path(recorded)
    found = [given]
    if not given.is_absolute():
        found += [parent / given for parent in result_path.resolve().parents]
    found.append(_PACKAGE_ROBOTS / given.name)
    text = given.as_posix()
    if _ERD_MARKER in text:  # an example-robot-data robot, installed elsewhere
        try:
            found.append(example_robot_data_dir() / "example-robot-data" / "robots" / text.split(_ERD_MARKER, 1)[1])
        except Exception:  # example-robot-data is not installed: no such candidate
            pass
    return found


def found_urdf(recorded: str, result_path: Path) -> Path | None:
    """The robot file of a result (its recorded path, tried as is, then relative to the result's
    folders, then among the robots shipped here and example-robot-data's), or None."""
    return next((c for c in _urdf_candidates(recorded, result_path) if c.is_file()), None)


def _load_arm(values: dict, path: Path, urdf: Path | None) -> PlanarArm:
    robot = values["robot"]
    recorded = robot["urdf"]
    # a URDF given by name is taken if it exists at all, so that a FIFO or a folder is named as such
    existing = Path(urdf) if urdf is not None else found_urdf(recorded, path)
    if existing is None or not existing.exists():
        if urdf is not None:
            raise SavedResultError(f"cannot replay '{path}': the URDF '{urdf}' does not exist")
        raise SavedResultError(
            f"cannot replay '{path}': its robot '{recorded}' is not found (pass --urdf to give it)"
        )
    gravity = values.get("scenario", {}).get("gravity")
    try:
        check_input_file(existing, MAX_URDF_BYTES)
        arm = PlanarArm(existing, tip=robot.get("tip"), gravity=gravity, num_threads=1)
    except InputFileError as exc:
        raise SavedResultError(f"cannot replay '{path}': its URDF '{existing}': {exc}") from None
    except (RobotModelError, ValueError) as exc:
        raise SavedResultError(f"cannot replay '{path}': {exc}") from None
    joints = robot.get("joints")
    if joints is not None and list(joints) != arm.joint_names:
        raise SavedResultError(
            f"cannot replay '{path}': it moves the joints {', '.join(joints)} but '{existing}' has "
            f"{', '.join(arm.joint_names)}"
        )
    return arm


def load_result(path: str | Path, urdf: str | Path | None = None) -> SavedResult:
    """Read a saved ``result.json`` and the robot it was planned for.

    The file is checked against :func:`result_schema` before any value is used.

    Parameters
    ----------
    path
        The file.
    urdf
        The robot's URDF, when the path recorded in the file does not lead to it. By default the
        recorded path is tried as is, then relative to the file's folders, then among the
        robots shipped here and example-robot-data's.

    Raises
    ------
    SavedResultError
        The file cannot be read, is not a result of abc-traj, or its robot is not found.
    """
    path = Path(path)
    document = _read(path)
    try:
        values = check_result(document)
    except SchemaError as exc:
        raise SavedResultError(f"cannot replay '{path}': {exc}") from None
    kind = "retimed_samples" if "retimed_samples" in values else "samples"
    if kind not in values:
        raise SavedResultError(f"cannot replay '{path}': it has no 'samples' (is it a result.json of abc-traj?)")
    samples = values[kind]
    t = np.asarray(samples["t"], float)
    widths = {len(row) for rows in (samples["q"], samples["tau"]) for row in rows}
    if len(widths) != 1:
        raise SavedResultError(f"cannot replay '{path}': the rows of {kind}.q and {kind}.tau differ in length")
    q, tau = np.asarray(samples["q"], float), np.asarray(samples["tau"], float)
    if q.shape[0] != t.size or tau.shape != q.shape:
        raise SavedResultError(
            f"cannot replay '{path}': its samples disagree in length (t {t.size}, q {q.shape[0]}, tau {tau.shape[0]})"
        )
    qd = None  # the velocities, where the file has them as q's (a figure only)
    if "qd" in samples and {len(row) for row in samples["qd"]} == widths and len(samples["qd"]) == t.size:
        qd = np.asarray(samples["qd"], float)
    if np.any(np.diff(t) <= 0):
        raise SavedResultError(f"cannot replay '{path}': its sample times do not increase")
    if t[-1] - t[0] > MAX_REPLAY_SPAN_S:
        raise SavedResultError(f"cannot replay '{path}': its motion lasts {t[-1] - t[0]:.4g} s, more than the "
                               f"{MAX_REPLAY_SPAN_S:g} s a replay shows")
    arm = _load_arm(values, path, None if urdf is None else Path(urdf))
    if q.shape[1] != arm.n:
        raise SavedResultError(
            f"cannot replay '{path}': its samples have {q.shape[1]} joints but its robot has {arm.n}"
        )
    scenario = values.get("scenario", {})
    limits = scenario.get("torque_limits") or [None] * arm.n
    velocity_limits = scenario.get("velocity_limits") or [None] * arm.n
    for key, given in (("torque_limits", limits), ("velocity_limits", velocity_limits)):
        if len(given) != arm.n:
            raise SavedResultError(f"cannot replay '{path}': its scenario.{key} has {len(given)} "
                                   f"value{'s' * (len(given) != 1)} but its robot has {arm.n} joints")
    radii = scenario.get("link_radii_m")
    return SavedResult(
        path=path,
        document=document,
        arm=arm,
        t_s=t,
        q_rad=q,
        tau_Nm=tau,
        chain_m=arm.chain_points(q),
        obstacles=tuple(scenario.get("obstacles", ())),
        margin_m=float(scenario.get("margin_m", 0.0)),
        start=None if scenario.get("start") is None else np.asarray(scenario["start"], float),
        goal=None if scenario.get("goal") is None else np.asarray(scenario["goal"], float),
        torque_limits_Nm=np.array([np.nan if v is None else float(v) for v in limits]),
        velocity_limits_rad_s=np.array([np.inf if v is None else float(v) for v in velocity_limits]),
        qd_rad_s=qd,
        retimed=kind == "retimed_samples",
        # older files have none: line links; radii of another arm's count are not this one's
        link_radii_m=None if radii is None or len(radii) != arm.n else np.asarray(radii, float),
    )


def _number(value, unit: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.4g}" + (f" {unit}" if unit else "")


def _amount(value, unit: str) -> str:
    if unit == "m" and isinstance(value, (int, float)):
        return _number(1000.0 * value, "mm")
    return _number(value, unit)


def _interval(run: dict) -> str:
    start, end = run.get("start_s"), run.get("end_s")
    if not isinstance(start, (int, float)) or not isinstance(end, (int, float)):
        return "?"
    return f"{start:.3f}" if start == end else f"{start:.3f}–{end:.3f}"


def describe_infeasibility(item: dict) -> str:
    """One line for one entry of ``fitness`` → ``infeasibility`` (the report's and the replay
    panel's): which constraint, where, by how much at its worst instant, and the intervals where
    it is broken (files written before the intervals were kept give the worst instant only)."""
    unit = item.get("unit", "")
    what = DESCRIPTIONS.get(item.get("constraint"), item.get("constraint", "?"))
    text = f"{what}: {item.get('where', '?')}, by {_amount(item.get('amount'), unit)}"
    if isinstance(item.get("time_s"), (int, float)):
        text += f" at t = {item['time_s']:.3f} s"
    if item.get("limit") is not None:
        text += f" (limit {_amount(item['limit'], unit)})"
    runs = [run for run in item.get("intervals") or [] if isinstance(run, dict)]
    if runs and not (len(runs) == 1 and runs[0].get("start_s") == runs[0].get("end_s")):
        shown = ", ".join(_interval(run) for run in runs[:3]) + (", …" if len(runs) > 3 else "")
        text += f"; broken over {shown} s" + (f" ({len(runs)} intervals)" if len(runs) > 1 else "")
    return text


def shown_fitness(document: dict) -> dict:
    """The numbers of the motion a result shows, in the form of its ``fitness``: the retimed
    motion's (``retimed_fitness``) where the plan was retimed, else the plan's ``fitness``.

    A retimed result of an earlier version has no ``retimed_fitness``: what its ``time_optimal``
    says of the retimed motion (t_T, peak torques, clearance, feasibility) stands in for it.
    """
    if "retimed_fitness" in document:
        return document["retimed_fitness"]
    if "retimed_samples" not in document:
        return document.get("fitness", {})
    reference = document.get("time_optimal") or {}
    given = {"t_T": "duration_s", "peak_torque": "peak_torque", "min_clearance": "min_clearance",
             "feasible": "feasible"}
    return {key: reference[source] for key, source in given.items() if source in reference}


def _peak_lines(fitness: dict, names: Sequence[str], scenario: dict) -> list[str]:
    """The peak torques and speeds of ``fitness`` with their limits from ``scenario``, as
    ``peak torque shoulder 45/45, elbow 19.9/20 N·m`` (each where the file gives it)."""
    lines = []
    for label, key, limits_key, unit in (("peak torque", "peak_torque", "torque_limits", "N·m"),
                                         ("peak speed", "peak_velocity", "velocity_limits", "rad/s")):
        peaks, limits = fitness.get(key), scenario.get(limits_key) or []
        if peaks:
            parts = []
            for j, peak in enumerate(peaks):
                name = names[j] if j < len(names) else f"joint {j + 1}"
                limit = limits[j] if j < len(limits) else None
                shown = "-" if peak is None else f"{peak:.3g}"
                parts.append(f"{name} {shown}" + (f"/{limit:g}" if limit is not None else ""))
            lines.append(f"{label} " + ", ".join(parts) + f" {unit}")
    return lines


def _coal(fitness: dict, between: bool = True) -> str | None:
    """coal's clearance with (``between``) the link and the obstacle, and the time (None where
    the file has none)."""
    exact = fitness.get("exact_clearance")
    if not isinstance(exact, dict) or exact.get("clearance_m") is None:
        return None
    obstacle = exact.get("obstacle")
    what = f": {exact.get('link', '?')} to obstacle {'?' if obstacle is None else obstacle + 1}" if between else ""
    return f"coal {1000 * exact['clearance_m']:.2f} mm{what} at t = {_number(exact.get('time_s'), 's')}"


def _millimetres(value) -> str:
    return "-" if value is None else f"{1000 * value:.2f} mm"


def panel_lines(document: dict, joint_names: Sequence[str] | None = None) -> list[str]:
    """The lines of a plan's numbers for the replay page: f and its terms, feasibility (with
    the reasons when the file gives them), clearance, peak torques and speeds, the time-optimal
    reference.

    They are the numbers of the motion shown (:func:`shown_fitness`): for a retimed plan the
    retimed motion's, followed by the planned timing's, labelled "planned timing:".
    """
    fitness = shown_fitness(document)
    planned = document.get("fitness", {})
    retimed = "retimed_fitness" in document or "retimed_samples" in document
    names = list(joint_names or document.get("robot", {}).get("joints", []))
    scenario = document.get("scenario", {})
    obstacles = bool(scenario.get("obstacles"))
    lines = [
        f"f {_number(fitness.get('f'))}  = f_f {_number(fitness.get('f_f'))} / f_ob {_number(fitness.get('f_ob'))}",
        f"  f_ot {_number(fitness.get('f_ot'), 'N·m')}  f_q {_number(fitness.get('f_q'), 'rad')}",
        f"  f_c {_number(fitness.get('f_c'), 'm')}  t_T {_number(fitness.get('t_T'), 's')}",
    ]
    if "feasible" in fitness:
        check = "the retimed motion's check" if retimed else "dense check"
        checks = f"{check}, coal" if isinstance(fitness.get("exact_clearance"), dict) else check
        lines.append(f"feasible {'yes' if fitness['feasible'] else 'NO'} ({checks})")
    lines += ["  " + describe_infeasibility(item) for item in fitness.get("infeasibility") or []]
    lines += [f"  no motion can be feasible: {reason}" for reason in planned.get("no_feasible_motion") or []]
    if obstacles:
        lines.append(f"min clearance {_millimetres(fitness.get('min_clearance'))}")
        coal = _coal(fitness)
        if coal:
            lines.append(f"  {coal}")
    else:
        lines.append("min clearance - (no obstacles)")
    lines += _peak_lines(fitness, names, scenario)
    if retimed:  # short lines: the page's panel is at most half the window wide
        feasible = "" if "feasible" not in planned else f", feasible {'yes' if planned['feasible'] else 'NO'}"
        lines.append(f"planned timing: f {_number(planned.get('f'))}, t_T {_number(planned.get('t_T'), 's')}{feasible}")
        lines += ["  " + line for line in _peak_lines(planned, names, scenario)]
        if obstacles:
            coal = _coal(planned, between=False)
            clearance = _millimetres(planned.get("min_clearance"))
            lines.append(f"  min clearance {clearance}" + (f", {coal}" if coal else ""))
    reference = document.get("time_optimal") or {}
    if reference.get("duration_s") is not None:
        applied = "shown, " if reference.get("applied") else ""
        check = "feasible" if reference.get("feasible") else "NOT feasible"
        lines.append(f"time-optimal (toppra) {reference['duration_s']:.4g} s ({applied}{check})")
    return lines

"""Saved plans: reading a ``result.json`` back, to replay or redraw it without planning again.

:func:`load_result` accepts every format ``result.json`` has had (keys are only ever added), and
refuses anything else with a :class:`SavedResultError` whose message is one sentence naming the
file and what is missing. :func:`panel_lines` gives the lines of a plan's numbers that the
replay page shows next to the motion.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.robot import PlanarArm, RobotModelError, example_robot_data_dir
from ..motion.constraints import DESCRIPTIONS
from ..motion.obstacles import Obstacle, obstacle_from_dict
from .inputs import MAX_RESULT_BYTES, MAX_URDF_BYTES, InputFileError, check_input_file, read_input_file

__all__ = ["SavedResultError", "SavedResult", "load_result", "panel_lines", "describe_infeasibility"]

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

    @property
    def label(self) -> str:
        """A short name: the robot, the optimiser and its seed, and the file's folder."""
        opt = self.document.get("optimizer", {})
        seed = opt.get("seed")
        what = f"{opt.get('name', '?')}" + (f" seed {seed}" if seed is not None else "")
        timing = ", time-optimal" if self.retimed else ""
        return f"{self.arm.urdf_path.stem}, {what}{timing} ({self.path.parent.name or self.path.name})"

    @property
    def segment_times_s(self) -> np.ndarray:
        """Durations (s) of the trajectory's segments (empty if the file has none)."""
        return np.asarray(self.document.get("solution", {}).get("segment_times", []), float)


def _get(document: dict, path: Path, *keys: str):
    value = document
    for depth, key in enumerate(keys):
        if not isinstance(value, dict) or key not in value:
            where = " → ".join(f"'{k}'" for k in keys[: depth + 1])
            raise SavedResultError(
                f"cannot replay '{path}': it has no {where} (is it a result.json written by abc-traj?)"
            )
        value = value[key]
    return value


def _array(document: dict, path: Path, *keys: str, ndim: int) -> np.ndarray:
    value = _get(document, path, *keys)
    try:
        array = np.asarray(value, float)
    except (TypeError, ValueError):
        array = np.empty(0)
    if array.ndim != ndim or array.size == 0 or not np.all(np.isfinite(array)):
        raise SavedResultError(
            f"cannot replay '{path}': {' → '.join(keys)} is not a finite {ndim}-D array of numbers"
        )
    return array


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


def _load_arm(document: dict, path: Path, urdf: Path | None) -> PlanarArm:
    recorded = str(_get(document, path, "robot", "urdf"))
    candidates = [Path(urdf)] if urdf is not None else _urdf_candidates(recorded, path)
    # a URDF given by name is taken if it exists at all, so that a FIFO or a folder is named as such
    existing = next((c for c in candidates if (c.exists() if urdf is not None else c.is_file())), None)
    if existing is None:
        if urdf is not None:
            raise SavedResultError(f"cannot replay '{path}': the URDF '{urdf}' does not exist")
        raise SavedResultError(
            f"cannot replay '{path}': its robot '{recorded}' is not found (pass --urdf to give it)"
        )
    gravity = document.get("scenario", {}).get("gravity")
    try:
        check_input_file(existing, MAX_URDF_BYTES)
        arm = PlanarArm(existing, tip=document["robot"].get("tip"), gravity=gravity, num_threads=1)
    except InputFileError as exc:
        raise SavedResultError(f"cannot replay '{path}': its URDF '{existing}': {exc}") from None
    except (RobotModelError, ValueError) as exc:
        raise SavedResultError(f"cannot replay '{path}': {exc}") from None
    joints = document["robot"].get("joints")
    if joints is not None and list(joints) != arm.joint_names:
        raise SavedResultError(
            f"cannot replay '{path}': it moves the joints {', '.join(joints)} but '{existing}' has "
            f"{', '.join(arm.joint_names)}"
        )
    return arm


def load_result(path: str | Path, urdf: str | Path | None = None) -> SavedResult:
    """Read a saved ``result.json`` and the robot it was planned for.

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
    try:
        document = json.loads(read_input_file(path, MAX_RESULT_BYTES).decode("utf-8"))
    except FileNotFoundError:
        raise SavedResultError(f"cannot replay '{path}': no such file") from None
    except UnicodeDecodeError:
        raise SavedResultError(f"cannot replay '{path}': it is not a text file") from None
    except json.JSONDecodeError as exc:
        raise SavedResultError(f"cannot replay '{path}': it is not valid JSON ({exc.msg}, line {exc.lineno})") from None
    except OSError as exc:
        raise SavedResultError(f"cannot replay '{path}': {exc.strerror}") from None
    if not isinstance(document, dict):
        raise SavedResultError(f"cannot replay '{path}': it is JSON but not a result.json written by abc-traj")
    samples = "retimed_samples" if "retimed_samples" in document else "samples"
    t = _array(document, path, samples, "t", ndim=1)
    q = _array(document, path, samples, "q", ndim=2)
    tau = _array(document, path, samples, "tau", ndim=2)
    if q.shape[0] != t.size or tau.shape != q.shape:
        raise SavedResultError(
            f"cannot replay '{path}': its samples disagree in length (t {t.size}, q {q.shape[0]}, tau {tau.shape[0]})"
        )
    if np.any(np.diff(t) <= 0):
        raise SavedResultError(f"cannot replay '{path}': its sample times do not increase")
    arm = _load_arm(document, path, None if urdf is None else Path(urdf))
    if q.shape[1] != arm.n:
        raise SavedResultError(
            f"cannot replay '{path}': its samples have {q.shape[1]} joints but its robot has {arm.n}"
        )
    scenario = document.get("scenario", {})
    try:
        obstacles = tuple(obstacle_from_dict(o) for o in scenario.get("obstacles", []))
    except (TypeError, ValueError) as exc:
        raise SavedResultError(f"cannot replay '{path}': its obstacles are not readable ({exc})") from None
    limits = scenario.get("torque_limits") or [None] * arm.n
    return SavedResult(
        path=path,
        document=document,
        arm=arm,
        t_s=t,
        q_rad=q,
        tau_Nm=tau,
        chain_m=arm.chain_points(q),
        obstacles=obstacles,
        margin_m=float(scenario.get("margin_m", 0.0)),
        start=None if scenario.get("start") is None else np.asarray(scenario["start"], float),
        goal=None if scenario.get("goal") is None else np.asarray(scenario["goal"], float),
        torque_limits_Nm=np.array([np.nan if v is None else float(v) for v in limits]),
        retimed=samples == "retimed_samples",
        link_radii_m=_link_radii(scenario.get("link_radii_m"), arm.n),
    )


def _link_radii(values, n: int) -> np.ndarray | None:
    """The file's link radii (m) when they are n finite non-negative numbers, else None (lines)."""
    try:
        radii = np.asarray(values, float).ravel()
    except (TypeError, ValueError):
        return None
    ok = values is not None and radii.size == n and np.all(np.isfinite(radii)) and np.all(radii >= 0)
    return radii if ok else None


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


def panel_lines(document: dict, joint_names: Sequence[str] | None = None) -> list[str]:
    """The lines of a plan's numbers for the replay page: f and its terms, feasibility (with
    the reasons when the file gives them), clearance, peak torques and speeds, the time-optimal
    reference."""
    fitness = document.get("fitness", {})
    names = list(joint_names or document.get("robot", {}).get("joints", []))
    lines = [
        f"f {_number(fitness.get('f'))}  = f_f {_number(fitness.get('f_f'))} / f_ob {_number(fitness.get('f_ob'))}",
        f"  f_ot {_number(fitness.get('f_ot'), 'N·m')}  f_q {_number(fitness.get('f_q'), 'rad')}",
        f"  f_c {_number(fitness.get('f_c'), 'm')}  t_T {_number(fitness.get('t_T'), 's')}",
    ]
    if "feasible" in fitness:
        checks = "dense check, coal" if isinstance(fitness.get("exact_clearance"), dict) else "dense check"
        lines.append(f"feasible {'yes' if fitness['feasible'] else 'NO'} ({checks})")
    lines += ["  " + describe_infeasibility(item) for item in fitness.get("infeasibility") or []]
    lines += [f"  no motion can be feasible: {reason}" for reason in fitness.get("no_feasible_motion") or []]
    if document.get("scenario", {}).get("obstacles"):
        clearance = fitness.get("min_clearance")
        lines.append("min clearance " + ("-" if clearance is None else f"{1000 * clearance:.2f} mm"))
        exact = fitness.get("exact_clearance")
        if isinstance(exact, dict) and exact.get("clearance_m") is not None:
            obstacle = exact.get("obstacle")
            lines.append(f"  coal {1000 * exact['clearance_m']:.2f} mm: {exact.get('link', '?')} to obstacle "
                         f"{'?' if obstacle is None else obstacle + 1} at t = {_number(exact.get('time_s'), 's')}")
    else:
        lines.append("min clearance - (no obstacles)")
    scenario = document.get("scenario", {})
    for label, key, limits_key, unit in (("peak torque", "peak_torque", "torque_limits", "N·m"),
                                         ("peak speed", "peak_velocity", "velocity_limits", "rad/s")):
        peaks, limits = fitness.get(key), scenario.get(limits_key) or []
        if peaks:
            parts = []
            for j, peak in enumerate(peaks):
                name = names[j] if j < len(names) else f"joint {j + 1}"
                limit = limits[j] if j < len(limits) else None
                parts.append(f"{name} {peak:.3g}" + (f"/{limit:g}" if limit is not None else ""))
            lines.append(f"{label} " + ", ".join(parts) + f" {unit}")
    reference = document.get("time_optimal") or {}
    if reference.get("duration_s") is not None:
        applied = "shown, " if reference.get("applied") else ""
        check = "feasible" if reference.get("feasible") else "NOT feasible"
        lines.append(f"time-optimal (toppra) {reference['duration_s']:.4g} s of the plan's "
                     f"{_number(fitness.get('t_T'), 's')} ({applied}{check})")
    return lines

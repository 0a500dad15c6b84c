"""A saved plan for a controller: its motion at the plan's own samples or resampled at a fixed
rate, as CSV or as a ROS 2 ``trajectory_msgs/msg/JointTrajectory`` in YAML (``abc-traj export``).

A plan's motion is its via-point polynomials (docs/METHOD.md §2), rebuilt from the file's
``solution`` (start, via angles and velocities, goal, segment times), so that a resampled point
lies on the planned motion exactly; a time-optimal (retimed) motion has no polynomials of ours
and is resampled by the cubic Hermite spline through its samples' angles and velocities. Torques
at the exported points are Pinocchio's RNEA with the plan's gravity.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from ..motion.trajectory import ViaPointTrajectory
from .outputs import write_samples_csv, write_text
from .saved import SavedResult

__all__ = ["FORMATS", "MAX_RATE_HZ", "ExportError", "ExportedMotion", "exported_motion", "write_export",
           "joint_trajectory_yaml", "ros_time"]

FORMATS = {"csv": "trajectory.csv", "ros": "trajectory.yaml"}  # format → the file written
MAX_RATE_HZ = 100_000.0  # a controller's rate, at most (1 µs a point would fill memory on long motions)
MAX_POINTS = 2_000_000


class ExportError(ValueError):
    """A saved result cannot be exported as asked (the message is one sentence)."""


@dataclass(frozen=True)
class ExportedMotion:
    """A motion's points: times t_s (N,) s from the start; q (N, n) rad, q̇ rad/s, q̈ rad/s²,
    τ (N, n) N·m; the tip (N, 2) m in the plane; the joints' URDF names."""

    joint_names: list[str]
    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    tau_Nm: np.ndarray
    tip_m: np.ndarray


def _plan_trajectory(saved: SavedResult) -> ViaPointTrajectory | None:
    """The plan's polynomials from its file's solution, or None where the file has none."""
    solution = saved.document.get("solution", {})
    if not all(key in solution for key in ("q_start", "via_q", "via_qd", "q_goal", "segment_times")):
        return None
    try:
        return ViaPointTrajectory.from_via_points(
            np.asarray(solution["q_start"], float), np.asarray(solution["via_q"], float)[None],
            np.asarray(solution["via_qd"], float)[None], np.asarray(solution["q_goal"], float),
            np.asarray(solution["segment_times"], float)[None])
    except (ValueError, TypeError, IndexError) as exc:
        raise ExportError(f"cannot export '{saved.path}': its solution does not make a motion ({exc})") from None


def _rate_times(duration_s: float, rate_hz: float) -> np.ndarray:
    """0, 1/rate, 2/rate, ... up to the motion's end, which is always the last point."""
    count = math.floor(duration_s * rate_hz * (1 + 1e-12)) + 1
    if count > MAX_POINTS:
        raise ExportError(f"--rate {rate_hz:g} Hz makes {count} points of a {duration_s:.4g} s motion, more than "
                          f"the {MAX_POINTS} an export writes")
    t = np.arange(count) / rate_hz
    t = t[t < duration_s - 1e-9 / rate_hz]
    return np.append(t, duration_s)


def exported_motion(saved: SavedResult, rate_hz: float | None = None) -> ExportedMotion:
    """The motion ``saved`` replays, at its own samples or, with ``rate_hz``, every 1/rate s from
    its start and at its end."""
    if rate_hz is not None and not (math.isfinite(rate_hz) and 0 < rate_hz <= MAX_RATE_HZ):
        raise ExportError(f"--rate must be a number of Hz in (0, {MAX_RATE_HZ:g}], got {rate_hz:g}")
    trajectory = None if saved.retimed else _plan_trajectory(saved)
    t0 = saved.t_s[0]
    if trajectory is not None:
        duration = float(trajectory.duration_s[0])
        t = saved.t_s - t0 if rate_hz is None else _rate_times(duration, rate_hz)
        q, qd, qdd = (a[0] for a in trajectory.evaluate(t))
    else:
        if saved.qd_rad_s is None:
            raise ExportError(f"cannot export '{saved.path}': its samples have no velocities (qd), which the "
                              "export needs")
        spline = CubicHermiteSpline(saved.t_s - t0, saved.q_rad, saved.qd_rad_s)
        duration = float(saved.t_s[-1] - t0)
        t = saved.t_s - t0 if rate_hz is None else _rate_times(duration, rate_hz)
        q, qd, qdd = spline(t), spline(t, 1), spline(t, 2)
        if rate_hz is None:  # the samples themselves, with their own accelerations where the file has them
            kept = np.asarray(saved.document.get("retimed_samples", saved.document.get("samples", {})).get("qdd", []),
                              float)
            q, qd, qdd = saved.q_rad, saved.qd_rad_s, kept if kept.shape == q.shape else qdd
    arm = saved.arm
    tau = arm.inverse_dynamics(q, qd, qdd)
    return ExportedMotion(list(arm.joint_names), np.asarray(t, float), q, qd, qdd, tau, arm.chain_points(q)[:, -1])


def ros_time(t_s: float) -> tuple[int, int]:
    """A time from the start as ROS's ``builtin_interfaces/Duration``: (sec, nanosec), nanosec < 10⁹."""
    nanoseconds = round(t_s * 1e9)
    return nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000


def _row(values: np.ndarray) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"  # repr: every float read back exactly


def joint_trajectory_yaml(motion: ExportedMotion, source: str) -> str:
    """``motion`` as a ROS 2 ``trajectory_msgs/msg/JointTrajectory`` in YAML (the form ``ros2 topic
    pub`` and a launch file's parameters read): joint names, then per point positions (rad),
    velocities (rad/s), accelerations (rad/s²), effort (N·m) and time_from_start."""
    lines = [f"# trajectory_msgs/msg/JointTrajectory from abc-traj ({source}); SI units: rad, rad/s, rad/s², N·m",
             "header:", "  stamp: {sec: 0, nanosec: 0}", '  frame_id: ""',
             "joint_names: [" + ", ".join(json.dumps(name) for name in motion.joint_names) + "]", "points:"]
    for t, q, qd, qdd, tau in zip(motion.t_s, motion.q_rad, motion.qd_rad_s, motion.qdd_rad_s2, motion.tau_Nm,
                                  strict=True):
        sec, nanosec = ros_time(float(t))
        lines += [f"  - positions: {_row(q)}", f"    velocities: {_row(qd)}", f"    accelerations: {_row(qdd)}",
                  f"    effort: {_row(tau)}", f"    time_from_start: {{sec: {sec}, nanosec: {nanosec}}}"]
    return "\n".join(lines) + "\n"


def write_export(motion: ExportedMotion, fmt: str, folder: Path, source: str) -> Path:
    """Write ``motion`` in format ``fmt`` (:data:`FORMATS`) into ``folder``; returns the file."""
    path = Path(folder) / FORMATS[fmt]
    if fmt == "ros":
        return write_text(path, joint_trajectory_yaml(motion, source))
    return write_samples_csv(path, motion.joint_names, motion.t_s, motion.q_rad, motion.qd_rad_s, motion.qdd_rad_s2,
                             motion.tau_Nm, motion.tip_m)

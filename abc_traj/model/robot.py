"""The robot model: a planar serial arm read from a URDF into Pinocchio.

A :class:`PlanarArm` holds the Pinocchio ``model`` and ``data`` (as Pinocchio's own examples
pass them around), a ``ModelPool`` for batched inverse dynamics, and what the planner needs on
top of them: the motion plane, the joint and torque limits, the tip frame, batched kinematics in
plane coordinates and inverse kinematics for start and goal points. Reading and checking the
URDF is :mod:`abc_traj.model.urdf`; the plane frame and the closed-form geometry of a planar chain are
:mod:`abc_traj.model.plane_geometry`.

Plane coordinates (docs/METHOD.md §1): the normal ``n`` is the first joint's axis in the world at q = 0 and
the origin is the first joint. ``ŷ`` is world up (+Z) when the plane contains it, otherwise world
+Y projected onto the plane; ``x̂ = ŷ × n``. A positive plane angle is counter-clockwise in the
(x, y) picture, and in a vertical plane gravity acts along −y.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .plane_geometry import AXIS_TOL, PlaneFrame, annulus, posture_angles, two_link_angles, wrap_angle
from .urdf import (
    ERD_PREFIX,
    RobotModelError,
    check_urdf_physics,
    example_robot_data_dir,
    example_robot_data_urdfs,
    link_geometry_points,
    package_dirs,
    read_urdf,
)

if TYPE_CHECKING:  # an annotation only: the model does not depend on the motion
    from ..motion.trajectory import IntervalBounds

__all__ = [
    "RobotModelError",
    "ERD_PREFIX",
    "package_dirs",
    "resolve_urdf",
    "example_robot_data_planar_arms",
    "UnreachableError",
    "PlaneFrame",
    "PlanarArm",
    "check_urdf_physics",
    "example_robot_data_dir",
    "wrap_angle",
]

# Pinocchio joint models that are a rotation about one axis: bounded (nq = 1) and
# unbounded, i.e. URDF "continuous" (nq = 2, stored as cos, sin).
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_CONTINUOUS = {
    "JointModelRUBX",
    "JointModelRUBY",
    "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned",
}
_REACH_TOL = 1e-9  # m; points this far outside the reach are treated as on its border
# Below this many samples per thread one RNEA thread is faster: a planner's batches (about 1 000
# samples) on two threads took 10× as long on a busy machine, where the second thread waits for a core.
RNEA_ROWS_PER_THREAD = 10_000


class UnreachableError(ValueError):
    """A start or goal point lies outside the arm's reach (the message states the reach)."""


def example_robot_data_planar_arms() -> dict[str, Path]:
    """Every URDF of example-robot-data that loads as a planar arm, by its ``erd:`` name."""
    found = {}
    for path in example_robot_data_urdfs():
        try:
            PlanarArm(path)
        except RobotModelError:
            continue
        found[path.stem] = path
    return found


def resolve_urdf(urdf: str | os.PathLike) -> Path:
    """The URDF file of a path, or of ``erd:NAME``: a robot of the installed example-robot-data."""
    text = os.fspath(urdf)
    if not text.startswith(ERD_PREFIX):
        return Path(text)
    name = text[len(ERD_PREFIX):]
    matches = [path for path in example_robot_data_urdfs() if path.stem == name]
    if not matches:
        raise RobotModelError(f"example-robot-data has no robot named '{name}'; its planar arms are "
                              f"{', '.join(ERD_PREFIX + n for n in example_robot_data_planar_arms())}")
    return matches[0]


class PlanarArm:
    """A planar serial arm: Pinocchio model and data plus the planner's view of them.

    Parameters
    ----------
    urdf_path
        URDF file, or ``erd:NAME`` for a robot of the installed example-robot-data (see
        :func:`example_robot_data_planar_arms`). Every actuated joint must be revolute or
        continuous, all joints in one serial chain, all axes parallel (offsets along the axis are
        allowed).
    tip
        Name of the frame used as the tip (end effector), attached to the last joint. Default:
        the last frame of the model, or, where that frame lies on the last joint's axis, the
        point of the last link's collision (else visual) geometry farthest from that axis
        (``tip_from_geometry`` is then True).
    gravity
        World gravity vector in m/s² (3,). Default Pinocchio's (0, 0, −9.81).
    num_threads
        The most threads for batched inverse dynamics (a batch gets one per
        :data:`RNEA_ROWS_PER_THREAD` samples, :meth:`rnea_threads`). Default: the number of CPU cores.

    Attributes
    ----------
    model, data : pinocchio.Model, pinocchio.Data
    n : int
        Number of joints.
    joint_names : list[str]
    plane : PlaneFrame
    torque_limits_Nm : (n,) array
        URDF ``effort`` limits in N·m; NaN where not given (0 or missing).
    velocity_limits_rad_s : (n,) array
        URDF ``velocity`` limits in rad/s; NaN where not given (0 or missing).
    position_lower_rad, position_upper_rad : (n,) arrays
        URDF joint limits in rad; −π / +π where not given (continuous joints, or lower ≥ upper).
    position_limits_given : (n,) bool array
    link_offsets_m : (n, 2) array
        At q = 0, the plane vector from each joint's origin to the next one's (the last row ends
        at the tip).
    link_lengths_m : (n,) array
        Lengths of those vectors.
    axis_signs : (n,) array of ±1
        +1 where the joint axis points along the plane normal, −1 where against it.
    notes : list[str]
        One sentence each on what the URDF leaves out (massless links, missing position limits,
        zero-length links, axes that were normalised); the arm works, but the user should know.
    """

    def __init__(
        self,
        urdf_path: str | os.PathLike,
        *,
        tip: str | None = None,
        gravity: np.ndarray | None = None,
        num_threads: int | None = None,
    ) -> None:
        self.urdf_path = resolve_urdf(urdf_path)
        model, self.notes = read_urdf(self.urdf_path)
        self.model = model
        self._check_serial_revolute()
        if gravity is not None:
            gravity = np.asarray(gravity, float)
            if gravity.shape != (3,) or not np.all(np.isfinite(gravity)):
                raise ValueError("gravity must be three finite numbers (m/s²)")
            model.gravity.linear = gravity
        self.data = model.createData()
        self.n = model.nv
        self.joint_names = list(model.names)[1:]

        q0 = pin.neutral(model)
        pin.forwardKinematics(model, self.data, q0)
        pin.updateFramePlacements(model, self.data)
        axes_world = self._joint_axes_world(q0)
        self.plane = PlaneFrame.from_axis(self.data.oMi[1].translation, axes_world[0])
        self._check_parallel(axes_world)
        self.axis_signs = np.sign(axes_world @ self.plane.normal)

        self.tip_name, self.tip_frame_id = self._find_tip(tip)
        joint_origins = np.array([self.data.oMi[i].translation for i in range(1, self.n + 1)])
        tip_world = self.data.oMf[self.tip_frame_id].translation
        self.tip_from_geometry = False
        on_axis = np.linalg.norm(self.plane.to_plane(tip_world) - self.plane.to_plane(joint_origins[-1]))
        if tip is None and on_axis < _REACH_TOL:
            far_end = self._far_end_of_last_link(joint_origins[-1])
            if far_end is not None:
                tip_world, self.tip_from_geometry = far_end, True
        # The tip as a point fixed in the last joint's frame (m): a frame's origin, or the far end.
        self.tip_in_last_joint_m = np.array(self.data.oMi[self.n].actInv(tip_world))
        chain = self.plane.to_plane(np.vstack([joint_origins, tip_world]))
        self.link_offsets_m = np.diff(chain, axis=0)
        self.link_lengths_m = np.linalg.norm(self.link_offsets_m, axis=1)
        self._link_angles_rad = np.arctan2(self.link_offsets_m[:, 1], self.link_offsets_m[:, 0])
        for k in np.flatnonzero(self.link_lengths_m[:-1] < _REACH_TOL):
            self.notes.append(
                f"joints '{self.joint_names[k]}' and '{self.joint_names[k + 1]}' lie on one axis, so "
                "the link between them has zero length in the plane"
            )

        self._read_limits()
        self._q_index = np.array([model.joints[i].idx_q for i in range(1, self.n + 1)])
        self._is_continuous = np.array(
            [model.joints[i].shortname() in _CONTINUOUS for i in range(1, self.n + 1)]
        )
        self.num_threads = int(num_threads or os.cpu_count() or 1)
        self.pool = pin.ModelPool(model, self.num_threads)

    # ------------------------------------------------------------------ construction checks
    def _check_serial_revolute(self) -> None:
        model, path = self.model, self.urdf_path
        if model.njoints < 3:
            raise RobotModelError(
                f"'{path}' has {model.njoints - 1} moving joint(s); a planar arm needs at least two"
            )
        for i in range(1, model.njoints):
            name, kind = model.names[i], model.joints[i].shortname()
            if kind not in _REVOLUTE | _CONTINUOUS:
                pretty = kind.removeprefix("JointModel")
                raise RobotModelError(
                    f"'{path}': joint '{name}' is of type {pretty}; only revolute and "
                    "continuous joints can form a planar arm"
                )
            if model.parents[i] != i - 1:
                parent = model.parents[i]
                sibling = next(k for k in range(1, i) if model.parents[k] == parent)
                where = "the base" if parent == 0 else f"joint '{model.names[parent]}'"
                raise RobotModelError(
                    f"'{path}' is not a serial chain: joints '{model.names[sibling]}' and '{name}' "
                    f"both branch off {where}"
                )

    def _joint_axes_world(self, q: np.ndarray) -> np.ndarray:
        """(n, 3) unit axes of the joints in the world frame at configuration q."""
        pin.computeJointJacobians(self.model, self.data, q)
        axes = []
        for i in range(1, self.model.njoints):
            jac = pin.getJointJacobian(self.model, self.data, i, pin.ReferenceFrame.WORLD)
            axes.append(jac[3:, self.model.joints[i].idx_v])
        axes = np.array(axes)
        return axes / np.linalg.norm(axes, axis=1, keepdims=True)

    def _check_parallel(self, axes_world: np.ndarray) -> None:
        for i, axis in enumerate(axes_world):
            if np.linalg.norm(np.cross(axis, self.plane.normal)) > AXIS_TOL:
                raise RobotModelError(
                    f"'{self.urdf_path}' is not a planar arm: the axis of joint "
                    f"'{self.model.names[i + 1]}' is not parallel to that of joint "
                    f"'{self.model.names[1]}'"
                )

    def _far_end_of_last_link(self, last_joint_world: np.ndarray) -> np.ndarray | None:
        """World point (3,) of the last link's collision geometry (else its visual geometry)
        farthest from the last joint's axis, in the neutral pose; None without geometry."""
        points = link_geometry_points(self.urdf_path, self.joint_names[-1])
        if points is None:
            return None
        world = (self.data.oMi[self.n].rotation @ points.T).T + self.data.oMi[self.n].translation
        in_plane = self.plane.to_plane(world) - self.plane.to_plane(last_joint_world)
        far = int(np.argmax(np.linalg.norm(in_plane, axis=1)))
        if np.linalg.norm(in_plane[far]) < _REACH_TOL:
            return None
        # On the plane through the last joint: the tip is a point of the plane like the joints.
        return last_joint_world + self.plane.x_axis * in_plane[far, 0] + self.plane.y_axis * in_plane[far, 1]

    def _find_tip(self, tip: str | None) -> tuple[str, int]:
        frames = self.model.frames
        if tip is None:
            frame_id = len(frames) - 1
        elif not self.model.existFrame(tip):
            names = ", ".join(f.name for f in frames[1:])
            raise RobotModelError(f"'{self.urdf_path}' has no frame '{tip}' (frames: {names})")
        else:
            frame_id = self.model.getFrameId(tip)
        frame = frames[frame_id]
        parent = frame.parentJoint
        if parent != self.n:
            raise RobotModelError(
                f"'{self.urdf_path}': tip frame '{frame.name}' is not attached to the last joint "
                f"'{self.joint_names[-1]}'"
            )
        return frame.name, frame_id

    def _read_limits(self) -> None:
        model = self.model
        effort = np.array(model.effortLimit, float)
        self.torque_limits_Nm = np.where(effort > 0, effort, np.nan)
        speed = np.array(model.velocityLimit, float)
        self.velocity_limits_rad_s = np.where(speed > 0, speed, np.nan)
        lower = np.full(self.n, -np.pi)
        upper = np.full(self.n, np.pi)
        given = np.zeros(self.n, bool)
        for k in range(self.n):
            joint = model.joints[k + 1]
            if joint.shortname() in _CONTINUOUS:
                continue
            lo = model.lowerPositionLimit[joint.idx_q]
            hi = model.upperPositionLimit[joint.idx_q]
            if np.isfinite(lo) and np.isfinite(hi) and lo < hi:
                lower[k], upper[k], given[k] = lo, hi, True
        self.position_lower_rad, self.position_upper_rad = lower, upper
        self.position_limits_given = given

    # ------------------------------------------------------------------------ properties
    @property
    def reach_m(self) -> tuple[float, float]:
        """(inner, outer) radius in m of the annulus the tip can reach around the first joint."""
        return annulus(self.link_lengths_m)

    @property
    def gravity(self) -> np.ndarray:
        """World gravity vector (3,) in m/s²."""
        return np.array(self.model.gravity.linear)

    # ----------------------------------------------------------------------- conversions
    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration vectors for joint angles.

        Parameters
        ----------
        q : (..., n) joint angles in rad.

        Returns
        -------
        (..., nq) array: the angle for revolute joints, (cos, sin) for continuous ones.
        """
        q = np.asarray(q, float)
        if not self._is_continuous.any():
            return q
        out = np.empty(q.shape[:-1] + (self.model.nq,))
        for k in range(self.n):
            iq = self._q_index[k]
            if self._is_continuous[k]:
                out[..., iq] = np.cos(q[..., k])
                out[..., iq + 1] = np.sin(q[..., k])
            else:
                out[..., iq] = q[..., k]
        return out

    # ---------------------------------------------------------------------------- dynamics
    def rnea_threads(self, rows: int) -> int:
        """Threads for one ``rneaInParallel`` call on ``rows`` samples: one per
        :data:`RNEA_ROWS_PER_THREAD`, at least one and at most ``num_threads``. Each sample's
        torques are computed alone, so the count changes no result."""
        return max(1, min(self.num_threads, rows // RNEA_ROWS_PER_THREAD))

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torques τ = RNEA(q, q̇, q̈) for many states at once.

        Parameters
        ----------
        q, qd, qdd : (..., n) arrays
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s²), same shape.

        Returns
        -------
        (..., n) array of joint torques in N·m, computed by Pinocchio's ``rneaInParallel``.
        """
        q, qd, qdd = (np.asarray(a, float) for a in (q, qd, qdd))
        if not (q.shape == qd.shape == qdd.shape) or q.shape[-1] != self.n:
            raise ValueError(f"q, qd and qdd must have the same shape (..., {self.n})")
        lead = q.shape[:-1]
        rows = int(np.prod(lead))
        config = self.configuration(q.reshape(rows, self.n))
        # Eigen reads column-major (nq, B) matrices: the transposes of C-ordered (B, nq) arrays
        # are exactly that, so no copy is made.
        tau = pin.rneaInParallel(
            self.rnea_threads(rows),
            self.pool,
            np.ascontiguousarray(config).T,
            np.ascontiguousarray(qd.reshape(rows, self.n)).T,
            np.ascontiguousarray(qdd.reshape(rows, self.n)).T,
        )
        return np.asarray(tau).T.reshape(lead + (self.n,))

    # --------------------------------------------------------------------------- kinematics
    def plane_angles(self, q: np.ndarray) -> np.ndarray:
        """Absolute plane angles (..., n) in rad of the link vectors for joint angles q (..., n)."""
        q = np.asarray(q, float)
        return np.cumsum(self.axis_signs * q, axis=-1) + self._link_angles_rad

    @property
    def angle_mixing(self) -> np.ndarray:
        """(n, n) matrix A with plane_angles(q) = A @ q + const: link i turns with joints 1..i."""
        return np.tril(np.ones((self.n, self.n))) * self.axis_signs

    def link_motion_bounds(self, bounds: IntervalBounds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """How far, how fast and how sharply any point of each link can move within each interval.

        A point of link l is Σ_{i<l} L_i·e(θ_i) + s·L_l·e(θ_l), with θ the plane angles. Since
        |e(a) − e(b)| ≤ |a − b| it moves at most Σ_{i≤l} L_i·∫|θ̇_i|, at a speed of at most
        Σ_{i≤l} L_i·|θ̇_i|, and its acceleration Σ L_i·(θ̈_i·e⊥ − θ̇_i²·e) is at most
        Σ_{i≤l} L_i·(|θ̈_i| + θ̇_i²) in size.

        ``bounds`` are plane-angle bounds (from :meth:`ViaPointTrajectory.interval_bounds` with
        ``mixing=angle_mixing``). Returns the movement (m), speed (m/s) and acceleration (m/s²)
        bounds, each (B, N − 1, n), one per link.
        """
        lengths = self.link_lengths_m
        movement = np.cumsum(lengths * bounds.variation, axis=-1)
        speed = np.cumsum(lengths * bounds.peak_rate, axis=-1)
        acceleration = np.cumsum(lengths * (bounds.peak_acceleration + bounds.peak_rate**2), axis=-1)
        return movement, speed, acceleration

    def chain_points(self, q: np.ndarray) -> np.ndarray:
        """Joint origins and tip in plane coordinates, for many configurations at once.

        Parameters
        ----------
        q : (..., n) joint angles in rad.

        Returns
        -------
        (..., n + 1, 2) array in m: row 0 is the first joint (the plane origin, always (0, 0)),
        rows 1..n−1 the other joints, row n the tip.
        """
        angles = self.plane_angles(q)
        links = np.stack([np.cos(angles), np.sin(angles)], axis=-1) * self.link_lengths_m[:, None]
        points = np.zeros(angles.shape[:-1] + (self.n + 1, 2))
        np.cumsum(links, axis=-2, out=points[..., 1:, :])
        return points

    def tip_position(self, q: np.ndarray) -> np.ndarray:
        """Tip position (..., 2) in m, plane coordinates, for joint angles q (..., n)."""
        return self.chain_points(q)[..., -1, :]

    # ---------------------------------------------------------------------- inverse kinematics
    def check_reachable(self, point: np.ndarray, what: str = "point") -> np.ndarray:
        """Return ``point`` as a (2,) array, or raise :class:`UnreachableError` stating the reach."""
        point = np.asarray(point, float).reshape(2)
        inner, outer = self.reach_m
        dist = float(np.hypot(*point))
        if dist > outer + _REACH_TOL or dist < inner - _REACH_TOL:
            ring = f"at most {outer:.4g} m" if inner <= 0 else f"between {inner:.4g} and {outer:.4g} m"
            raise UnreachableError(
                f"the {what} ({point[0]:.4g}, {point[1]:.4g}) m is {dist:.4g} m from the first "
                f"joint, but the tip reaches only points {ring} from it"
            )
        return point

    def ik_two_link(self, point: np.ndarray, elbow: int) -> np.ndarray:
        """Joint angles (n,) for a 2-link arm with the tip at ``point`` (plane, m).

        ``elbow`` = +1 takes the non-negative elbow bend (link 2 turned counter-clockwise from
        link 1 in the plane; the elbow lies clockwise of the line from the first joint to the
        tip, i.e. below it when reaching to the right: "elbow down"), −1 the other ("elbow up").
        """
        if self.n != 2:
            raise ValueError("ik_two_link needs a 2-link arm")
        point = self.check_reachable(point)
        absolute = two_link_angles(
            point[None, :], self.link_lengths_m[0], self.link_lengths_m[1], np.array([elbow])
        )[0]
        return self._joint_angles_from_plane(absolute)

    def ik_posture(self, point: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Joint angles for an arm with n ≥ 3 joints, tip at ``point``, posture chosen by z.

        The map (:func:`abc_traj.model.plane_geometry.posture_angles`) is deterministic and covers every
        pose that puts the tip on the point; at z = 0 every link points as nearly along the line
        from the first joint to the point as it can, with a non-negative elbow bend.

        Parameters
        ----------
        point : (2,) plane coordinates in m.
        z : (..., n − 2) posture parameters in rad.

        Returns
        -------
        (..., n) joint angles in rad.
        """
        if self.n < 3:
            raise ValueError("ik_posture needs an arm with at least three joints")
        point = self.check_reachable(point)
        z = np.asarray(z, float)
        if z.shape[-1] != self.n - 2:
            raise ValueError(f"z must have {self.n - 2} entries per row")
        lead = z.shape[:-1]
        absolute = posture_angles(point, z.reshape(-1, self.n - 2), self.link_lengths_m)
        return self._joint_angles_from_plane(absolute).reshape(lead + (self.n,))

    def _joint_angles_from_plane(self, absolute: np.ndarray) -> np.ndarray:
        """Joint angles (rad, wrapped to [−π, π)) that give absolute link angles (..., n)."""
        cumulative = absolute - self._link_angles_rad
        relative = np.diff(cumulative, axis=-1, prepend=0.0)
        return wrap_angle(self.axis_signs * relative)


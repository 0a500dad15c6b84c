"""The robot model: a planar serial arm read from a URDF into Pinocchio.

A :class:`PlanarArm` holds the Pinocchio ``model`` and ``data`` (as Pinocchio's own examples
pass them around), a ``ModelPool`` for batched inverse dynamics, and what the planner needs on
top of them: the motion plane, the joint and torque limits, the tip frame, batched kinematics in
plane coordinates and inverse kinematics for start and goal points.

Plane coordinates (docs/METHOD.md §1): the normal ``n`` is the first joint's axis in the world at q = 0 and
the origin is the first joint. ``ŷ`` is world up (+Z) when the plane contains it, otherwise world
+Y projected onto the plane; ``x̂ = ŷ × n``. A positive plane angle is counter-clockwise in the
(x, y) picture, and in a vertical plane gravity acts along −y.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin

from .trajectory import IntervalBounds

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
_AXIS_TOL = 1e-6  # |sin| of the angle between two joint axes still called parallel
_REACH_TOL = 1e-9  # m; points this far outside the reach are treated as on its border
_INERTIA_RTOL = 1e-6  # relative to the largest principal moment


class RobotModelError(ValueError):
    """The URDF cannot be read or is not a planar serial arm (the message is one sentence)."""


class UnreachableError(ValueError):
    """A start or goal point lies outside the arm's reach (the message states the reach)."""


def example_robot_data_dir() -> Path:
    """Return the folder that ``package://example-robot-data/...`` URIs resolve against.

    ``example-robot-data`` installs its robots under ``<site-packages>/cmeel.prefix/share``;
    this is that ``share`` folder, so ``share/example-robot-data/robots/...`` exists below it.
    """
    share = metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share")
    return Path(str(share))


def package_dirs(urdf_path: Path) -> list[str]:
    """Folders ``package://`` URIs may resolve against: example-robot-data and the URDF's own."""
    dirs = []
    with contextlib.suppress(Exception):
        dirs.append(str(example_robot_data_dir()))
    dirs.extend(str(d) for d in Path(urdf_path).resolve().parents)
    return dirs


def _link_geometry_points(urdf_path: Path, joint_name: str) -> np.ndarray | None:
    """Points (P, 3), in its own frame, of the geometry of the child link of joint ``joint_name``:
    its collision geometry, else its visual geometry (yourdfpy reads the URDF, trimesh the
    meshes, ``package://`` resolved as for Pinocchio); None when it has none."""
    import logging

    import trimesh
    import yourdfpy

    def resolve(name: str) -> str:
        if name.startswith("package://"):
            for folder in package_dirs(urdf_path):
                candidate = Path(folder) / name[len("package://"):]
                if candidate.exists():
                    return str(candidate)
        return name if Path(name).is_absolute() else str(Path(urdf_path).parent / name)

    logger = logging.getLogger("yourdfpy")
    level, logger.level = logger.level, logging.ERROR  # its notes on unusual URDFs are ours to make
    try:
        robot = yourdfpy.URDF.load(str(urdf_path), load_meshes=False, build_scene_graph=False,
                                   build_collision_scene_graph=False, filename_handler=resolve)
    finally:
        logger.level = level
    joint = next((j for j in robot.robot.joints if j.name == joint_name), None)
    link = None if joint is None else robot.link_map.get(joint.child)
    for elements in ([], []) if link is None else (link.collisions, link.visuals):
        points = [_element_points(element, resolve, trimesh) for element in elements]
        points = [p for p in points if p is not None]
        if points:
            return np.vstack(points)
    return None


def _element_points(element, resolve, trimesh) -> np.ndarray | None:
    """Vertices (P, 3) in the link frame of one URDF collision or visual element."""
    geometry = element.geometry
    if geometry.mesh is not None:
        scale = 1.0 if geometry.mesh.scale is None else np.asarray(geometry.mesh.scale, float)
        vertices = np.asarray(trimesh.load(resolve(geometry.mesh.filename), force="mesh").vertices, float) * scale
    elif geometry.box is not None:
        half = np.asarray(geometry.box.size, float) / 2
        vertices = np.array(np.meshgrid(*[[-h, h] for h in half])).reshape(3, -1).T
    elif geometry.cylinder is not None:
        angles = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        radius, half = geometry.cylinder.radius, geometry.cylinder.length / 2
        ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
        vertices = np.vstack([np.hstack([ring, np.full((64, 1), z)]) for z in (-half, half)])
    elif geometry.sphere is not None:
        vertices = np.vstack([np.eye(3), -np.eye(3)]) * geometry.sphere.radius
    else:
        return None
    origin = np.eye(4) if element.origin is None else np.asarray(element.origin, float)
    return vertices @ origin[:3, :3].T + origin[:3, 3]


ERD_PREFIX = "erd:"  # "erd:NAME" names robots/*/urdf/NAME.urdf of example-robot-data


def _example_robot_data_urdfs() -> list[Path]:
    return sorted((example_robot_data_dir() / "example-robot-data" / "robots").glob("*/urdf/*.urdf"))


def example_robot_data_planar_arms() -> dict[str, Path]:
    """Every URDF of example-robot-data that loads as a planar arm, by its ``erd:`` name."""
    found = {}
    for path in _example_robot_data_urdfs():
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
    matches = [path for path in _example_robot_data_urdfs() if path.stem == name]
    if not matches:
        raise RobotModelError(f"example-robot-data has no robot named '{name}'; its planar arms are "
                              f"{', '.join(ERD_PREFIX + n for n in example_robot_data_planar_arms())}")
    return matches[0]


@dataclass(frozen=True)
class PlaneFrame:
    """The motion plane: origin and orthonormal axes, all in world coordinates (m)."""

    origin: np.ndarray  # (3,) m, the first joint's origin
    x_axis: np.ndarray  # (3,) unit
    y_axis: np.ndarray  # (3,) unit
    normal: np.ndarray  # (3,) unit, the first joint's axis

    @classmethod
    def from_axis(cls, origin: np.ndarray, normal: np.ndarray) -> PlaneFrame:
        """Build the plane frame of docs/METHOD.md §1 from the first joint's origin and axis (world)."""
        normal = np.asarray(normal, float) / np.linalg.norm(normal)
        up = np.array([0.0, 0.0, 1.0])
        if abs(normal @ up) < _AXIS_TOL:
            y_axis = up
        else:
            world_y = np.array([0.0, 1.0, 0.0])
            y_axis = world_y - (world_y @ normal) * normal
            y_axis /= np.linalg.norm(y_axis)
        x_axis = np.cross(y_axis, normal)
        return cls(np.asarray(origin, float).copy(), x_axis, y_axis, normal)

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) matrix whose columns are x̂, ŷ, n̂: plane → world rotation."""
        return np.column_stack([self.x_axis, self.y_axis, self.normal])

    def to_plane(self, points_world: np.ndarray) -> np.ndarray:
        """Project world points (..., 3) in m onto the plane: (..., 2) in m."""
        rel = np.asarray(points_world, float) - self.origin
        return np.stack([rel @ self.x_axis, rel @ self.y_axis], axis=-1)

    def to_world(self, points_plane: np.ndarray) -> np.ndarray:
        """Lift plane points (..., 2) in m to world points (..., 3) in m (on the plane)."""
        p = np.asarray(points_plane, float)
        return self.origin + p[..., :1] * self.x_axis + p[..., 1:2] * self.y_axis

    def as_dict(self) -> dict:
        """JSON-ready description of the frame."""
        return {
            "origin": self.origin.tolist(),
            "x_axis": self.x_axis.tolist(),
            "y_axis": self.y_axis.tolist(),
            "normal": self.normal.tolist(),
        }


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Wrap angles (rad) into [−π, π)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def _read_urdf(path: Path) -> tuple[pin.Model, list[str]]:
    """Load a URDF with Pinocchio; return the model and notes on what the URDF leaves out.

    Every failure becomes one :class:`RobotModelError` sentence. The physics is checked on the
    XML first (see :func:`check_urdf_physics`): the URDF parser under Pinocchio drops values it
    cannot read with a warning, so a mass of "abc" would otherwise become a massless link.
    """
    if not path.is_file():
        raise RobotModelError(f"cannot read URDF '{path}': no such file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise RobotModelError(f"'{path}' is not valid XML ({exc})") from None
    except OSError as exc:
        raise RobotModelError(f"cannot read URDF '{path}': {exc.strerror}") from None
    if root.tag != "robot":
        raise RobotModelError(f"'{path}' is not a URDF: its root element is <{root.tag}>, not <robot>")
    for joint in root.iter("joint"):
        if joint.find("mimic") is not None:
            raise RobotModelError(
                f"'{path}': joint '{joint.get('name')}' mimics another joint; "
                "only independent revolute joints are supported"
            )
    notes = check_urdf_physics(root, path)
    with _c_stderr_captured() as parser_lines:
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio reports URDF errors as ValueError/RuntimeError
            failure = exc
        else:
            failure = None
    if failure is not None:
        # The parser's own first error names the cause; Pinocchio's message only says "invalid".
        errors = [line.split("Error:", 1)[1].strip() for line in parser_lines if "Error:" in line]
        text = str(failure).strip()
        reason = errors[0].rstrip(".") if errors else (text.splitlines()[0] if text else type(failure).__name__)
        raise RobotModelError(f"Pinocchio cannot build a model from '{path}': {reason}")
    return model, notes


@contextlib.contextmanager
def _c_stderr_captured() -> Iterator[list[str]]:
    """Collect what C++ code writes to file descriptor 2 (the URDF parser's messages).

    The parser prints several "Error: ... at line N in .../urdf_parser/..." lines straight to
    the process's stderr; they would land on the user's terminal before our one sentence. The
    lines are in the yielded list once the block has ended.
    """
    lines: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read().decode("utf-8", "replace").splitlines())


def _urdf_numbers(element: ET.Element, attribute: str, count: int, default: str, where: str) -> np.ndarray:
    """The ``count`` finite numbers of an attribute (space-separated), or a RobotModelError."""
    text = element.get(attribute, default)
    words = text.split()
    try:
        values = np.array([float(w) for w in words])
    except ValueError:
        values = None
    if values is None or values.size != count or not np.all(np.isfinite(values)):
        kind = "a finite number" if count == 1 else f"{count} finite numbers"
        raise RobotModelError(f"{where}: {attribute}=\"{text}\" must be {kind}")
    return values


def _check_origin(element: ET.Element, where: str) -> None:
    origin = element.find("origin")
    if origin is not None:
        _urdf_numbers(origin, "xyz", 3, "0 0 0", f"{where}, origin")
        _urdf_numbers(origin, "rpy", 3, "0 0 0", f"{where}, origin")


def _check_inertial(link: ET.Element, where: str) -> float:
    """Check a link's <inertial>; return its mass in kg (0 when it has none)."""
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0
    _check_origin(inertial, f"{where}, inertial")
    mass_element = inertial.find("mass")
    mass = 0.0 if mass_element is None else float(
        _urdf_numbers(mass_element, "value", 1, "", f"{where}, mass")[0]
    )
    if mass < 0:
        raise RobotModelError(f"{where}: the mass {mass:g} kg is negative; a mass must be positive")
    element = inertial.find("inertia")
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    if element is None:
        moments = np.zeros(6)
    else:
        moments = np.array([_urdf_numbers(element, k, 1, "0", f"{where}, inertia")[0] for k in names])
    ixx, ixy, ixz, iyy, iyz, izz = moments
    principal = np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    scale = max(float(np.abs(principal).max()), np.finfo(float).tiny)
    # Zero moments are allowed (point masses, thin rods); CAD exports round, hence the tolerance.
    if principal[0] < -_INERTIA_RTOL * scale:
        raise RobotModelError(
            f"{where}: the inertia matrix has a negative principal moment ({principal[0]:.4g} kg·m²); "
            "it must be positive semi-definite"
        )
    if principal[0] + principal[1] < principal[2] - _INERTIA_RTOL * scale:
        raise RobotModelError(
            f"{where}: the principal moments of inertia {', '.join(f'{v:.4g}' for v in principal)} kg·m² "
            "break the triangle inequality (the two smaller must add up to at least the largest), "
            "so no rigid body has them"
        )
    return mass


def check_urdf_physics(root: ET.Element, path: str | os.PathLike) -> list[str]:
    """Check the physical values of a parsed URDF; return notes on what it leaves out.

    Refused, each with one :class:`RobotModelError` sentence naming the link or joint: masses
    that are not finite or negative, inertias that are not finite, not positive semi-definite
    or break the triangle inequality, origins that are not finite, joint axes that are not
    finite or zero, limits that are not finite, negative efforts or velocities, and a lower
    position limit above the upper one. Noted: links moved by a joint that carry no mass,
    revolute joints without position limits, axes that are not unit vectors (Pinocchio
    normalises them).
    """
    notes = []
    masses = {}
    for link in root.iter("link"):
        masses[link.get("name")] = _check_inertial(link, f"'{path}': link '{link.get('name')}'")
    unlimited, massless = [], []
    for joint in root.iter("joint"):
        name, kind = joint.get("name"), joint.get("type")
        where = f"'{path}': joint '{name}'"
        _check_origin(joint, where)
        if kind not in ("revolute", "continuous", "prismatic"):
            continue  # fixed joints (and the kinds refused later) have no axis or limits to use
        axis_element = joint.find("axis")
        if axis_element is not None:
            axis = _urdf_numbers(axis_element, "xyz", 3, "1 0 0", f"{where}, axis")
            length = float(np.linalg.norm(axis))
            if length == 0:
                raise RobotModelError(f"{where}: the axis (0, 0, 0) has no direction; give a unit vector")
            if abs(length - 1.0) > _AXIS_TOL:
                notes.append(f"joint '{name}': axis ({', '.join(f'{v:g}' for v in axis)}) is not a unit "
                             "vector; it is used normalised")
        limit = joint.find("limit")
        if limit is not None:
            lower, upper, effort, velocity = (
                float(_urdf_numbers(limit, key, 1, "0", f"{where}, limit")[0])
                for key in ("lower", "upper", "effort", "velocity")
            )
            if effort < 0 or velocity < 0:
                raise RobotModelError(f"{where}: the effort and velocity limits must not be negative, "
                                      f"got effort {effort:g} and velocity {velocity:g}")
            if kind == "revolute" and lower > upper:
                raise RobotModelError(f"{where}: the lower position limit {lower:g} rad is above the "
                                      f"upper one {upper:g} rad")
            if kind == "revolute" and lower == upper:
                unlimited.append(name)
        elif kind == "revolute":
            unlimited.append(name)
        child = joint.find("child")
        if kind in ("revolute", "continuous") and child is not None and masses.get(child.get("link"), 0.0) == 0:
            massless.append(child.get("link"))
    if unlimited:
        notes.append(f"joint(s) {', '.join(unlimited)} have no position limits in the URDF; "
                     "they are limited to [-π, π] rad")
    if massless:
        notes.append(f"link(s) {', '.join(massless)} have no mass in the URDF (no inertial, or mass 0): "
                     "they add no torque")
    return notes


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
        Threads for batched inverse dynamics. Default: the number of CPU cores.

    Attributes
    ----------
    model, data : pinocchio.Model, pinocchio.Data
    n : int
        Number of joints.
    joint_names : list[str]
    plane : PlaneFrame
    torque_limits_Nm : (n,) array
        URDF ``effort`` limits in N·m; NaN where not given (0 or missing).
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
        model, self.notes = _read_urdf(self.urdf_path)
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
            if np.linalg.norm(np.cross(axis, self.plane.normal)) > _AXIS_TOL:
                raise RobotModelError(
                    f"'{self.urdf_path}' is not a planar arm: the axis of joint "
                    f"'{self.model.names[i + 1]}' is not parallel to that of joint "
                    f"'{self.model.names[1]}'"
                )

    def _far_end_of_last_link(self, last_joint_world: np.ndarray) -> np.ndarray | None:
        """World point (3,) of the last link's collision geometry (else its visual geometry)
        farthest from the last joint's axis, in the neutral pose; None without geometry."""
        points = _link_geometry_points(self.urdf_path, self.joint_names[-1])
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
        return _annulus(self.link_lengths_m)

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
            min(self.num_threads, rows),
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
        absolute = _two_link_angles(
            point[None, :], self.link_lengths_m[0], self.link_lengths_m[1], np.array([elbow])
        )[0]
        return self._joint_angles_from_plane(absolute)

    def ik_posture(self, point: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Joint angles for an arm with n ≥ 3 joints, tip at ``point``, posture chosen by z.

        The map z ∈ [−π, π]^(n−2) → goal poses is deterministic and covers every pose that puts
        the tip on the point. Working from the last link inwards, each link beyond the third
        takes the absolute angle α + ψ (α the direction to its target, ψ spread over the
        angles that leave its target reachable for the inner links); for the third link one
        parameter also picks the elbow bend of the inner two: |z| ≤ π/2 the non-negative bend,
        otherwise the other. At z = 0 every link points as nearly along the line from the first
        joint to the point as it can, with a non-negative elbow bend (for the human arm: the
        hand in line with that line).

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
        u = np.clip(z.reshape(-1, self.n - 2) / np.pi, -1.0, 1.0)
        rows = u.shape[0]
        lengths = self.link_lengths_m
        absolute = np.empty((rows, self.n))
        target = np.broadcast_to(point, (rows, 2)).copy()
        elbow = np.ones(rows)
        for m in range(self.n, 2, -1):  # link index m (1-based) from the outermost inwards
            s = u[:, m - 3]
            if m == 3:  # this parameter also chooses the elbow branch of links 1 and 2
                elbow = np.where(np.abs(s) <= 0.5, 1.0, -1.0)
                s = np.where(np.abs(s) <= 0.5, 2.0 * s, np.sign(s) * (2.0 - 2.0 * np.abs(s)))
            inner, outer = _annulus(lengths[: m - 1])
            psi = _spread_angle(target, lengths[m - 1], inner, outer, s)
            alpha = np.arctan2(target[:, 1], target[:, 0])
            absolute[:, m - 1] = alpha + psi
            target = target - lengths[m - 1] * np.stack(
                [np.cos(absolute[:, m - 1]), np.sin(absolute[:, m - 1])], axis=-1
            )
        absolute[:, :2] = _two_link_angles(target, lengths[0], lengths[1], elbow)
        return self._joint_angles_from_plane(absolute).reshape(lead + (self.n,))

    def _joint_angles_from_plane(self, absolute: np.ndarray) -> np.ndarray:
        """Joint angles (rad, wrapped to [−π, π)) that give absolute link angles (..., n)."""
        cumulative = absolute - self._link_angles_rad
        relative = np.diff(cumulative, axis=-1, prepend=0.0)
        return wrap_angle(self.axis_signs * relative)


def _annulus(lengths: np.ndarray) -> tuple[float, float]:
    """(inner, outer) reach in m of a planar chain with the given link lengths."""
    total = float(np.sum(lengths))
    return max(0.0, 2.0 * float(np.max(lengths)) - total), total


def _two_link_angles(target: np.ndarray, l1: float, l2: float, elbow: np.ndarray) -> np.ndarray:
    """Absolute plane angles (B, 2) of two links reaching targets (B, 2); elbow sign (B,)."""
    dist_sq = np.sum(target**2, axis=-1)
    if l1 > 0 and l2 > 0:
        cos_bend = np.clip((dist_sq - l1**2 - l2**2) / (2.0 * l1 * l2), -1.0, 1.0)
        bend = elbow * np.arccos(cos_bend)
    else:  # a zero-length link: the bend does not move the tip
        bend = np.zeros_like(dist_sq)
    first = np.arctan2(target[:, 1], target[:, 0]) - np.arctan2(
        l2 * np.sin(bend), l1 + l2 * np.cos(bend)
    )
    return np.stack([first, first + bend], axis=-1)


def _spread_angle(
    target: np.ndarray, length: float, inner: float, outer: float, s: np.ndarray
) -> np.ndarray:
    """Angle ψ (B,) of the outermost link relative to the direction of its target.

    The inner links must reach ``target − length·e(α + ψ)``, whose distance d satisfies
    d² = ρ² + L² − 2ρL cos ψ; d ∈ [inner, outer] makes |ψ| ∈ [ψ_a, ψ_b]. s ∈ [−1, 1] maps
    onto that set: ψ = sign(s)·(ψ_a + |s|(ψ_b − ψ_a)), with sign(0) = +1.
    """
    rho = np.hypot(target[:, 0], target[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 2.0 * rho * length
        cos_hi = np.where(denom > 0, (rho**2 + length**2 - inner**2) / denom, 1.0)
        cos_lo = np.where(denom > 0, (rho**2 + length**2 - outer**2) / denom, -1.0)
    psi_a = np.arccos(np.clip(cos_hi, -1.0, 1.0))
    psi_b = np.arccos(np.clip(cos_lo, -1.0, 1.0))
    sign = np.where(s >= 0, 1.0, -1.0)
    return sign * (psi_a + np.abs(s) * (psi_b - psi_a))

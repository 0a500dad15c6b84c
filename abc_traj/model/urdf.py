"""Reading a URDF: where it is, whether its physics is sound, its Pinocchio model, its link geometry.

``package://`` URIs resolve against the installed example-robot-data and the URDF's own folders.
:func:`read_urdf` checks the physical values on the XML (:func:`check_urdf_physics`) before
Pinocchio builds the model, so that every failure is one :class:`RobotModelError` sentence and
what the URDF leaves out comes back as notes. :func:`link_geometry_points` reads a link's
collision (else visual) geometry as points, for the tip of an arm whose last frame lies on its
last joint's axis.
"""

from __future__ import annotations

import contextlib
import os
import stat
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin

from .plane_geometry import AXIS_TOL

__all__ = [
    "RobotModelError",
    "ERD_PREFIX",
    "example_robot_data_dir",
    "example_robot_data_urdfs",
    "package_dirs",
    "link_geometry_points",
    "urdf_geometry",
    "child_link",
    "element_core",
    "read_urdf",
    "check_urdf_physics",
]


_INERTIA_RTOL = 1e-6  # relative to the largest principal moment


class RobotModelError(ValueError):
    """The URDF cannot be read or is not a planar serial arm (the message is one sentence)."""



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


def urdf_geometry(urdf_path: Path):
    """The URDF read by yourdfpy (no meshes loaded) and the function that turns its mesh file
    names into paths, ``package://`` resolved as for Pinocchio."""
    import logging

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
    return robot, resolve


def child_link(robot, joint_name: str):
    """The yourdfpy link moved by joint ``joint_name``, or None."""
    joint = next((j for j in robot.robot.joints if j.name == joint_name), None)
    return None if joint is None else robot.link_map.get(joint.child)


def link_geometry_points(urdf_path: Path, joint_name: str) -> np.ndarray | None:
    """Points (P, 3), in its own frame, of the geometry of the child link of joint ``joint_name``:
    its collision geometry, else its visual geometry (yourdfpy reads the URDF, trimesh the
    meshes); None when it has none."""
    robot, resolve = urdf_geometry(urdf_path)
    link = child_link(robot, joint_name)
    for elements in ([], []) if link is None else (link.collisions, link.visuals):
        points = [_element_points(element, resolve) for element in elements]
        points = [p for p in points if p is not None]
        if points:
            return np.vstack(points)
    return None


def element_core(element, resolve) -> tuple[np.ndarray, float] | None:
    """One URDF collision or visual element as a core grown by a radius: points (P, 3) in the
    link frame whose convex hull is the core, and the radius (m) by which it is grown (a
    cylinder's axis ends and radius, a sphere's centre and radius, a box's corners or a mesh's
    vertices and 0); None for a geometry of another kind."""
    import trimesh

    geometry = element.geometry
    radius = 0.0
    if geometry.mesh is not None:
        scale = 1.0 if geometry.mesh.scale is None else np.asarray(geometry.mesh.scale, float)
        vertices = np.asarray(trimesh.load(resolve(geometry.mesh.filename), force="mesh").vertices, float) * scale
    elif geometry.box is not None:
        half = np.asarray(geometry.box.size, float) / 2
        vertices = np.array(np.meshgrid(*[[-h, h] for h in half])).reshape(3, -1).T
    elif geometry.cylinder is not None:
        half = geometry.cylinder.length / 2
        vertices, radius = np.array([[0.0, 0.0, -half], [0.0, 0.0, half]]), float(geometry.cylinder.radius)
    elif geometry.sphere is not None:
        vertices, radius = np.zeros((1, 3)), float(geometry.sphere.radius)
    else:
        return None
    origin = np.eye(4) if element.origin is None else np.asarray(element.origin, float)
    return vertices @ origin[:3, :3].T + origin[:3, 3], radius


def _element_points(element, resolve) -> np.ndarray | None:
    """Vertices (P, 3) in the link frame of one URDF collision or visual element (round shapes
    by 64 points round each rim, a sphere by its six poles)."""
    geometry = element.geometry
    core = element_core(element, resolve)
    if core is None or core[1] == 0:
        return None if core is None else core[0]
    origin = np.eye(4) if element.origin is None else np.asarray(element.origin, float)
    if geometry.cylinder is not None:
        angles = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        radius, half = geometry.cylinder.radius, geometry.cylinder.length / 2
        ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
        vertices = np.vstack([np.hstack([ring, np.full((64, 1), z)]) for z in (-half, half)])
    else:
        vertices = np.vstack([np.eye(3), -np.eye(3)]) * geometry.sphere.radius
    return vertices @ origin[:3, :3].T + origin[:3, 3]


ERD_PREFIX = "erd:"  # "erd:NAME" names robots/*/urdf/NAME.urdf of example-robot-data


def example_robot_data_urdfs() -> list[Path]:
    return sorted((example_robot_data_dir() / "example-robot-data" / "robots").glob("*/urdf/*.urdf"))


def read_urdf(path: Path) -> tuple[pin.Model, list[str]]:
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
    _check_mesh_files(root, path)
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


MAX_MESH_BYTES = 256 * 2**20  # a mesh file larger than this is refused before any reader opens it


def _check_mesh_files(root: ET.Element, path: Path) -> None:
    """Refuse, in one sentence, a mesh the URDF names that is there but is not a regular file (a
    FIFO would block its reader forever, a device never ends) or is larger than
    :data:`MAX_MESH_BYTES`. A mesh that is missing is left to the readers, which do without it."""
    dirs = package_dirs(path)
    for mesh in root.iter("mesh"):
        name = mesh.get("filename") or ""
        if name.startswith("package://"):
            candidates = [Path(folder) / name[len("package://"):] for folder in dirs]
        else:
            candidates = [Path(name) if Path(name).is_absolute() else path.parent / name]
        for candidate in candidates:
            try:
                status = candidate.stat()
            except OSError:
                continue
            if not stat.S_ISREG(status.st_mode):
                raise RobotModelError(f"'{path}': the mesh '{name}' is not a regular file ({candidate})")
            if status.st_size > MAX_MESH_BYTES:
                raise RobotModelError(f"'{path}': the mesh '{name}' is larger than {MAX_MESH_BYTES // 2**20} MiB")
            break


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
            if abs(length - 1.0) > AXIS_TOL:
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


"""Browser replay of a planned motion with meshcat.

A motion is a sampled joint trajectory ``q`` (N, n) in rad at times ``times_s`` (N,) in s. This
module turns it into a meshcat scene: the robot's URDF *visual* geometry (loaded by Pinocchio and
converted to meshcat objects by :class:`pinocchio.visualize.MeshcatVisualizer`), the circular
obstacles as pillars along the plane normal, start and goal markers, the tip path as a line, and
a looping animation made with :class:`meshcat.animation.Animation`. The camera looks at the
motion plane face-on, with the plane's x axis to the right and its y axis up.

Several motions (:class:`Motion`, e.g. saved results of different optimisers, seeds or scenes)
can play together on one time axis, each arm in its own colour (:func:`build_motions_scene`).

Two ways to show it, both with the same on-page controls (no need to open meshcat's own panel):
play / pause, a time slider with the motion's time, the speed (0.1× to 2×; motions shorter than
:data:`SHORT_MOTION_WALL_S` start slowed, see :func:`default_speed`), and a panel of each
motion's numbers (its ``panel`` lines) that is also the legend.

* :func:`write_replay_html` (one motion) and :func:`write_motions_html` write one self-contained
  HTML page (the meshcat viewer's JavaScript and every scene command are embedded) that plays the
  motion when opened from disk, without a server or a network connection.
* :func:`serve_replay` and :func:`serve_motions` start a meshcat server listening on 127.0.0.1
  only and return a :class:`ReplayServer` (a context manager; :meth:`ReplayServer.close` stops
  the server process). :func:`serve_until_interrupted` serves until Ctrl-C.

All points given by the user (obstacle centres, start, goal, tip path) are plane coordinates in
m (see :mod:`abc_traj.robot`); the scene itself is in world coordinates.
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import html
import json
import os
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import uuid
import warnings
import webbrowser
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Iterable, Sequence

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
import zmq
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk
from meshcat.visualizer import ViewerWindow
from numpy.typing import ArrayLike
from pinocchio.visualize import MeshcatVisualizer

from .obstacles import Circle, circles_from
from .robot import PlanarArm, example_robot_data_dir

__all__ = [
    "ReplayError",
    "Motion",
    "ReplayScene",
    "SceneRecorder",
    "ReplayServer",
    "build_scene",
    "build_motions_scene",
    "default_speed",
    "replay_html",
    "write_replay_html",
    "write_motions_html",
    "serve_replay",
    "serve_motions",
    "serve_until_interrupted",
    "wait_until_interrupted",
    "motions_html",
    "LOCALHOST",
]

LOCALHOST = "127.0.0.1"
"""The only address the live replay server listens on."""

ROOT = "abc_traj"
"""Name of the scene node (below meshcat's ``/meshcat``) that holds everything drawn here."""

_CAMERA_FOV_DEG = 30.0  # vertical field of view; narrower than meshcat's 75° to flatten the view
_VIEW_MARGIN = 1.2  # the camera frames the motion's extent times this
_MIN_HALF_EXTENT_M = 0.1
# columns: the viewer's world directions that the plane axes x̂, ŷ, n are turned onto
_VIEW_AXES = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

_START_RGB = (0.20, 0.70, 0.30)
_GOAL_RGB = (0.85, 0.15, 0.15)
_OBSTACLE_RGBA = (0.40, 0.42, 0.48, 0.55)
_TIP_PATH_RGB = (0.15, 0.15, 0.15)
_SKELETON_RGB = ((0.90, 0.45, 0.10), (0.15, 0.45, 0.85), (0.30, 0.65, 0.35), (0.60, 0.35, 0.70))
_BACKGROUND_TOP = [0.97, 0.97, 0.97]
_BACKGROUND_BOTTOM = [0.80, 0.82, 0.85]

MOTION_RGB = ((0.85, 0.15, 0.55), (0.10, 0.55, 0.85), (0.95, 0.60, 0.05), (0.20, 0.65, 0.25),
              (0.55, 0.30, 0.80), (0.45, 0.45, 0.45))
"""Colours of the arms, in order, when several motions are replayed together."""
SHORT_MOTION_WALL_S = 2.0
"""A motion shorter than this (s) plays slowed by default, so that it lasts about this long."""
MIN_SPEED, MAX_SPEED = 0.1, 2.0  # playback speeds the page offers (× real time)
_HOLD_ON_SCREEN_S = 0.5  # default rest on the first and the last pose, s on screen


class ReplayError(RuntimeError):
    """The replay cannot be built or served (the message says why in one sentence)."""


def _rgb_int(rgb: Sequence[float]) -> int:
    """0xRRGGBB from three floats in [0, 1]."""
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


# --------------------------------------------------------------------------------- the scene
@dataclass
class ReplayScene:
    """What :func:`build_scene` put into the viewer.

    Attributes
    ----------
    animation : meshcat.animation.Animation
        The animation that was sent with ``set_animation``.
    duration_s : float
        Length of one loop of the animation in s (the motion plus the holds at both ends).
    motion_duration_s : float
        ``times_s[-1] − times_s[0]`` in s.
    fps : float
        Key frames per second.
    num_frames : int
        Number of key frames of the motion (holds not counted).
    hold_s : float
        Rest (s of animation time) on the first and on the last pose; the motion's time t is
        the animation's time minus this.
    node_paths : list[str]
        meshcat paths of the animated nodes.
    skeleton : bool
        True when the links were drawn as plain cylinders instead of the URDF's visuals.
    camera_target : (3,) array
        Point in the robot's world coordinates (m) at the centre of the view.
    camera_distance_m : float
        Distance (m) of the camera from that point, along the plane normal.
    view_center_plane : (2,) array
        Plane point (m) at the centre of the view.
    """

    animation: Animation
    duration_s: float
    motion_duration_s: float
    fps: float
    num_frames: int
    hold_s: float = 0.0
    node_paths: list[str] = field(default_factory=list)
    skeleton: bool = False
    camera_target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    camera_distance_m: float = 1.0
    view_center_plane: np.ndarray = field(default_factory=lambda: np.zeros(2))


def _check_motion(
    arm: PlanarArm, times_s: ArrayLike, q: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    times = np.asarray(times_s, float)
    angles = np.asarray(q, float)
    if times.ndim != 1 or times.size == 0:
        raise ValueError(f"times_s must be a non-empty 1-D array, got shape {times.shape}")
    if angles.shape != (times.size, arm.n):
        raise ValueError(
            f"q must have shape (len(times_s), n) = ({times.size}, {arm.n}), got {angles.shape}"
        )
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(angles))):
        raise ValueError("times_s and q must be finite")
    if np.any(np.diff(times) <= 0):
        raise ValueError("times_s must be strictly increasing")
    return times, angles


def _plane_points(points: ArrayLike, what: str) -> np.ndarray:
    """Finite plane points as an (M, 2) array (a single point gives M = 1)."""
    arr = np.asarray(points, float)
    if arr.size == 0:
        return np.zeros((0, 2))
    if arr.shape[-1:] != (2,) or arr.ndim > 2 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite plane points (x, y) in m, got shape {arr.shape}")
    if what in ("start", "goal") and arr.size != 2:
        raise ValueError(f"{what} must be one plane point (x, y) in m, got shape {arr.shape}")
    return arr.reshape(-1, 2)


def _package_dirs(urdf_path: Path) -> list[str]:
    """Folders ``package://`` URIs may resolve against: example-robot-data and the URDF's own."""
    dirs = []
    with contextlib.suppress(Exception):
        dirs.append(str(example_robot_data_dir()))
    urdf_path = urdf_path.resolve()
    dirs.extend(str(d) for d in urdf_path.parents)
    return dirs


def _load_visual_model(arm: PlanarArm) -> pin.GeometryModel | None:
    """The URDF's visual geometry, or None (with a warning) when it cannot be loaded."""
    try:
        return pin.buildGeomFromUrdf(
            arm.model,
            str(arm.urdf_path),
            pin.GeometryType.VISUAL,
            package_dirs=_package_dirs(arm.urdf_path),
        )
    except Exception as exc:  # missing mesh, unreadable file ...
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        warnings.warn(
            f"cannot load the visual geometry of '{arm.urdf_path}' ({first}); "
            "the replay draws the links as plain cylinders",
            stacklevel=3,
        )
        return None


def _frame_numbers(duration_s: float, fps: float) -> np.ndarray:
    """Key-frame numbers of a motion lasting ``duration_s``: 0, 1, … and the end exactly.

    Frame f is at f / fps after the start; the last frame is the end of the motion, so its
    number may be fractional.
    """
    whole = int(np.floor(duration_s * fps + 1e-9))
    frames = np.arange(whole + 1, dtype=float)
    if duration_s * fps - whole > 1e-6:
        frames = np.append(frames, duration_s * fps)
    return frames


def _angles_at(times: np.ndarray, q: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Joint angles (F, n) at times ``t_s`` after the motion's start, linearly interpolated.

    After its end a motion rests on its last pose, so motions of different lengths share one
    time axis.
    """
    since_start = times - times[0]
    return np.column_stack([np.interp(t_s, since_start, q[:, j]) for j in range(q.shape[1])])


def _local_box_corners(geometry_object: pin.GeometryObject) -> np.ndarray:
    """(8, 3) corners of the object's local bounding box (scaled), or its origin if unknown."""
    try:
        geom = geometry_object.geometry
        geom.computeLocalAABB()
        lo, hi = np.array(geom.aabb_local.min_), np.array(geom.aabb_local.max_)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ValueError
    except Exception:
        return np.zeros((1, 3))
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    return corners * np.asarray(geometry_object.meshScale, float)


def _rotation_y_to(direction: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) taking local y to ``direction`` and local z to ``normal`` (⊥ direction)."""
    return np.column_stack([np.cross(direction, normal), direction, normal])


def _homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


@dataclass(frozen=True)
class Motion:
    """One arm's motion to replay, with what is drawn around it.

    ``times_s`` (N,) in s, strictly increasing; ``q`` (N, n) in rad. ``obstacles``, ``start``,
    ``goal`` and ``tip_path`` are plane coordinates in m (see :func:`build_scene`); ``label``
    names the motion in the legend and ``panel`` holds the lines of its numbers shown on the page.
    """

    arm: PlanarArm
    times_s: np.ndarray
    q: np.ndarray
    label: str = ""
    obstacles: tuple = ()
    start: np.ndarray | None = None
    goal: np.ndarray | None = None
    tip_path: np.ndarray | None = None
    panel: tuple[str, ...] = ()


@dataclass
class _ArmTracks:
    """The animated nodes of one arm: poses per frame, scales, and the extent they cover."""

    tracks: dict[str, np.ndarray]  # path → (F, 4, 4) rigid poses
    scales: dict[str, np.ndarray]  # path → (3,) intrinsic scale
    extent_points: list[np.ndarray]  # plane points (m) the camera must see
    normal_offsets: list[np.ndarray]  # offsets (m) of the geometry along the plane normal
    skeleton: bool


def _draw_arm(
    visualizer: meshcat.Visualizer, arm: PlanarArm, q_frames: np.ndarray, node: str,
    colour: Sequence[float] | None,
) -> _ArmTracks:
    """Draw ``arm`` below ``node`` in its first pose; return its per-frame poses.

    With ``colour`` None the URDF's visual geometry is drawn (skeleton cylinders when it has
    none); with a colour, every link is a cylinder of that colour, to tell arms apart.
    """
    plane = arm.plane
    chain = arm.chain_points(q_frames)  # (F, n + 1, 2)
    visual_model = _load_visual_model(arm) if colour is None else None
    skeleton = visual_model is None or visual_model.ngeoms == 0
    out = _ArmTracks({}, {}, [chain.reshape(-1, 2)], [np.zeros(1)], skeleton)
    if not skeleton:
        configs = arm.configuration(q_frames)  # (F, nq)
        viz = MeshcatVisualizer(arm.model, None, visual_model)
        viz.initViewer(viewer=visualizer)
        viz.loadViewerModel(rootNodeName=f"{node}/robot")
        data, visual_data = arm.model.createData(), visual_model.createData()
        poses = np.empty((visual_model.ngeoms, len(q_frames), 4, 4))
        for f, config in enumerate(configs):
            pin.updateGeometryPlacements(arm.model, data, visual_model, visual_data, config)
            for g in range(visual_model.ngeoms):
                poses[g, f] = visual_data.oMg[g].homogeneous
        for g, obj in enumerate(visual_model.geometryObjects):
            path = viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
            out.tracks[path] = poses[g]
            out.scales[path] = np.asarray(obj.meshScale, float)
            corners = _local_box_corners(obj)
            rotations, origins = poses[g, :, :3, :3], poses[g, :, None, :3, 3]
            world = np.einsum("fij,kj->fki", rotations, corners) + origins  # (F, 8, 3)
            out.extent_points.append(plane.to_plane(world).reshape(-1, 2))
            out.normal_offsets.append(((world - plane.origin) @ plane.normal).ravel())
        viz.display(configs[0])
        return out
    radius = max(0.01, 0.02 * float(np.max(arm.link_lengths_m)))
    for k in range(arm.n):
        length = float(arm.link_lengths_m[k])
        if length <= 0:
            continue
        path = f"{node}/robot/skeleton/link{k + 1}"
        rgb = colour if colour is not None else _SKELETON_RGB[k % len(_SKELETON_RGB)]
        material = mg.MeshPhongMaterial(color=_rgb_int(rgb))
        visualizer[path].set_object(mg.Cylinder(length, radius), material)
        a, b = plane.to_world(chain[:, k]), plane.to_world(chain[:, k + 1])
        poses = np.array(
            [_homogeneous(_rotation_y_to(d, plane.normal), m) for d, m in zip((b - a) / length, (a + b) / 2)]
        )
        out.tracks[path] = poses
        out.scales[path] = np.ones(3)
        visualizer[path].set_transform(poses[0])
    out.normal_offsets.append(np.array([-radius, radius]))
    return out


def _checked_motion(motion: Motion) -> Motion:
    """The motion with its arrays checked and its plane points as (M, 2) / (2,) arrays."""
    times, angles = _check_motion(motion.arm, motion.times_s, motion.q)
    start = None if motion.start is None else _plane_points(motion.start, "start").reshape(2)
    goal = None if motion.goal is None else _plane_points(motion.goal, "goal").reshape(2)
    tip = motion.arm.tip_position(angles) if motion.tip_path is None else _plane_points(motion.tip_path, "tip_path")
    return Motion(motion.arm, times, angles, motion.label, circles_from(motion.obstacles), start, goal, tip,
                  tuple(motion.panel))


def default_speed(motion_duration_s: float) -> float:
    """Playback speed (0.1× to 1×, in steps of 0.1) at which a motion lasts at least
    :data:`SHORT_MOTION_WALL_S` seconds on screen; 1× for motions that long already."""
    speed = np.floor(10 * motion_duration_s / SHORT_MOTION_WALL_S + 1e-9) / 10
    return float(np.clip(speed, MIN_SPEED, 1.0))


def build_scene(
    visualizer: meshcat.Visualizer,
    arm: PlanarArm,
    times_s: ArrayLike,
    q: ArrayLike,
    *,
    obstacles: Iterable[Circle | Sequence[float]] = (),
    start: ArrayLike | None = None,
    goal: ArrayLike | None = None,
    tip_path: ArrayLike | None = None,
    **options,
) -> ReplayScene:
    """Draw an arm, its surroundings and its motion into a meshcat viewer and animate it.

    Everything is drawn below the node ``/meshcat/abc_traj`` (whatever an earlier call drew
    there is replaced), in the robot's world coordinates. That node itself is placed so that
    the motion plane faces meshcat's default camera, whose orbit controls always aim at the
    viewer's origin with its +z up: the centre of the motion goes to the origin and the plane
    axes x̂, ŷ, n onto the viewer's x, z, −y; the camera looks along +y from distance
    ``camera_distance_m``. So the plane is seen face-on, x̂ to the right and ŷ up.

    Parameters
    ----------
    visualizer : meshcat.Visualizer
        A live viewer (``meshcat.Visualizer(zmq_url=...)``) or one over a :class:`SceneRecorder`.
    arm : PlanarArm
        The robot; its URDF's visual geometry is drawn (meshes with ``package://`` URIs resolve
        against example-robot-data and the URDF's folder and its parents). Without visuals, or if
        they cannot be loaded (a warning says why), each link is drawn as a cylinder.
    times_s : (N,) array
        Sample times in s, strictly increasing.
    q : (N, n) array
        Joint angles in rad at those times.
    obstacles : iterable of Circle or (cx, cy, r)
        Circles in plane coordinates (m), drawn as translucent pillars along the plane normal.
    start, goal : (2,) arrays, optional
        Plane points (m) marked by a green and a red sphere.
    tip_path : (M, 2) array, optional
        Plane points (m) drawn as a line. Default: the tip of the arm along the motion ``q``.
        An empty array draws no line.
    **options
        ``fps``, ``hold_s``, ``loop``, ``play`` as for :func:`build_motions_scene`.

    Returns
    -------
    ReplayScene
    """
    motion = Motion(arm, times_s, q, obstacles=tuple(obstacles), start=start, goal=goal, tip_path=tip_path)
    return build_motions_scene(visualizer, [motion], **options)


def build_motions_scene(
    visualizer: meshcat.Visualizer,
    motions: Sequence[Motion],
    *,
    fps: float = 30.0,
    hold_s: float | None = None,
    loop: bool = True,
    play: bool = True,
) -> ReplayScene:
    """Draw one or several motions into a meshcat viewer, animated on one time axis.

    One motion is drawn as :func:`build_scene` describes. Several are drawn together, each arm
    as cylinders of its own colour (:data:`MOTION_RGB`, in order) with its tip path in that
    colour; every motion starts at time 0 and rests on its last pose until the longest ends.
    The camera is set from the first motion's plane.

    Parameters
    ----------
    motions : sequence of Motion
        At least one.
    fps : float
        Key frames per second; each ``q`` is linearly interpolated over its times at these frames.
    hold_s : float, optional
        The animation rests this long (s of motion time) on the first and on the last pose.
        Default: half a second on screen at :func:`default_speed`.
    loop : bool
        Repeat the animation forever (else it plays once).
    play : bool
        Start playing as soon as the viewer has the scene.
    """
    if not motions:
        raise ValueError("there is no motion to replay")
    motions = [_checked_motion(m) for m in motions]
    duration = max(float(m.times_s[-1] - m.times_s[0]) for m in motions)
    if hold_s is None:
        hold_s = _HOLD_ON_SCREEN_S * default_speed(duration)
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps}")
    if not (np.isfinite(hold_s) and hold_s >= 0):
        raise ValueError(f"hold_s must be non-negative, got {hold_s}")
    frames = _frame_numbers(duration, fps)
    plane = motions[0].arm.plane
    compare = len(motions) > 1

    root = visualizer[ROOT]
    root.delete()

    # ---------------------------------------------------------------- robots: poses of each frame
    tracks: dict[str, np.ndarray] = {}
    scales: dict[str, np.ndarray] = {}
    extent_points: list[np.ndarray] = []
    normal_offsets: list[np.ndarray] = []
    skeleton = True
    for i, motion in enumerate(motions):
        q_frames = _angles_at(motion.times_s, motion.q, frames / fps)
        node = f"{ROOT}/motion{i}" if compare else ROOT
        drawn = _draw_arm(visualizer, motion.arm, q_frames, node, MOTION_RGB[i % len(MOTION_RGB)] if compare else None)
        tracks.update(drawn.tracks)
        scales.update(drawn.scales)
        extent_points += drawn.extent_points + [motion.tip_path]
        normal_offsets += drawn.normal_offsets
        skeleton = skeleton and drawn.skeleton

    # ------------------------------------------------------------------------ static scenery
    distinct = {(tuple(map(float, c.center)), float(c.radius)): c for m in motions for c in m.obstacles}
    circles = list(distinct.values())  # a circle that several scenes share is drawn once
    markers = {}
    for motion in motions:
        for name, point in (("start", motion.start), ("goal", motion.goal)):
            if point is not None:
                markers.setdefault((name, tuple(np.round(point, 9))), point)
    extent_points += list(markers.values())
    corners = np.array([[-1.0, -1.0], [1.0, 1.0]])
    extent_points += [np.add(c.center, c.radius * corners) for c in circles]
    pts = np.vstack([np.reshape(p, (-1, 2)) for p in extent_points])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    half = max(_MIN_HALF_EXTENT_M, 0.5 * float(np.max(hi - lo))) * _VIEW_MARGIN
    center_plane = 0.5 * (lo + hi)
    offsets = np.concatenate(normal_offsets)
    n_lo, n_hi = float(offsets.min()), float(offsets.max())

    marker_radius = float(np.clip(0.03 * half, 0.005, 0.05))
    seen: dict[str, int] = {}
    for (name, _), point in markers.items():
        k = seen[name] = seen.get(name, -1) + 1
        node = visualizer[f"{ROOT}/{name}" + (f"{k}" if k else "")]
        rgb = _START_RGB if name == "start" else _GOAL_RGB
        node.set_object(mg.Sphere(marker_radius), mg.MeshPhongMaterial(color=_rgb_int(rgb)))
        node.set_transform(_homogeneous(np.eye(3), plane.to_world(point)))

    pad = 0.01
    pillar_height = max(0.02, n_hi - n_lo + 2 * pad)
    pillar_mid = 0.5 * (n_lo + n_hi)
    # a pillar is meshcat's cylinder (axis local y) turned so that its axis is the plane normal
    pillar_rotation = _rotation_y_to(plane.normal, -plane.y_axis)
    for i, circle in enumerate(circles):
        node = visualizer[f"{ROOT}/obstacles/{i}"]
        material = mg.MeshPhongMaterial(color=_rgb_int(_OBSTACLE_RGBA), opacity=_OBSTACLE_RGBA[3])
        node.set_object(mg.Cylinder(pillar_height, float(circle.radius)), material)
        centre = plane.to_world(np.asarray(circle.center, float)) + pillar_mid * plane.normal
        node.set_transform(_homogeneous(pillar_rotation, centre))

    for i, motion in enumerate(motions):
        if len(motion.tip_path) >= 2:
            line = motion.arm.plane.to_world(motion.tip_path).T.astype(np.float32)  # (3, M)
            rgb = MOTION_RGB[i % len(MOTION_RGB)] if compare else _TIP_PATH_RGB
            visualizer[f"{ROOT}/tip_path" + (f"{i}" if compare else "")].set_object(
                mg.Line(mg.PointsGeometry(line), mg.LineBasicMaterial(color=_rgb_int(rgb)))
            )

    # -------------------------------------------------------------- viewer: camera, background
    # meshcat's orbit controls always aim the camera at the world origin with world +z up. So
    # the camera stays put, at distance d on the −y side of the origin looking along +y, and the
    # scene node moves instead: the view target goes to the origin and the plane axes x̂, ŷ, n
    # onto world x, z, −y. The camera then sees the plane face-on, x̂ to the right and ŷ up.
    distance = half / np.tan(np.radians(_CAMERA_FOV_DEG) / 2)
    target = plane.to_world(center_plane) + pillar_mid * plane.normal
    scene_rotation = _VIEW_AXES @ plane.rotation.T
    root.set_transform(_homogeneous(scene_rotation, -scene_rotation @ target))
    visualizer["/Cameras/default"].set_transform(np.eye(4))
    # the camera's position is given in /Cameras/default/rotated, turned +90° about x: its
    # (0, 0, d) is the world point (0, −d, 0)
    camera = visualizer["/Cameras/default/rotated/<object>"]
    camera.set_property("position", [0.0, 0.0, float(distance)])
    camera.set_property("fov", _CAMERA_FOV_DEG)
    visualizer["/Background"].set_property("top_color", _BACKGROUND_TOP)
    visualizer["/Background"].set_property("bottom_color", _BACKGROUND_BOTTOM)
    visualizer["/Grid"].set_property("visible", False)  # the world floor means nothing here
    visualizer["/Axes"].set_property("visible", False)

    # ------------------------------------------------------------------------------ animation
    hold = hold_s * fps  # in frames
    animation = Animation(default_framerate=fps)
    for path, poses in tracks.items():
        keys = [(0.0, poses[0])] if hold > 0 else []
        keys += [(hold + float(f), pose) for f, pose in zip(frames, poses)]
        if hold > 0:
            keys.append((2 * hold + float(frames[-1]), poses[-1]))
        for key, pose in keys:
            with animation.at_frame(visualizer, key)[path] as node:
                node.set_transform(pose)  # position and quaternion tracks
        scale = [float(s) for s in scales[path]]
        for key in (keys[0][0], keys[-1][0]):
            animation.at_frame(visualizer, key)[path].set_property("scale", "vector3", scale)
    end_frame = 2 * hold + float(frames[-1])
    if end_frame > 0:
        visualizer.set_animation(animation, play=play, repetitions=float("inf") if loop else 1)
    return ReplayScene(
        animation=animation,
        duration_s=end_frame / fps,
        motion_duration_s=duration,
        fps=float(fps),
        num_frames=len(frames),
        hold_s=float(hold_s),
        node_paths=[visualizer[p].path.lower() for p in tracks],
        skeleton=skeleton,
        camera_target=target,
        camera_distance_m=float(distance),
        view_center_plane=center_plane,
    )


# -------------------------------------------------------------------------- the static page
class SceneRecorder:
    """A stand-in for meshcat's viewer window that keeps the scene in memory, without a server.

    ``meshcat.Visualizer(window=SceneRecorder())`` accepts every scene command and stores it as
    meshcat's server does (one object, its properties and a transform per node; the latest
    animation), except that setting a property again replaces its earlier value.
    :meth:`get_scene` — what ``Visualizer.static_html()`` calls — returns a self-contained HTML
    page that replays those commands in order, the animation last, with the page's controls.
    """

    def __init__(self, title: str = "MeshCat", caption: str = "", config: dict | None = None) -> None:
        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.title = title
        self.caption = caption
        # what the page's controls need (see _page_config); by default a still scene
        self.config = config or {"hold_s": 0.0, "motion_s": 0.0, "speed": 1.0, "min_speed": MIN_SPEED,
                                 "max_speed": MAX_SPEED, "speed_note": "", "panels": []}
        self.web_url = ""
        self.zmq_url = ""

    def send(self, command) -> None:
        """Store one meshcat command (anything with a ``lower()`` giving its message)."""
        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in str(data.get("path", "")).split("/") if p]
        if kind == "set_object":
            node = find_node(self.tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_property":  # a newer value of a property replaces the older one
            node = find_node(self.tree, path)
            node.properties = [
                p for p in node.properties if umsgpack.unpackb(p)["property"] != data["property"]
            ]
            node.properties.append(packed)
        elif kind == "set_animation":
            self.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
                self.animation = None
        else:
            raise ValueError(f"a static page cannot hold the meshcat command '{kind}'")

    def commands(self) -> list[bytes]:
        """The stored msgpack messages in the order the page applies them."""
        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self) -> str:
        """The self-contained HTML page of the stored scene."""
        return _static_page(self.commands(), self.title, self.caption, self.config)

    def open(self) -> "SceneRecorder":  # meshcat.Visualizer.open() calls this
        raise ReplayError("a recorded scene has no server to open; write it with write_replay_html")

    def close(self) -> None:
        """Nothing to close (there is no server)."""


_VIEWER_JS = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"

# The page around the viewer: on-page controls (play / pause, time slider and readout, speed),
# the caption, and a panel of each motion's numbers. {viewer} is the viewer's script: inline
# with the scene commands for a page on disk, loaded from the server and connected live else.
_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; font: 13px sans-serif; color: #222; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#replay-caption {{ position: absolute; left: 10px; bottom: 44px; color: #333; pointer-events: none; }}
#replay-controls {{ position: absolute; left: 0; right: 0; bottom: 0; display: flex; gap: 10px;
  align-items: center; padding: 6px 10px; background: rgba(255, 255, 255, 0.88);
  border-top: 1px solid #bbb; }}
#replay-controls button {{ width: 64px; }}
#replay-controls input {{ accent-color: #666; }}  /* grey: no colour of the scene's */
#replay-slider {{ flex: 1; }}
#replay-time {{ font-variant-numeric: tabular-nums; white-space: nowrap; }}
#replay-speed {{ width: 110px; }}
#replay-speed-note {{ color: #555; white-space: nowrap; }}
#replay-panel {{ position: absolute; left: 10px; top: 10px; max-width: 46vw; padding: 4px 8px;
  background: rgba(255, 255, 255, 0.75); border: 1px solid #bbb; border-radius: 4px;
  font: 11px monospace; white-space: pre; }}
#replay-panel summary {{ font: 12px sans-serif; cursor: pointer; }}
#replay-panel .replay-label {{ font: bold 12px sans-serif; }}
#replay-panel .replay-swatch {{ display: inline-block; width: 12px; height: 12px;
  margin-right: 5px; vertical-align: -1px; border: 1px solid #444; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="replay-caption">{caption}</div>
<details id="replay-panel" open><summary>numbers</summary></details>
<div id="replay-controls">
<button id="replay-play" type="button">Pause</button>
<input id="replay-slider" type="range" min="0" value="0" aria-label="time (s)">
<span id="replay-time"></span>
<label for="replay-speed">speed</label>
<input id="replay-speed" type="range" aria-label="speed (× real time)">
<span id="replay-speed-value"></span>
<span id="replay-speed-note"></span>
</div>
<script type="application/json" id="replay-config">{config}</script>
{viewer}
<script>
{controls}
</script>
</body>
</html>
"""

_STATIC_VIEWER = """<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  // meshcat scene commands (msgpack, base64), applied in order; the animation comes last
  var commands = [
{commands}
  ];
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) {{ bytes[j] = text.charCodeAt(j); }}
    viewer.handle_command_bytearray(bytes);
  }}
}})();
</script>"""

_LIVE_VIEWER = """<script src="main.min.js"></script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
viewer.connect();
</script>"""

# Drives meshcat's animator (viewer.animator: play(), pause(), seek(s), mixer.timeScale). The
# animation rests hold_s on the first pose, so the motion's time is the animator's minus hold_s.
_CONTROLS_JS = r"""
(function () {
  var config = JSON.parse(document.getElementById("replay-config").textContent);
  function $(id) { return document.getElementById(id); }
  var button = $("replay-play"), slider = $("replay-slider"), readout = $("replay-time");
  var speed = $("replay-speed"), speedValue = $("replay-speed-value");
  slider.max = config.motion_s;
  slider.step = "any";
  speed.min = config.min_speed;
  speed.max = config.max_speed;
  speed.step = 0.1;
  speed.value = config.speed;
  $("replay-speed-note").textContent = config.speed_note;
  var panel = $("replay-panel");
  var numbers = config.panels.some(function (p) { return p.lines.length > 0; });
  if (!numbers && config.panels.length < 2) { panel.style.display = "none"; }
  config.panels.forEach(function (p, i) {
    var head = document.createElement("div");
    head.className = "replay-label";
    if (p.colour) {
      var swatch = document.createElement("span");
      swatch.className = "replay-swatch";
      swatch.style.background = p.colour;
      head.appendChild(swatch);
    }
    head.appendChild(document.createTextNode(p.label));
    if (i > 0) { head.style.marginTop = "6px"; }
    panel.appendChild(head);
    panel.appendChild(document.createTextNode(p.lines.join("\n")));
  });
  var mixer = null, dragging = false;
  function animator() {
    var a = window.viewer && viewer.animator;
    return a && a.actions.length ? a : null;
  }
  function motionTime(a) {
    var t = a.actions.reduce(function (m, x) { return Math.max(m, x.time); }, 0) - config.hold_s;
    return Math.min(Math.max(t, 0), config.motion_s);
  }
  function show() {
    speedValue.textContent = Number(speed.value).toFixed(1) + "\u00d7";
    var a = animator();
    if (!a) { return; }
    if (a.mixer !== mixer) { mixer = a.mixer; mixer.timeScale = Number(speed.value); }
    var t = motionTime(a);
    if (!dragging) { slider.value = t; }
    readout.textContent = "t = " + t.toFixed(3) + " s / " + config.motion_s.toFixed(3) + " s";
    button.textContent = a.playing ? "Pause" : "Play";
  }
  function tick() { show(); requestAnimationFrame(tick); }
  button.addEventListener("click", function () {
    var a = animator();
    if (!a) { return; }
    if (a.playing) { a.pause(); } else { a.play(); }
    show();
  });
  slider.addEventListener("pointerdown", function () { dragging = true; });
  slider.addEventListener("pointerup", function () { dragging = false; });
  slider.addEventListener("input", function () {
    var a = animator();
    if (!a) { return; }
    if (a.playing) { a.pause(); }
    a.seek(Number(slider.value) + config.hold_s);
    show();
  });
  speed.addEventListener("input", function () {
    if (mixer) { mixer.timeScale = Number(speed.value); }
    show();
  });
  show();
  requestAnimationFrame(tick);
})();
"""


def _hex(rgb: Sequence[float]) -> str:
    return f"#{_rgb_int(rgb):06x}"


def _page_config(motions: Sequence[Motion], scene: ReplayScene) -> dict:
    """What the page's controls and panel need: times, speeds and each motion's numbers."""
    speed = default_speed(scene.motion_duration_s)
    if speed < 1.0:
        note = (f"default {speed:.1f}\u00d7, slowed so that the {scene.motion_duration_s:.2f} s motion "
                f"lasts {scene.motion_duration_s / speed:.1f} s")
    else:
        note = "default 1.0\u00d7 (real time)"
    compare = len(motions) > 1
    panels = [
        {"label": m.label or _robot_name(m.arm), "lines": list(m.panel),
         "colour": _hex(MOTION_RGB[i % len(MOTION_RGB)]) if compare else None}
        for i, m in enumerate(motions)
    ]
    return {"hold_s": scene.hold_s, "motion_s": scene.motion_duration_s, "speed": speed,
            "min_speed": MIN_SPEED, "max_speed": MAX_SPEED, "speed_note": note, "panels": panels}


def _controls_page(title: str, caption: str, config: dict, viewer: str) -> str:
    text = json.dumps(config).replace("</", "<\\/")  # never ends the script element early
    return _PAGE.format(title=html.escape(title), caption=html.escape(caption), config=text,
                        viewer=viewer, controls=_CONTROLS_JS)


def _static_page(commands: list[bytes], title: str, caption: str, config: dict) -> str:
    viewer_js = _VIEWER_JS.read_text(encoding="utf-8")
    if "</script" in viewer_js.lower():  # would end the inline script early
        raise ReplayError("the meshcat viewer script cannot be embedded inline")
    encoded = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in commands)
    viewer = _STATIC_VIEWER.format(viewer_js=viewer_js, commands=encoded)
    return _controls_page(title, caption, config, viewer)


def _robot_name(arm: PlanarArm) -> str:
    return arm.model.name or arm.urdf_path.stem


def _describe(motions: Sequence[Motion], scene: ReplayScene) -> tuple[str, str]:
    names = ", ".join(dict.fromkeys(_robot_name(m.arm) for m in motions))
    if len(motions) == 1:
        what = f"{names}: {scene.motion_duration_s:.2f} s motion"
    else:
        what = f"{len(motions)} motions of {names} on one time axis, the longest {scene.motion_duration_s:.2f} s"
    return f"abc-traj replay: {names}", f"{what} (loops; drag to orbit)"


def _one_motion(arm, times_s, q, label: str, panel: Sequence[str], scene_options: dict) -> tuple[Motion, dict]:
    """A :class:`Motion` from :func:`build_scene`'s arguments, and the animation options left over."""
    drawn = ("obstacles", "start", "goal", "tip_path")
    scene = {k: v for k, v in scene_options.items() if k in drawn}
    options = {k: v for k, v in scene_options.items() if k not in drawn}
    return Motion(arm, times_s, q, label=label, panel=tuple(panel), **scene), options


def motions_html(motions: Sequence[Motion], **options) -> str:
    """The self-contained replay page of one or several motions as a string.

    ``options`` are those of :func:`build_motions_scene`. The page embeds the meshcat viewer's
    JavaScript and all scene commands, needs neither a server nor a network connection, and
    carries its own controls: play / pause, a time slider with the motion's time, the speed.
    """
    recorder = SceneRecorder()
    scene = build_motions_scene(meshcat.Visualizer(window=recorder), motions, **options)
    recorder.title, recorder.caption = _describe(motions, scene)
    recorder.config = _page_config(motions, scene)
    return recorder.get_scene()


def replay_html(
    arm: PlanarArm,
    times_s: ArrayLike,
    q: ArrayLike,
    *,
    label: str = "",
    panel: Sequence[str] = (),
    **scene_options,
) -> str:
    """The self-contained replay page of one motion as a string (see :func:`motions_html`).

    Parameters
    ----------
    arm, times_s, q, **scene_options
        As for :func:`build_scene` (``times_s`` (N,) in s, ``q`` (N, n) in rad).
    label, panel
        The motion's name and the lines of numbers shown in the page's panel.
    """
    motion, options = _one_motion(arm, times_s, q, label, panel, scene_options)
    return motions_html([motion], **options)


def _write_atomically(target: Path, page: str) -> Path:
    """Write ``page`` to a temporary file next to ``target`` and rename it over ``target``."""
    target.parent.mkdir(parents=True, exist_ok=True)
    temp = target.with_name(f".{target.name}.{uuid.uuid4().hex}.tmp")
    try:
        fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(page)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            temp.unlink()
        raise
    return target


def write_replay_html(
    path: str | os.PathLike,
    arm: PlanarArm,
    times_s: ArrayLike,
    q: ArrayLike,
    **scene_options,
) -> Path:
    """Write the self-contained replay page (see :func:`replay_html`) to ``path``.

    The page is written to a temporary file next to ``path`` and renamed over it, so an error
    never leaves a half-written page behind. Missing parent folders are created.

    Parameters
    ----------
    path : str or path-like
        Where to write the page (e.g. ``out/replay.html``).
    arm, times_s, q, **scene_options
        As for :func:`replay_html` (``times_s`` (N,) in s, ``q`` (N, n) in rad).

    Returns
    -------
    Path
        ``path``.
    """
    return _write_atomically(Path(path), replay_html(arm, times_s, q, **scene_options))


def write_motions_html(path: str | os.PathLike, motions: Sequence[Motion], **options) -> Path:
    """Write the self-contained page of several motions (see :func:`motions_html`) to ``path``,
    as :func:`write_replay_html` does."""
    return _write_atomically(Path(path), motions_html(motions, **options))


# ----------------------------------------------------------------------------- live server
# Runs in the server subprocess: meshcat's own server (zmq ↔ websocket bridge and static file
# server), with both sockets on 127.0.0.1 only and on ports the system picks (port 0, zmq's
# "*"): meshcat would try 6000/7000 upwards, which races with any other program taking the
# port, and its tornado app.listen(port) would listen on every interface. Its start page is
# the replay page with our controls once the client has written PAGE_FILE, meshcat's own before.
_SERVER_SCRIPT = """
import os
import sys
import tornado.web
import zmq
from meshcat.servers.zmqserver import (
    VIEWER_HTML, VIEWER_ROOT, StaticFileHandlerNoCache, WebSocketHandler, ZMQWebSocketBridge,
)
from tornado.httpserver import HTTPServer
from tornado.netutil import bind_sockets

HOST, PAGE_FILE = sys.argv[1], sys.argv[2]

class StartPage(tornado.web.RequestHandler):
    def get(self):
        page = PAGE_FILE if os.path.exists(PAGE_FILE) else os.path.join(VIEWER_ROOT, VIEWER_HTML)
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
        with open(page, "rb") as handle:
            self.write(handle.read())

class LoopbackBridge(ZMQWebSocketBridge):
    def make_app(self):
        app = tornado.web.Application([
            (r"/static/(?:" + VIEWER_HTML.replace(".", "[.]") + ")?", StartPage),
            (r"/static/(.*)", StaticFileHandlerNoCache, {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}),
            (r"/", WebSocketHandler, {"bridge": self}),
        ])
        def listen_on_a_free_loopback_port(port, **kwargs):
            sockets = bind_sockets(0, address=HOST)
            server = HTTPServer(app, **kwargs)
            server.add_sockets(sockets)
            self.bound_port = sockets[0].getsockname()[1]
            return server
        app.listen = listen_on_a_free_loopback_port
        return app

    def setup_zmq(self, url):
        socket, stream, _ = super().setup_zmq(url)
        return socket, stream, socket.getsockopt_string(zmq.LAST_ENDPOINT)

bridge = LoopbackBridge(zmq_url="tcp://" + HOST + ":*", host=HOST, port=0)
bridge.fileserver_port = bridge.bound_port
bridge.web_url = "http://%s:%d/static/" % (HOST, bridge.bound_port)
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


class _LoopbackWindow(ViewerWindow):
    """meshcat's viewer window connected to a server we started (one zmq socket, with timeouts)."""

    def __init__(self, zmq_url: str, web_url: str, timeout_s: float) -> None:  # noqa: D107
        self.server_proc = None
        self.zmq_url = zmq_url
        self.web_url = web_url
        self._timeout_ms = int(timeout_s * 1000)
        self.connect_zmq()

    def connect_zmq(self) -> None:
        self.zmq_socket = self.context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, self._timeout_ms)
        self.zmq_socket.setsockopt(zmq.SNDTIMEO, self._timeout_ms)
        self.zmq_socket.connect(self.zmq_url)

    def close(self) -> None:
        self.zmq_socket.close(linger=0)


def _start_server(timeout_s: float, page_file: Path) -> tuple[subprocess.Popen, str, str, IO[bytes]]:
    """Start the loopback meshcat server; return (process, zmq_url, web_url, stderr file).

    The server's start page is ``page_file`` once it exists (meshcat's own page before).
    """
    env = dict(os.environ)
    meshcat_parent = str(Path(meshcat.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (meshcat_parent, env.get("PYTHONPATH")) if p)
    stderr = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER_SCRIPT, LOCALHOST, str(page_file)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=stderr,
        env=env,
        start_new_session=True,  # Ctrl-C in a terminal reaches us, and we stop the server
    )
    lines: queue.Queue[str | None] = queue.Queue()

    def pump() -> None:  # keeps reading so the server never blocks on a full pipe
        for raw in proc.stdout:
            lines.put(raw.decode("utf-8", "replace").strip())
        lines.put(None)

    threading.Thread(target=pump, name="meshcat-server-stdout", daemon=True).start()
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout_s
    try:
        while len(urls) < 2:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise ReplayError(f"the meshcat server did not start within {timeout_s:g} s")
            try:
                line = lines.get(timeout=remaining)
            except queue.Empty:
                continue
            if line is None:
                proc.wait()
                stderr.seek(0)
                tail = stderr.read().decode("utf-8", "replace").strip().splitlines()[-1:]
                why = f": {tail[0]}" if tail else ""
                raise ReplayError(f"the meshcat server exited with code {proc.returncode}{why}")
            for key in ("zmq_url", "web_url"):
                if line.startswith(key + "="):
                    urls[key] = line[len(key) + 1 :]
    except BaseException:
        _stop_process(proc)
        stderr.close()
        raise
    return proc, urls["zmq_url"], urls["web_url"], stderr


def _stop_process(proc: subprocess.Popen, timeout_s: float = 5.0) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    if proc.stdout is not None:
        proc.stdout.close()


class ReplayServer:
    """A meshcat server on 127.0.0.1 showing a replay; stop it with :meth:`close` or ``with``.

    Attributes
    ----------
    url : str
        The page to open, ``http://127.0.0.1:<port>/static/``.
    zmq_url : str
        Where the server takes scene commands, ``tcp://127.0.0.1:<port>``.
    visualizer : meshcat.Visualizer
        Connected to the server; send more commands through it while the server runs.
    process : subprocess.Popen
        The server process.
    scene : ReplayScene or None
        What :func:`serve_replay` drew.
    """

    def __init__(self, *, startup_timeout_s: float = 20.0, command_timeout_s: float = 30.0) -> None:
        self._page_dir = Path(tempfile.mkdtemp(prefix="abc-traj-replay-"))
        try:
            self.process, self.zmq_url, self.url, self._stderr = _start_server(
                startup_timeout_s, self._page_dir / "index.html"
            )
        except BaseException:
            shutil.rmtree(self._page_dir, ignore_errors=True)
            raise
        self._closed = False
        atexit.register(self.close)
        try:
            self._window = _LoopbackWindow(self.zmq_url, self.url, command_timeout_s)
        except BaseException:
            self.close()
            raise
        self.visualizer = meshcat.Visualizer(window=self._window)
        self.scene: ReplayScene | None = None

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    def show(self, motions: Sequence[Motion], **options) -> ReplayScene:
        """Draw ``motions`` (see :func:`build_motions_scene`) and make the start page the replay
        page with its controls and panel, connected to this server."""
        scene = build_motions_scene(self.visualizer, motions, **options)
        title, caption = _describe(motions, scene)
        page = _controls_page(title, caption, _page_config(motions, scene), _LIVE_VIEWER)
        _write_atomically(self._page_dir / "index.html", page)
        self.scene = scene
        return scene

    def open(self) -> None:
        """Open the replay in the default web browser."""
        webbrowser.open(self.url, new=2)

    def close(self) -> None:
        """Disconnect and stop the server process (waits until it has exited). Idempotent."""
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        window = getattr(self, "_window", None)
        if window is not None:
            with contextlib.suppress(Exception):
                window.close()
        _stop_process(self.process)
        self._stderr.close()
        shutil.rmtree(self._page_dir, ignore_errors=True)

    def __enter__(self) -> "ReplayServer":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "serving"
        return f"<ReplayServer {state} at {self.url}>"


def serve_motions(
    motions: Sequence[Motion],
    *,
    open_browser: bool = False,
    startup_timeout_s: float = 20.0,
    **options,
) -> ReplayServer:
    """Serve the replay of one or several motions live from a meshcat server on 127.0.0.1 only.

    Parameters
    ----------
    motions, **options
        As for :func:`build_motions_scene`.
    open_browser : bool
        Also open the page in the default web browser.
    startup_timeout_s : float
        How long (s) to wait for the server to start.

    Returns
    -------
    ReplayServer
        Its ``url`` is the page (``http://127.0.0.1:<port>/static/``), with the same controls as
        the page on disk; the animation starts when a browser opens it. Call ``close()`` (or use
        it in a ``with`` block) to stop the server.
    """
    motions = [_checked_motion(m) for m in motions]  # fail before starting a process
    server = ReplayServer(startup_timeout_s=startup_timeout_s)
    try:
        server.show(motions, **options)
    except BaseException:
        server.close()
        raise
    if open_browser:
        server.open()
    return server


def serve_replay(
    arm: PlanarArm,
    times_s: ArrayLike,
    q: ArrayLike,
    *,
    open_browser: bool = False,
    startup_timeout_s: float = 20.0,
    label: str = "",
    panel: Sequence[str] = (),
    **scene_options,
) -> ReplayServer:
    """Serve the replay of one motion live (see :func:`serve_motions`).

    ``arm``, ``times_s`` (N,) in s, ``q`` (N, n) in rad and ``scene_options`` are as for
    :func:`build_scene`; ``label`` and ``panel`` as for :func:`replay_html`.
    """
    motion, options = _one_motion(arm, times_s, q, label, panel, scene_options)
    return serve_motions([motion], open_browser=open_browser, startup_timeout_s=startup_timeout_s, **options)


def wait_until_interrupted(server: ReplayServer, *, stream: IO[str] | None = None, poll_s: float = 0.2) -> None:
    """Print the server's URL and wait for Ctrl-C (or the server's end); then close it."""
    out = sys.stdout if stream is None else stream
    try:
        print(f"Replay served at {server.url} (press Ctrl-C to stop)", file=out, flush=True)
        while server.process.poll() is None:
            time.sleep(poll_s)
        print("The replay server stopped.", file=out, flush=True)
    except KeyboardInterrupt:
        print("\nStopping the replay server.", file=out, flush=True)
    finally:
        server.close()


def serve_until_interrupted(
    arm: PlanarArm,
    times_s: ArrayLike,
    q: ArrayLike,
    *,
    open_browser: bool = False,
    stream: IO[str] | None = None,
    poll_s: float = 0.2,
    **scene_options,
) -> ReplayServer:
    """Serve the replay (see :func:`serve_replay`), print its URL and wait for Ctrl-C.

    Returns once interrupted (KeyboardInterrupt) or when the server process ends by itself; the
    server is closed either way.

    Parameters
    ----------
    arm, times_s, q, **scene_options
        As for :func:`serve_replay` (``times_s`` (N,) in s, ``q`` (N, n) in rad).
    open_browser : bool
        Also open the page in the default web browser.
    stream : text file, optional
        Where to print (default ``sys.stdout``).
    poll_s : float
        How often (s) to check that the server is still running.

    Returns
    -------
    ReplayServer
        The closed server (its ``process`` has exited).
    """
    server = serve_replay(arm, times_s, q, open_browser=open_browser, **scene_options)
    wait_until_interrupted(server, stream=stream, poll_s=poll_s)
    return server

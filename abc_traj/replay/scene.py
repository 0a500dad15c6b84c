"""The replay's meshcat scene: one or several planned motions, drawn and animated.

A motion is a sampled joint trajectory ``q`` (N, n) in rad at times ``times_s`` (N,) in s. It
becomes a meshcat scene: the arm (see :mod:`abc_traj.replay.arm`), the obstacles as
pillars along the plane normal, start and goal markers, the tip path as a line, and a looping
animation made with :class:`meshcat.animation.Animation`. The camera looks at the motion plane
face-on, with the plane's x axis to the right and its y axis up.

Several motions (:class:`Motion`, e.g. saved results of different optimisers, seeds or scenes)
can play together on one time axis, each arm in its own colour (:func:`build_motions_scene`).

All points given by the user (obstacle centres, start, goal, tip path) are plane coordinates in
m (see :mod:`abc_traj.model.robot`); the scene itself is in world coordinates.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import meshcat
import meshcat.geometry as mg
import numpy as np
from meshcat.animation import Animation
from numpy.typing import ArrayLike

from ..model.robot import PlanarArm
from ..motion.collision import urdf_link_radii_m
from ..motion.obstacles import Obstacle, obstacles_from
from .alerts import COLLISION, NEAR, OVER_LIMIT, LinkStates
from .arm import _draw_arm, _homogeneous, _link_poses, _rgb_int, skeleton_radius_m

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
    panel_corner : str
        The corner of the view (``"top-left"``, ``"top-right"``, ``"bottom-right"`` or
        ``"bottom-left"``) where the fewest of the scene's points lie: the page puts its numbers
        panel there, so that it hides as little of the motion as it can.
    alert_paths : list of list of str
        For each motion, the meshcat paths of the hidden cylinders over its links that the page
        shows in the colour of the link's state (:mod:`abc_traj.replay.alerts`); empty for a
        motion without states or where every link is OK throughout.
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
    panel_corner: str = "top-left"
    alert_paths: list[list[str]] = field(default_factory=list)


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
    alerts: LinkStates | None = None  # each link's state at each of times_s, coloured on the page
    margin_m: float = 0.0  # the safety margin (m) kept from the obstacles, drawn round each


def _checked_motion(motion: Motion) -> Motion:
    """The motion with its arrays checked and its plane points as (M, 2) / (2,) arrays."""
    times, angles = _check_motion(motion.arm, motion.times_s, motion.q)
    start = None if motion.start is None else _plane_points(motion.start, "start").reshape(2)
    goal = None if motion.goal is None else _plane_points(motion.goal, "goal").reshape(2)
    tip = motion.arm.tip_position(angles) if motion.tip_path is None else _plane_points(motion.tip_path, "tip_path")
    alerts = motion.alerts
    if alerts is not None and alerts.states.shape != angles.shape:
        raise ReplayError(f"the motion's link states have shape {alerts.states.shape}, not its angles' {angles.shape}")
    if not (np.isfinite(motion.margin_m) and motion.margin_m >= 0):
        raise ReplayError(f"the safety margin must be a non-negative number of m, got {motion.margin_m!r}")
    return Motion(motion.arm, times, angles, motion.label, obstacles_from(motion.obstacles), start, goal, tip,
                  tuple(motion.panel), alerts, float(motion.margin_m))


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
    obstacles: Iterable[Obstacle | Sequence[float]] = (),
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
    obstacles : iterable of Obstacle or (cx, cy, r)
        Obstacles of any shape in plane coordinates (m), or (cx, cy, r) circles, drawn as
        translucent pillars along the plane normal.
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
    alert_paths: list[list[str]] = []
    for i, motion in enumerate(motions):
        q_frames = _angles_at(motion.times_s, motion.q, frames / fps)
        node = f"{ROOT}/motion{i}" if compare else ROOT
        drawn = _draw_arm(visualizer, motion.arm, q_frames, node, MOTION_RGB[i % len(MOTION_RGB)] if compare else None)
        tracks.update(drawn.tracks)
        alert_paths.append(_draw_alerts(visualizer, motion, q_frames, i, tracks, scales))
        scales.update(drawn.scales)
        extent_points += drawn.extent_points + [motion.tip_path]
        normal_offsets += drawn.normal_offsets
        skeleton = skeleton and drawn.skeleton

    # ------------------------------------------------------------------------ static scenery
    obstacles = list(dict.fromkeys(o for m in motions for o in m.obstacles))  # shared by several scenes: drawn once
    markers: dict[tuple, np.ndarray] = {}
    owners: dict[object, list[int]] = {}  # which motions each obstacle and marker belongs to
    for i, motion in enumerate(motions):
        for obstacle in dict.fromkeys(motion.obstacles):
            owners.setdefault(obstacle, []).append(i)
        for name, point in (("start", motion.start), ("goal", motion.goal)):
            if point is not None:
                key = (name, tuple(np.round(point, 9)))
                markers.setdefault(key, point)
                owners.setdefault(key, []).append(i)

    def own_colour(thing: object, shared: tuple[float, ...]) -> tuple[float, ...]:
        """Its own colour where every motion shares it, else that of the first motion it belongs to."""
        mine = owners[thing]
        return shared if not compare or len(mine) == len(motions) else MOTION_RGB[mine[0] % len(MOTION_RGB)]
    extent_points += list(markers.values())
    extent_points += [o.extent() for o in obstacles]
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
        rgb = own_colour((name, _), _START_RGB if name == "start" else _GOAL_RGB)
        node.set_object(mg.Sphere(marker_radius), mg.MeshPhongMaterial(color=_rgb_int(rgb)))
        node.set_transform(_homogeneous(np.eye(3), plane.to_world(point)))

    pad = 0.01
    pillar_height = max(0.02, n_hi - n_lo + 2 * pad)
    pillar_mid = 0.5 * (n_lo + n_hi)
    # each obstacle is a pillar along the plane normal, posed in plane coordinates by its shape
    pillar_frame = _homogeneous(plane.rotation, plane.origin + pillar_mid * plane.normal)
    for i, obstacle in enumerate(obstacles):
        node = visualizer[f"{ROOT}/obstacles/{i}"]
        # a plan's own obstacle in its colour, muted by the obstacles' grey so that it reads as no arm
        tint = np.add(own_colour(obstacle, _OBSTACLE_RGBA[:3]), _OBSTACLE_RGBA[:3]) / 2
        material = mg.MeshPhongMaterial(color=_rgb_int(tint), opacity=_OBSTACLE_RGBA[3])
        geometry, pose = obstacle.meshcat_geometry(pillar_height)
        node.set_object(geometry, material)
        node.set_transform(pillar_frame @ pose)
        margin = max(motions[k].margin_m for k in owners[obstacle])
        if margin > 0:  # the margin's outline on the pillar's face towards the camera
            ring = obstacle.outline(margin, arc_points=96)
            ring = np.vstack([ring, ring[:1]])  # closed
            points = plane.to_world(ring) + (n_hi + pad) * plane.normal
            visualizer[f"{ROOT}/margins/{i}"].set_object(mg.Line(mg.PointsGeometry(points.T.astype(np.float32)),
                                                                 mg.LineBasicMaterial(color=_rgb_int(tint))))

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
        keys += [(hold + float(f), pose) for f, pose in zip(frames, poses, strict=True)]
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
        panel_corner=emptiest_corner((pts - center_plane) / half),
        alert_paths=alert_paths,
    )


# none of them a colour of MOTION_RGB, the arms' colours on a comparison page
ALERT_RGB = {NEAR: (1.0, 0.90, 0.0), OVER_LIMIT: (0.50, 0.0, 1.0), COLLISION: (1.0, 0.0, 0.0)}


def _draw_alerts(visualizer: meshcat.Visualizer, motion: Motion, q_frames: np.ndarray, i: int,
                 tracks: dict[str, np.ndarray], scales: dict[str, np.ndarray]) -> list[str]:
    """Hidden translucent cylinders over each link of ``motion`` (the i-th), animated with it
    (added to ``tracks`` and ``scales``), for the page to show in the colour of the link's state; their paths
    (one per link, '' for a link of zero length), or none where no link is ever out of order."""
    if motion.alerts is None or motion.alerts.worst_index is None:
        return []
    arm = motion.arm
    radius = max(2.0 * skeleton_radius_m(arm), 1.2 * float(np.max(urdf_link_radii_m(arm), initial=0.0)))
    paths = [""] * arm.n
    for k, length, poses in _link_poses(arm, arm.chain_points(q_frames)):
        path = f"{ROOT}/alerts/{i}/link{k + 1}"
        material = mg.MeshPhongMaterial(color=_rgb_int(ALERT_RGB[COLLISION]), opacity=0.55, transparent=True)
        visualizer[path].set_object(mg.Cylinder(length, radius), material)
        visualizer[path].set_property("visible", False)
        visualizer[path].set_transform(poses[0])
        tracks[path], scales[path] = poses, np.ones(3)
        paths[k] = visualizer[path].path.lower()
    return paths


# (sign of the view's x, sign of its y) of each corner, in the order a tie is broken
_CORNERS = {"top-left": (-1, 1), "top-right": (1, 1), "bottom-right": (1, -1), "bottom-left": (-1, -1)}


def emptiest_corner(view_points: np.ndarray) -> str:
    """The corner of the view whose outer quarter (beyond half the half-width from both axes)
    holds the fewest of ``view_points`` ((P, 2), in units of the view's half-width from its
    centre, y up); ties go to the first of top-left, top-right, bottom-right, bottom-left."""
    counts = {name: int(np.count_nonzero((sx * view_points[:, 0] > 0.5) & (sy * view_points[:, 1] > 0.5)))
              for name, (sx, sy) in _CORNERS.items()}
    return min(counts, key=counts.__getitem__)


def _one_motion(arm, times_s, q, label: str, panel: Sequence[str], scene_options: dict) -> tuple[Motion, dict]:
    """A :class:`Motion` from :func:`build_scene`'s arguments, and the animation options left over."""
    drawn = ("obstacles", "start", "goal", "tip_path", "alerts", "margin_m")
    scene = {k: v for k, v in scene_options.items() if k in drawn}
    options = {k: v for k, v in scene_options.items() if k not in drawn}
    return Motion(arm, times_s, q, label=label, panel=tuple(panel), **scene), options


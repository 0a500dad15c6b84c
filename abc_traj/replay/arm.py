"""Drawing one arm into a meshcat viewer, and the small pose and colour functions of the replay's scene.

An arm is drawn from its URDF's *visual* geometry (loaded by Pinocchio and converted to meshcat
objects by :class:`pinocchio.visualize.MeshcatVisualizer`) or, without visuals or in a colour of
its own, as one cylinder per link; :func:`_draw_arm` also returns every node's pose at each key
frame, which :mod:`abc_traj.replay.scene` turns into the animation.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from ..model.robot import PlanarArm, package_dirs

_SKELETON_RGB = ((0.90, 0.45, 0.10), (0.15, 0.45, 0.85), (0.30, 0.65, 0.35), (0.60, 0.35, 0.70))


def _rgb_int(rgb: Sequence[float]) -> int:
    """0xRRGGBB from three floats in [0, 1]."""
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


def _load_visual_model(arm: PlanarArm) -> pin.GeometryModel | None:
    """The URDF's visual geometry, or None (with a warning) when it cannot be loaded."""
    try:
        return pin.buildGeomFromUrdf(
            arm.model,
            str(arm.urdf_path),
            pin.GeometryType.VISUAL,
            package_dirs=package_dirs(arm.urdf_path),
        )
    except Exception as exc:  # missing mesh, unreadable file ...
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        warnings.warn(
            f"cannot load the visual geometry of '{arm.urdf_path}' ({first}); "
            "the replay draws the links as plain cylinders",
            stacklevel=3,
        )
        return None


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


@dataclass
class _ArmTracks:
    """The animated nodes of one arm: poses per frame, scales, and the extent they cover."""

    tracks: dict[str, np.ndarray]  # path → (F, 4, 4) rigid poses
    scales: dict[str, np.ndarray]  # path → (3,) intrinsic scale
    extent_points: list[np.ndarray]  # plane points (m) the camera must see
    normal_offsets: list[np.ndarray]  # offsets (m) of the geometry along the plane normal
    skeleton: bool


def skeleton_radius_m(arm: PlanarArm) -> float:
    """The radius (m) of the cylinders that draw an arm without visual geometry."""
    return max(0.01, 0.02 * float(np.max(arm.link_lengths_m)))


def _link_poses(arm: PlanarArm, chain: np.ndarray) -> list[tuple[int, float, np.ndarray]]:
    """For each link of non-zero length: its index, its length (m) and the poses (F, 4, 4) of a
    cylinder along it (meshcat's cylinders lie along y) at the chain points (F, n + 1, 2)."""
    plane, out = arm.plane, []
    for k in range(arm.n):
        length = float(arm.link_lengths_m[k])
        if length <= 0:
            continue
        a, b = plane.to_world(chain[:, k]), plane.to_world(chain[:, k + 1])
        directions, middles = (b - a) / length, (a + b) / 2
        out.append((k, length, np.array(
            [_homogeneous(_rotation_y_to(d, plane.normal), m) for d, m in zip(directions, middles, strict=True)])))
    return out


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
    # the joints and points along the links: the framing needs the joints, the panel's corner the links too
    along = chain[:, :-1, None] + np.array([0.25, 0.5, 0.75])[:, None] * np.diff(chain, axis=1)[:, :, None]
    out = _ArmTracks({}, {}, [chain.reshape(-1, 2), along.reshape(-1, 2)], [np.zeros(1)], skeleton)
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
    radius = skeleton_radius_m(arm)
    for k, length, poses in _link_poses(arm, chain):
        path = f"{node}/robot/skeleton/link{k + 1}"
        rgb = colour if colour is not None else _SKELETON_RGB[k % len(_SKELETON_RGB)]
        material = mg.MeshPhongMaterial(color=_rgb_int(rgb))
        visualizer[path].set_object(mg.Cylinder(length, radius), material)
        out.tracks[path] = poses
        out.scales[path] = np.ones(3)
        visualizer[path].set_transform(poses[0])
    out.normal_offsets.append(np.array([-radius, radius]))
    return out

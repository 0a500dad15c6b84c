"""The robot's real collision geometry: link radii for the optimiser and coal's exact check.

Two uses of the URDF's ``<collision>`` elements:

* :func:`urdf_link_radii_m` gives each link the smallest radius r for which the capsule around
  its segment (joint to joint, the last one to the tip) holds the link's collision geometry seen
  in the plane, so that the optimiser can treat links as capsules (yourdfpy reads the URDF);
* :func:`exact_clearance` measures, with coal, the distances between every collision object that
  ``pinocchio.buildGeomFromUrdf`` builds and every obstacle, over the samples of a finished plan.
  Each obstacle is its :meth:`~abc_traj.motion.obstacles.Obstacle.coal_geometry`, a prism normal to the
  plane that spans the arm's depth along that normal (circle → cylinder, rectangle → box,
  polygon → convex hull, capsule → capsule lying in the plane), so the distance is the in-plane
  one. This runs once per plan, not while optimising.

Since a link's geometry lies inside its capsule, coal's distance is never below the capsule's
gap; a cylinder with flat ends along its link is farther from an obstacle beyond the end.
docs/METHOD.md §3 has both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..model.robot import PlanarArm
from ..model.urdf import child_link, element_core, package_dirs, urdf_geometry
from .constraints import broken_constraint
from .obstacles import TOLERANCE_M, Obstacle, segment_distances

__all__ = ["ExactClearance", "urdf_link_radii_m", "collision_geometry", "exact_clearance"]

GJK_TOLERANCE = 1e-13  # coal's default (1e-6) would leave micrometres on round shapes
DEPTH_ALLOWANCE_M = 0.1  # the prisms reach this far beyond the arm's geometry along the normal


@dataclass(frozen=True)
class ExactClearance:
    """coal's smallest distance over a plan's samples: how much, between what, when."""

    clearance_m: float  # signed: negative where a collision object enters an obstacle
    link: str  # the URDF link that carries the closest collision object
    obstacle: int  # index of the closest obstacle in the problem's obstacles (0-based)
    obstacle_shape: str
    time_s: float

    def as_dict(self) -> dict:
        """The result.json form (``fitness.exact_clearance``)."""
        return {"clearance_m": self.clearance_m, "link": self.link, "obstacle": self.obstacle,
                "obstacle_shape": self.obstacle_shape, "time_s": self.time_s, "checker": "coal"}

    def broken(self, obstacles: Sequence[Obstacle]) -> tuple[dict, ...]:
        """The entry of a motion's ``infeasibility`` where the collision geometry enters one of the
        ``obstacles`` (those of the check), or none where it stays clear."""
        if self.clearance_m > 0:
            return ()
        obstacle = obstacles[self.obstacle]
        where = f"obstacle {self.obstacle + 1} ({obstacle.describe()}), {self.link}'s collision geometry (coal)"
        return (broken_constraint("obstacle", where, self.time_s, -self.clearance_m, obstacle.size_m, "m"),)

    def describe(self) -> str:
        """One line for reports: the distance in mm, the link, the obstacle and the time."""
        return (f"{self.clearance_m * 1000:.2f} mm  (coal, URDF collision geometry: {self.link} to "
                f"obstacle {self.obstacle + 1} ({self.obstacle_shape}) at t = {self.time_s:.4g} s)")


# -------------------------------------------------------------------------- link radii
def urdf_link_radii_m(arm: PlanarArm) -> np.ndarray:
    """(n,) radius in m of each link as a capsule around its segment that holds its collision
    geometry and that of the links fixed to it (a gripper, a tool); 0 for a link without any.

    A cylinder is its axis grown by its radius, a sphere its centre grown by its radius, a box
    or mesh its vertices: the radius is the largest in-plane distance of those points from the
    segment plus their own radius (distance to a segment is convex, so the farthest point of a
    convex core is one of its vertices). A cylinder along its link gives its own radius, a box
    along its link, no longer than it, half its width in the plane. A radius under
    :data:`~abc_traj.motion.obstacles.TOLERANCE_M` (a flat mesh along the link: rounding) is 0, a line.
    """
    robot, resolve = urdf_geometry(arm.urdf_path)
    data = arm.model.createData()  # the arm's own data stays as it is
    pin.framesForwardKinematics(arm.model, data, pin.neutral(arm.model))
    chain = np.vstack([np.zeros(2), np.cumsum(arm.link_offsets_m, axis=0)])  # the segments at q = 0
    radii = np.zeros(arm.n)
    for k, joint in enumerate(arm.joint_names):
        for link in _carried_links(robot, child_link(robot, joint)):
            placement = data.oMf[arm.model.getFrameId(link.name, pin.FrameType.BODY)]
            cores = (element_core(e, resolve) for e in link.collisions)
            for points, radius in (c for c in cores if c is not None):
                in_plane = arm.plane.to_plane(points @ placement.rotation.T + placement.translation)
                distances = segment_distances(chain[k : k + 2], in_plane)[0]
                radii[k] = max(radii[k], float(distances.max()) + radius)
    return np.where(radii < TOLERANCE_M, 0.0, radii)


def _carried_links(robot, link) -> list:
    """The yourdfpy ``link`` and every link fixed to it through fixed joints: they move together,
    and Pinocchio gives their collision objects to the same joint."""
    carried, stack = [], [] if link is None else [link]
    while stack:
        carried.append(stack.pop())
        stack += [robot.link_map[j.child] for j in robot.robot.joints
                  if j.type == "fixed" and j.parent == carried[-1].name]
    return carried


def collision_geometry(arm: PlanarArm) -> pin.GeometryModel:
    """The URDF's collision geometry as Pinocchio builds it (meshes resolved as for the model)."""
    return pin.buildGeomFromUrdf(arm.model, str(arm.urdf_path), pin.GeometryType.COLLISION,
                                 package_dirs=package_dirs(arm.urdf_path))


def _depth_along_normal_m(arm: PlanarArm, data: pin.Data, geometry: pin.GeometryModel) -> float:
    """How far (m) the collision geometry reaches from the plane along its normal, at most;
    joint axes are the normal, so this does not change as the arm moves."""
    placements = geometry.createData()
    pin.forwardKinematics(arm.model, data, pin.neutral(arm.model))
    pin.updateGeometryPlacements(arm.model, data, geometry, placements)
    reach = 0.0
    for placement, item in zip(placements.oMg, geometry.geometryObjects, strict=True):
        shape = item.geometry
        shape.computeLocalAABB()
        centre = placement.act(np.asarray(shape.aabb_center, float))
        reach = max(reach, abs(float((centre - arm.plane.origin) @ arm.plane.normal)) + shape.aabb_radius)
    return reach


# ------------------------------------------------------------------------ exact check
def exact_clearance(arm: PlanarArm, obstacles: Sequence[Obstacle], q_rad: np.ndarray,
                    t_s: np.ndarray) -> ExactClearance | None:
    """coal's smallest signed distance between the URDF's collision objects and the obstacles
    over the joint angles ``q_rad`` (N, n) at times ``t_s`` (N,) s.

    None when there are no obstacles, the URDF has no collision geometry or an obstacle's shape
    has no coal form (then only the planner's segment or capsule check stands).
    """
    if not obstacles:
        return None
    geometry = collision_geometry(arm)
    links = geometry.ngeoms
    if links == 0:
        return None
    model_data = arm.model.createData()  # the arm's own data stays as it is
    height = 2.0 * (_depth_along_normal_m(arm, model_data, geometry) + DEPTH_ALLOWANCE_M)
    shapes = [obstacle.coal_geometry(height) for obstacle in obstacles]
    if any(shape is None for shape in shapes):
        return None
    plane = pin.SE3(arm.plane.rotation, arm.plane.origin)  # plane coordinates → world
    for m, (shape, pose) in enumerate(shapes):
        placement = plane * pin.SE3(pose[:3, :3], pose[:3, 3])
        geometry.addGeometryObject(pin.GeometryObject(f"obstacle_{m}", 0, 0, placement, shape))
    for m in range(len(obstacles)):
        for k in range(links):
            geometry.addCollisionPair(pin.CollisionPair(k, links + m))
    data = geometry.createData()
    for request in data.distanceRequests:
        request.gjk_tolerance = GJK_TOLERANCE
        request.enable_signed_distance = True
    configurations = arm.configuration(np.asarray(q_rad, float))
    distances = np.empty((len(configurations), len(geometry.collisionPairs)))
    for i, configuration in enumerate(configurations):
        pin.computeDistances(arm.model, model_data, geometry, data, configuration)
        distances[i] = [result.min_distance for result in data.distanceResults]
    sample, pair = np.unravel_index(int(distances.argmin()), distances.shape)
    closest = geometry.collisionPairs[int(pair)]
    link = arm.model.frames[geometry.geometryObjects[closest.first].parentFrame].name
    obstacle = closest.second - links
    return ExactClearance(float(distances[sample, pair]), link, int(obstacle), obstacles[obstacle].shape,
                          float(np.asarray(t_s)[sample]))

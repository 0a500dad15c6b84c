"""Families of random planar arms and scenes, to judge planners on problems nobody tuned them on.

Every draw flows from one seed. An arm has 2 to 4 uniform rods in a vertical or a horizontal
plane, with random lengths, masses and torque limits; the limits are set from the arm's own
gravity torque and a brisk motion, so that on many arms the fastest motions ride a limit. A
scene puts start and goal points (or joint angles) in reach and up to three circles between
them, clear of the start and goal poses by at least twice the safety margin.
``scripts/study_planner.py`` plans every scene with every method over several seeds.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from abc_traj.io.outputs import write_text
from abc_traj.model.robot import PlanarArm
from abc_traj.motion.obstacles import link_gaps
from abc_traj.planning.problem import PlanningProblem

__all__ = ["RandomScene", "random_arm_urdf", "random_scene", "random_scenes"]

_JOINT = """  <joint name="j{i}" type="revolute">
    <parent link="{parent}"/>
    <child link="l{i}"/>
    <origin xyz="{offset:.6f} 0 0" rpy="{rpy}"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="{effort:.6f}" velocity="10"/>
  </joint>
  <link name="l{i}">
    <inertial>
      <origin xyz="{half:.6f} 0 0" rpy="0 0 0"/>
      <mass value="{mass:.6f}"/>
      <inertia ixx="{ixx:.6e}" ixy="0" ixz="0" iyy="{iyy:.6e}" iyz="0" izz="{iyy:.6e}"/>
    </inertial>
  </link>
"""


def random_arm_urdf(rng: np.random.Generator, links: int, vertical: bool = True) -> tuple[str, np.ndarray]:
    """URDF text of a random arm of ``links`` uniform rods; returns (text, link lengths in m).

    Lengths 0.15–0.5 m, masses 0.5–3 kg per metre of rod. Torque limits: joint j gets 1.3–3 times
    the torque that holds the stretched arm beyond it level against gravity (vertical plane), or
    that turns it at 10–40 rad/s² (horizontal plane, where gravity does nothing).
    """
    lengths = rng.uniform(0.15, 0.5, links)
    masses = lengths * rng.uniform(0.5, 3.0, links)
    efforts = np.empty(links)
    for j in range(links):
        # moments of the rods beyond joint j about it (static), and their inertia about it
        reach = np.concatenate([[0.0], np.cumsum(lengths[j:])])
        centres = reach[:-1] + lengths[j:] / 2
        hold = 9.81 * float(masses[j:] @ centres)
        inertia = float(masses[j:] @ (centres**2 + lengths[j:] ** 2 / 12))
        need = hold if vertical else inertia * rng.uniform(10.0, 40.0)
        efforts[j] = need * rng.uniform(1.3, 3.0)
    parts = ['<?xml version="1.0"?>', '<robot name="random_arm">', '  <link name="base"/>']
    for i in range(links):
        rpy = ("1.5707963267948966 0 0" if vertical else "0 0 0") if i == 0 else "0 0 0"
        half, mass = lengths[i] / 2, masses[i]
        parts.append(_JOINT.format(
            i=i + 1, parent="base" if i == 0 else f"l{i}", offset=0.0 if i == 0 else lengths[i - 1], rpy=rpy,
            effort=efforts[i], half=half, mass=mass, ixx=mass * 1e-4, iyy=mass * lengths[i] ** 2 / 12,
        ))
    parts.append(f"""  <joint name="tip_joint" type="fixed">
    <parent link="l{links}"/>
    <child link="tip"/>
    <origin xyz="{lengths[-1]:.6f} 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
""")
    return "\n".join(parts), lengths


@dataclass(frozen=True)
class RandomScene:
    """One random planning problem: an arm, start and goal, circles."""

    name: str
    urdf: Path
    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: tuple[tuple[float, float, float], ...]

    def problem(self, arm: PlanarArm | None = None) -> PlanningProblem:
        return PlanningProblem(arm or PlanarArm(self.urdf, num_threads=1), self.start, self.goal,
                               obstacles=self.obstacles)


def random_scene(seed: int, folder: Path) -> RandomScene:
    """The scene of ``seed``; its URDF is written into ``folder``. Draws until the scene is valid
    (start and goal in reach, every circle clear of the start pose and of the goal point)."""
    rng = np.random.default_rng(seed)
    while True:
        links = int(rng.integers(2, 5))
        vertical = bool(rng.random() < 0.7)
        text, lengths = random_arm_urdf(rng, links, vertical)
        reach = float(lengths.sum())
        inner = max(0.0, 2 * float(lengths.max()) - reach)
        radius = rng.uniform(max(inner, 0.3 * reach) + 1e-3, reach, 2)
        angles = rng.uniform(-np.pi, np.pi, 2)
        start, goal = (radius[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=-1)).round(4).tolist()
        circles = []
        for _ in range(int(rng.integers(0, 4))):
            along = rng.uniform(0.25, 0.75)
            middle = (1 - along) * np.array(start) + along * np.array(goal)
            centre = middle * rng.uniform(0.4, 1.1) + rng.normal(0, 0.1 * reach, 2)
            circles.append((*np.round(centre, 4).tolist(), round(float(rng.uniform(0.03, 0.12) * reach), 4)))
        path = Path(folder) / f"random_arm_{seed}.urdf"
        write_text(path, text)
        scene = RandomScene(f"random {seed} ({links} links, {'vertical' if vertical else 'horizontal'}, "
                            f"{len(circles)} circles)", path, tuple(start), tuple(goal), tuple(circles))
        try:
            problem = scene.problem()
        except ValueError:  # out of reach, or a circle over the start or goal: draw again
            continue
        if circles and not _clear(problem, 2 * problem.margin_m):
            continue
        return scene


def _clear(problem: PlanningProblem, distance_m: float) -> bool:
    """Whether the start pose and the goal (its pose, or its point where the pose is free) keep
    ``distance_m`` from every circle."""
    poses = [problem.q_start] + ([problem.q_goal(np.zeros((1, 0)))[0]] if problem.num_posture_params == 0 else [])
    chains = [problem.arm.chain_points(q)[None, None] for q in poses]
    if problem.num_posture_params:
        chains.append(np.broadcast_to(problem.goal_point, (1, 1, 2, 2)))
    return all(link_gaps(chain, problem.obstacles, distance_m).min() > 0 for chain in chains)


def random_scenes(count: int, seed: int = 0, folder: Path | None = None) -> list[RandomScene]:
    """``count`` scenes from seeds derived from ``seed``; URDFs go to ``folder`` (a new
    temporary folder by default)."""
    folder = Path(folder or tempfile.mkdtemp(prefix="abc-traj-random-"))
    folder.mkdir(parents=True, exist_ok=True)
    seeds = np.random.SeedSequence(seed).generate_state(count)
    return [random_scene(int(s), folder) for s in seeds]

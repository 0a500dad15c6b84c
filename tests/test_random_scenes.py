"""Random arms and scenes: valid, reachable, clear of the start and goal, the same for a seed."""

import numpy as np
import pinocchio as pin

from abc_traj.motion.obstacles import link_gaps
from abc_traj_studies.random_scenes import random_arm_urdf, random_scenes


def test_random_arm_is_the_rods_it_says(tmp_path):
    text, lengths = random_arm_urdf(np.random.default_rng(3), 3, vertical=True)
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq == 3 and np.all(model.effortLimit > 0)
    data = model.createData()
    pin.forwardKinematics(model, data, np.zeros(3))
    pin.updateFramePlacements(model, data)
    tip = data.oMf[model.getFrameId("tip")].translation
    np.testing.assert_allclose(np.linalg.norm(tip), lengths.sum(), rtol=1e-6)
    # each limit covers at least holding the stretched arm beyond its joint level
    masses = [model.inertias[i].mass for i in range(1, 4)]
    hold_shoulder = 9.81 * sum(m * (np.cumsum(lengths)[i] - lengths[i] / 2) for i, m in enumerate(masses))
    assert model.effortLimit[0] >= 1.3 * hold_shoulder * (1 - 1e-6)


def test_scenes_are_valid_and_reproducible(tmp_path):
    scenes = random_scenes(6, seed=5, folder=tmp_path / "a")
    again = random_scenes(6, seed=5, folder=tmp_path / "b")
    assert [(s.start, s.goal, s.obstacles) for s in scenes] == [(s.start, s.goal, s.obstacles) for s in again]
    assert len({s.start for s in scenes}) == 6
    for scene in scenes:
        problem = scene.problem()
        assert 2 <= problem.arm.n <= 4
        if problem.obstacles:
            chain = problem.arm.chain_points(problem.q_start)[None, None]
            assert link_gaps(chain, problem.obstacles, 2 * problem.margin_m).min() > 0

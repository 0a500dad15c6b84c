"""The decision vector's layout: where each part lies, its bounds (eqs. 22, 23) and names, and
the time scaling that keeps the path (q(t / s), velocities / s, accelerations / s²)."""

from __future__ import annotations

import numpy as np
import pytest

from abc_traj.motion.decision import DecisionLayout
from abc_traj.motion.trajectory import ViaPointTrajectory

THREE_JOINTS_TWO_VIAS = DecisionLayout(joints=3, via_points=2, posture_params=1)


def test_the_parts_follow_one_another_in_the_order_of_the_method():
    layout = THREE_JOINTS_TWO_VIAS
    assert layout.dim == 2 * 2 * 3 + (2 + 1) + 1
    assert (layout.via_angles, layout.via_velocities, layout.segment_times, layout.posture) == (
        slice(0, 6), slice(6, 12), slice(12, 15), slice(15, 16))
    X = np.arange(2 * layout.dim, dtype=float).reshape(2, layout.dim)
    via_q, via_qd, times, z = layout.split(X)
    # via point by via point, each row its joints
    np.testing.assert_array_equal(via_q[1], [[16, 17, 18], [19, 20, 21]])
    np.testing.assert_array_equal(via_qd[0], [[6, 7, 8], [9, 10, 11]])
    np.testing.assert_array_equal(times, [[12, 13, 14], [28, 29, 30]])
    np.testing.assert_array_equal(z, [[15], [31]])
    via_q[0, 0, 0] = -1.0  # views, not copies
    assert X[0, 0] == -1.0


def test_the_bounds_are_the_joint_ranges_then_equations_22_and_23_then_the_posture_angles():
    layout = THREE_JOINTS_TWO_VIAS
    low, high = np.array([-1.0, -2.0, -3.0]), np.array([1.0, 2.0, 3.0])
    bounds = layout.bounds(low, high)
    assert bounds.shape == (layout.dim, 2)
    np.testing.assert_array_equal(bounds[layout.via_angles], np.column_stack([low, high])[[0, 1, 2, 0, 1, 2]])
    np.testing.assert_allclose(bounds[layout.via_velocities], [[-np.pi / 4, np.pi / 4]] * 6)
    np.testing.assert_array_equal(bounds[layout.segment_times], [[0.1, 8.0]] * 3)
    np.testing.assert_allclose(bounds[layout.posture], [[-np.pi, np.pi]])


def test_each_entry_is_named_with_its_unit():
    names = THREE_JOINTS_TWO_VIAS.names(["a", "b", "c"])
    assert len(names) == THREE_JOINTS_TWO_VIAS.dim
    assert names[:4] == ["via1_q[a] (rad)", "via1_q[b] (rad)", "via1_q[c] (rad)", "via2_q[a] (rad)"]
    assert names[6] == "via1_qd[a] (rad/s)" and names[12:] == ["T1 (s)", "T2 (s)", "T3 (s)", "z1 (rad)"]
    assert DecisionLayout(2, 1).names(["a", "b"])[-1] == "T2 (s)"  # no posture


@pytest.mark.parametrize("scale", [0.5, 1.0, 2.7])
def test_a_time_scaled_vector_keeps_the_path_and_divides_velocities_by_s_and_accelerations_by_s_squared(scale):
    layout = DecisionLayout(joints=2, via_points=2)
    rng = np.random.default_rng(3)
    x = rng.uniform(*layout.bounds(np.full(2, -np.pi), np.full(2, np.pi)).T)
    q_start, q_goal = np.array([0.2, -0.4]), np.array([1.0, 0.5])
    original, scaled = (ViaPointTrajectory.from_via_points(q_start, *layout.split(X)[:2], q_goal, layout.split(X)[2])
                        for X in (x[None], layout.time_scaled(x, [scale])))
    before, after = original.sample(21), scaled.sample(21)
    np.testing.assert_allclose(after.t, scale * before.t, rtol=1e-12)
    np.testing.assert_allclose(after.q, before.q, atol=1e-10)
    np.testing.assert_allclose(after.qd, before.qd / scale, atol=1e-10)
    np.testing.assert_allclose(after.qdd, before.qdd / scale**2, atol=1e-9)
    np.testing.assert_array_equal(x, layout.time_scaled(x, [scale, 1.0])[1])  # the input is untouched

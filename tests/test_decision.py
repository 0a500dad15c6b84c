"""The decision vector's layout: where each part lies, its bounds (eqs. 22, 23) and names, and
the time scaling that keeps the path (q(t / s), velocities / s, accelerations / s²)."""

from __future__ import annotations

import numpy as np
import pytest

from abc_traj.model.plane_geometry import posture_angles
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


def test_the_first_posture_parameter_closes_a_circle_and_wraps_onto_it():
    layout = DecisionLayout(joints=4, via_points=1, posture_params=2)
    np.testing.assert_array_equal(layout.periods[layout.posture], [2 * np.pi, 0.0])
    assert not layout.periods[: layout.posture.start].any()
    # z1 = −π and π are one pose, and poses either side of the cut are as near as the parameters
    lengths, point = np.array([0.4, 0.3, 0.3, 0.2]), np.array([0.5, 0.4])
    eps = 1e-6
    z = np.array([[-np.pi, 0.3], [np.pi, 0.3], [-np.pi + eps, 0.3], [np.pi - eps, 0.3]])
    angles = posture_angles(point, z, lengths)
    np.testing.assert_allclose(angles[0], angles[1], atol=1e-12)
    np.testing.assert_allclose(angles[2], angles[3], atol=1e-4)
    tips = (lengths * np.stack([np.cos(angles), np.sin(angles)], axis=-1).transpose(0, 2, 1)).sum(axis=-1)
    np.testing.assert_allclose(tips, np.tile(point, (4, 1)), atol=1e-9)
    # wrapped takes a widened entry back by whole periods and leaves every other entry to the bit
    X = np.random.default_rng(0).uniform(-1, 1, (3, layout.dim))
    X[:, layout.posture.start] = [1.5 * np.pi, -1.75 * np.pi, 0.5]
    out = layout.wrapped(X)
    np.testing.assert_allclose(out[:, layout.posture.start], [-0.5 * np.pi, 0.25 * np.pi, 0.5], atol=1e-15)
    np.testing.assert_array_equal(np.delete(out, layout.posture.start, 1), np.delete(X, layout.posture.start, 1))
    assert out[2, layout.posture.start] == 0.5
    # without a posture nothing is periodic and nothing changes
    free = DecisionLayout(joints=2, via_points=1)
    plain = X[:, : free.dim]
    assert not free.periods.any() and free.wrapped(plain) is plain

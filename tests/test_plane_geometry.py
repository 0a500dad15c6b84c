"""The plane frame and the closed-form geometry of a planar chain, against forward kinematics."""

import numpy as np
import pytest

from abc_traj.model.plane_geometry import PlaneFrame, annulus, posture_angles, two_link_angles, wrap_angle


def _tip(absolute: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Tip (B, 2) in m of links at absolute plane angles (B, n) with the given lengths (n,)."""
    return np.stack([np.sum(lengths * np.cos(absolute), -1), np.sum(lengths * np.sin(absolute), -1)], axis=-1)


def test_annulus_of_a_chain_is_its_total_length_and_the_longest_link_minus_the_rest():
    assert annulus(np.array([1.0, 0.5])) == (0.5, 1.5)
    assert annulus(np.array([0.3, 0.3, 0.3])) == (0.0, pytest.approx(0.9))
    assert annulus(np.array([0.3, 1.2, 0.4])) == (pytest.approx(0.5), pytest.approx(1.9))


def test_two_link_angles_put_the_tip_on_the_target_with_the_elbow_sign_asked_for():
    rng = np.random.default_rng(0)
    l1, l2 = 0.7, 0.4
    radius = rng.uniform(l1 - l2 + 1e-3, l1 + l2 - 1e-3, 50)
    direction = rng.uniform(-np.pi, np.pi, 50)
    target = radius[:, None] * np.stack([np.cos(direction), np.sin(direction)], axis=-1)
    for elbow in (1.0, -1.0):
        absolute = two_link_angles(target, l1, l2, np.full(50, elbow))
        np.testing.assert_allclose(_tip(absolute, np.array([l1, l2])), target, atol=1e-12)
        assert np.all(np.sign(wrap_angle(absolute[:, 1] - absolute[:, 0])) == elbow)


def test_posture_angles_reach_the_point_for_every_z():
    lengths = np.array([0.3, 0.25, 0.2, 0.1])
    point = np.array([0.2, -0.4])
    z = np.random.default_rng(1).uniform(-np.pi, np.pi, (200, 2))
    np.testing.assert_allclose(_tip(posture_angles(point, z, lengths), lengths), np.broadcast_to(point, (200, 2)),
                               atol=1e-9)


def test_plane_frame_of_a_vertical_plane_has_world_up_as_y_and_maps_points_back():
    frame = PlaneFrame.from_axis(np.array([0.1, 0.2, 0.3]), np.array([0.0, -2.0, 0.0]))
    np.testing.assert_allclose(frame.y_axis, [0, 0, 1])
    np.testing.assert_allclose(frame.rotation @ frame.rotation.T, np.eye(3), atol=1e-15)
    plane = np.array([[0.5, -0.25], [0.0, 1.0]])
    np.testing.assert_allclose(frame.to_plane(frame.to_world(plane)), plane, atol=1e-15)

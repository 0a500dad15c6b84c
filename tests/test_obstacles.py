"""Segment–circle distances against a brute-force dense check; penetration and clearance."""

import numpy as np
import pytest

from abc_traj.obstacles import Circle, circles_from, clearance, penetration_depth, segment_distances


def test_segment_distances_match_a_dense_brute_force_check():
    rng = np.random.default_rng(0)
    chain = rng.uniform(-1, 1, (30, 4, 2))  # 30 chains of 3 segments
    centers = rng.uniform(-1.5, 1.5, (5, 2))
    distances = segment_distances(chain, centers)
    assert distances.shape == (30, 3, 5)
    s = np.linspace(0, 1, 20001)[:, None]
    for c in range(30):
        for seg in range(3):
            a, b = chain[c, seg], chain[c, seg + 1]
            points = a + s * (b - a)
            brute = np.linalg.norm(points[:, None, :] - centers[None], axis=-1).min(axis=0)
            np.testing.assert_allclose(distances[c, seg], brute, atol=1e-4)
            assert np.all(distances[c, seg] <= brute + 1e-12)


def test_degenerate_segment_is_a_point():
    chain = np.array([[[1.0, 1.0], [1.0, 1.0]]])
    assert segment_distances(chain, np.array([[4.0, 5.0]]))[0, 0, 0] == pytest.approx(5.0)


def test_penetration_and_clearance_of_a_horizontal_link():
    # One link from (0, 0) to (1, 0), one sample; a circle of radius 0.2 centred 0.15 above it.
    chain = np.array([[[[0.0, 0.0], [1.0, 0.0]]]])
    circle = Circle((0.5, 0.15), 0.2)
    assert penetration_depth(chain, [circle])[0] == pytest.approx(0.05)
    assert penetration_depth(chain, [circle], margin_m=0.01)[0] == pytest.approx(0.06)
    assert clearance(chain, [circle])[0] == pytest.approx(-0.05)
    far = Circle((0.5, 1.0), 0.2)
    assert penetration_depth(chain, [far])[0] == 0.0
    assert clearance(chain, [far, circle])[0] == pytest.approx(-0.05)
    assert clearance(chain, [far])[0] == pytest.approx(0.8)
    np.testing.assert_allclose(penetration_depth(chain, [far, circle], per_circle=True), [[0.0, 0.05]])
    assert clearance(chain, [])[0] == np.inf
    assert penetration_depth(chain, [])[0] == 0.0


@pytest.mark.parametrize(
    "bad, message",
    [((0, 0, -0.1), "positive"), ((0, 0, 0), "positive"), ((np.nan, 0, 0.1), "finite"), ((0, 0), "three numbers")],
)
def test_bad_obstacles_raise(bad, message):
    with pytest.raises(ValueError, match=message):
        circles_from([bad])

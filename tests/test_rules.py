"""The bee colony's rules (abc_traj.optimize.rules): the one comparison and the one move."""

from __future__ import annotations

import itertools

import numpy as np

from abc_traj.optimize.rules import better, clean_values, clean_violations, deb_better, moved

VALUES = (-np.inf, -1.0, 0.0, 2.5, np.inf)
VIOLATIONS = (0.0, 1e-12, 0.3, np.inf)


def deb_by_cases(f_a: float, v_a: float, f_b: float, v_b: float) -> bool:
    """Deb's rules as they are stated: feasible beats infeasible, less violation beats more,
    then the lower value; ties are not wins."""
    if v_a == 0.0 and v_b == 0.0:
        return f_a < f_b
    if v_a == 0.0 or v_b == 0.0:
        return v_a == 0.0
    return v_a < v_b


def test_the_one_comparison_is_debs_rules_for_scalars_and_arrays():
    cases = list(itertools.product(VALUES, VIOLATIONS, VALUES, VIOLATIONS))
    for f_a, v_a, f_b, v_b in cases:
        assert bool(better(f_a, v_a, f_b, v_b)) is deb_by_cases(f_a, v_a, f_b, v_b), (f_a, v_a, f_b, v_b)
    columns = [np.array(c) for c in zip(*cases, strict=True)]
    np.testing.assert_array_equal(better(*columns), [deb_by_cases(*c) for c in cases])
    # unconstrained (no violations, or every violation 0) it is the plain comparison of the values
    f = np.array(VALUES)
    for violation in (None, 0.0):
        np.testing.assert_array_equal(better(f[:, None], violation, f[None, :], violation), f[:, None] < f[None, :])


def test_deb_better_cleans_nan_and_negative_violations_before_the_comparison():
    assert deb_better(np.nan, 0.0, 1e300, 0.0) is False  # NaN is +inf: not better than anything finite
    assert deb_better(1e300, 0.0, np.nan, 0.0) is True
    assert deb_better(5.0, -3.0, 1.0, 0.0) is False  # a negative violation is feasible (0): then f decides
    assert deb_better(5.0, np.nan, 1.0, 1e9) is False  # a NaN violation is +inf
    np.testing.assert_array_equal(clean_values([np.nan, -1.0]), [np.inf, -1.0])
    np.testing.assert_array_equal(clean_violations([np.nan, -1.0, 2.0]), [np.inf, 0.0, 2.0])


def test_deb_better_on_scalars_gives_what_it_gives_on_arrays():
    special = (np.nan, -np.inf, -1.0, -0.0, 0.0, 1e-12, 2.5, np.inf)
    cases = list(itertools.product(special, repeat=4))
    on_arrays = deb_better(*(np.array(column) for column in zip(*cases, strict=True)))
    on_floats = [deb_better(*case) for case in cases]
    on_numpy_scalars = [deb_better(*map(np.float64, case)) for case in cases]
    assert all(type(result) is bool for result in on_floats + on_numpy_scalars)
    np.testing.assert_array_equal(on_floats, on_arrays)
    np.testing.assert_array_equal(on_numpy_scalars, on_arrays)


def test_the_move_is_karabogas_step_clamped_to_the_bounds():
    x, partner = np.array([0.2, 0.9, -0.9]), np.array([0.6, 0.1, 0.9])
    phi = np.array([0.5, 1.0, 0.9])
    low, high = np.full(3, -1.0), np.full(3, 1.0)
    # 0.2 + 0.5·(0.2 − 0.6) = 0.0 stays; 0.9 + 1.0·0.8 = 1.7 clamps to 1; −0.9 + 0.9·(−1.8) = −2.52 clamps to −1
    np.testing.assert_allclose(moved(x, partner, phi, low, high), [0.0, 1.0, -1.0], atol=1e-15)
    one_by_one = [moved(float(a), float(b), float(p), -1.0, 1.0) for a, b, p in zip(x, partner, phi, strict=True)]
    np.testing.assert_array_equal(one_by_one, moved(x, partner, phi, low, high))

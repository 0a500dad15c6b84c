"""The optimiser registry's stock peers (the studies' comparisons): each spends its budget on a
known bowl and stops where the objective's time is up."""


import numpy as np
import pytest

from abc_traj.optimize import registry as optimisers

BOUNDS = np.array([[-1.0, 1.0]] * 6)
CENTRE = np.linspace(-0.5, 0.5, 6)


def _bowl(X: np.ndarray) -> np.ndarray:
    return ((np.atleast_2d(X) - CENTRE) ** 2).sum(axis=1)


@pytest.mark.parametrize("name, module", [("NGOptBase", "nevergrad"), ("pygmo sade", "pygmo"), ("pygmo ABC", "pygmo")])
def test_a_stock_peer_finds_the_bottom_of_a_bowl_within_its_budget(name, module):
    pytest.importorskip(module)
    calls = []

    def counted(X):
        calls.append(len(np.atleast_2d(X)))
        return _bowl(X)

    result = optimisers.get(name)(counted, BOUNDS, max_evals=3000, seed=1)
    assert sum(calls) <= 3000 and result.nfev == sum(calls) and sum(calls) > 2500
    assert result.fun == pytest.approx(_bowl(result.x)[0]) and result.fun < 1e-3
    again = optimisers.get(name)(_bowl, BOUNDS, max_evals=3000, seed=1)
    np.testing.assert_array_equal(again.x, result.x)  # one seed, one run


@pytest.mark.parametrize("name, module", [("pygmo sade", "pygmo"), ("NGOptBase", "nevergrad"), ("scipy DE", "scipy")])
def test_time_up_in_the_objective_stops_a_peer_even_from_foreign_code(name, module):
    pytest.importorskip(module)
    counted = []

    def objective(X):
        if len(counted) >= 50:  # as an objective whose time is up
            raise optimisers.TimeUp
        counted.append(1)
        return _bowl(X)

    with pytest.raises(optimisers.TimeUp):
        optimisers.get(name)(objective, BOUNDS, max_evals=100_000, seed=0)
    assert len(counted) == 50

"""Vectorised standard test functions for the optimiser.

Every function takes ``X`` of shape ``(B, D)`` (one point per row) and returns
an array of shape ``(B,)``, or a single point of shape ``(D,)`` and returns a
Python float. All have their global minimum 0: at the origin, except
Rosenbrock, whose minimum is at ``(1, ..., 1)``.

``FUNCTIONS`` maps a name to ``(function, (low, high))`` with the usual search
box of Karaboga & Basturk (2007), the same interval in every dimension.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = [
    "FUNCTIONS",
    "ackley",
    "bounds",
    "griewank",
    "minimizer",
    "rastrigin",
    "rosenbrock",
    "sphere",
]


def _prepare(X: Any) -> tuple[np.ndarray, bool]:
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        return X[None, :], True
    if X.ndim != 2:
        raise ValueError(f"expected shape (D,) or (B, D), got {X.shape}")
    return X, False


def _finish(y: np.ndarray, single: bool) -> np.ndarray | float:
    return float(y[0]) if single else y


def sphere(X: Any) -> np.ndarray | float:
    """Sphere, ``sum x_i^2``; minimum 0 at the origin."""
    X, single = _prepare(X)
    return _finish(np.einsum("ij,ij->i", X, X), single)


def rosenbrock(X: Any) -> np.ndarray | float:
    """Rosenbrock, ``sum 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2``; 0 at ones."""
    X, single = _prepare(X)
    a, b = X[:, :-1], X[:, 1:]
    return _finish((100.0 * (b - a * a) ** 2 + (1.0 - a) ** 2).sum(axis=1), single)


def rastrigin(X: Any) -> np.ndarray | float:
    """Rastrigin, ``10 D + sum x_i^2 - 10 cos(2 pi x_i)``; 0 at the origin."""
    X, single = _prepare(X)
    y = 10.0 * X.shape[1] + (X * X - 10.0 * np.cos(2.0 * np.pi * X)).sum(axis=1)
    return _finish(y, single)


def griewank(X: Any) -> np.ndarray | float:
    """Griewank, ``1 + sum x_i^2 / 4000 - prod cos(x_i / sqrt(i))``; 0 at the origin."""
    X, single = _prepare(X)
    i = np.sqrt(np.arange(1, X.shape[1] + 1, dtype=float))
    y = 1.0 + (X * X).sum(axis=1) / 4000.0 - np.prod(np.cos(X / i), axis=1)
    return _finish(y, single)


def ackley(X: Any) -> np.ndarray | float:
    """Ackley, ``20 + e - 20 exp(-0.2 sqrt(mean x^2)) - exp(mean cos 2 pi x)``.

    Minimum 0 at the origin (in floating point about 4e-16 there).
    """
    X, single = _prepare(X)
    y = (
        20.0
        + np.e
        - 20.0 * np.exp(-0.2 * np.sqrt((X * X).mean(axis=1)))
        - np.exp(np.cos(2.0 * np.pi * X).mean(axis=1))
    )
    return _finish(y, single)


#: name -> (function, (low, high)); the box is the same in every dimension.
FUNCTIONS: dict[str, tuple[Callable[[Any], np.ndarray | float], tuple[float, float]]] = {
    "sphere": (sphere, (-100.0, 100.0)),
    "rosenbrock": (rosenbrock, (-30.0, 30.0)),
    "rastrigin": (rastrigin, (-5.12, 5.12)),
    "griewank": (griewank, (-600.0, 600.0)),
    "ackley": (ackley, (-32.768, 32.768)),
}


def bounds(name: str, dimension: int) -> list[tuple[float, float]]:
    """The usual search box of ``name`` in ``dimension`` dimensions, as (low, high) pairs."""
    low, high = FUNCTIONS[name][1]
    return [(low, high)] * int(dimension)


def minimizer(name: str, dimension: int) -> np.ndarray:
    """The global minimiser of ``name`` (value 0)."""
    if name not in FUNCTIONS:
        raise KeyError(name)
    return np.ones(dimension) if name == "rosenbrock" else np.zeros(dimension)

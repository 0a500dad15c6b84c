"""The objective behind :mod:`abc_traj.optimize.abc`: the search box, the call convention, and counting.

Generic like the ABC itself (numpy only). :func:`parse_bounds` reads the box;
:class:`CountedObjective` calls ``func`` (and ``violation``) in the convention below, checks what
they return, counts every evaluation and keeps the best point seen and its value after every
evaluation (the convergence history).

Vectorised call convention
--------------------------
``vectorized=False``: ``func(x, *args)`` gets one point, shape ``(D,)``, and
returns a real scalar, or a tuple ``(value, violation)`` of two scalars.

``vectorized=True``: ``func(X, *args)`` gets a 2-D array of shape ``(B, D)``,
one candidate per **row** (note: scipy's ``differential_evolution`` passes
``(D, S)``, one candidate per column), and returns an array of shape ``(B,)``,
or a tuple ``(values, violations)`` of two arrays of shape ``(B,)``.
``B`` is ``SN`` for the initial sources (one call in both update modes) and
for a full batch phase, less for a phase cut short by ``max_evals``, and 1 for
a scout and for every bee in ``update="sequential"``.

A separate ``violation`` callable follows the same convention as ``func``.
``NaN`` objective values are treated as ``+inf`` (the worst), ``NaN``
violations as ``+inf``; negative violations count as 0 (feasible).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .rules import better, clean_values, clean_violations

__all__ = ["CountedObjective", "check_int", "parse_bounds"]


def check_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    value = int(value)
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")
    return value


def parse_bounds(bounds: Any) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):  # scipy.optimize.Bounds
        lb = np.asarray(bounds.lb, dtype=float)
        ub = np.asarray(bounds.ub, dtype=float)
        if lb.ndim == 0 and ub.ndim == 0:
            raise ValueError(
                "bounds: a scipy.optimize.Bounds with scalar lb and ub does not "
                "give the dimension; pass arrays of length D"
            )
        try:
            lb, ub = np.broadcast_arrays(lb, ub)
        except ValueError as exc:
            raise ValueError(f"bounds: lb and ub have incompatible shapes {lb.shape}, {ub.shape}") from exc
        arr = np.stack([np.atleast_1d(lb), np.atleast_1d(ub)], axis=-1)
    else:
        try:
            arr = np.asarray(bounds, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                "bounds must be a sequence of (low, high) pairs of numbers, "
                "shape (D, 2), or a scipy.optimize.Bounds"
            ) from exc
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
        raise ValueError(
            f"bounds must have shape (D, 2) with D >= 1, one (low, high) pair per "
            f"dimension; got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise ValueError(
            f"bounds must be finite; dimension(s) {np.flatnonzero(bad).tolist()} are not"
        )
    low, high = arr[:, 0].copy(), arr[:, 1].copy()
    bad = ~(low < high)
    if bad.any():
        raise ValueError(
            f"bounds need low < high in every dimension; dimension(s) "
            f"{np.flatnonzero(bad).tolist()} violate it"
        )
    return low, high




class CountedObjective:
    """``func`` (and ``violation``) in the call convention, counted, with the best point seen.

    Parameters
    ----------
    func, args, violation, vectorized
        As for :class:`abc_traj.optimize.abc.ABCSolver`.
    dimension : int
        ``D``, the length of a point.
    capacity : int
        Evaluations the history is sized for at first (it grows when needed).

    Attributes
    ----------
    nfev : int
        Evaluations so far.
    best_x, best_fun, best_violation
        Best point seen so far (Deb's order, :func:`abc_traj.optimize.rules.better`, when constrained).
    constrained : bool
        Whether there is a violation: a ``violation`` callable, or ``func`` returned tuples.
    """

    def __init__(
        self,
        func: Callable[..., Any],
        args: Sequence[Any],
        violation: Callable[..., Any] | None,
        vectorized: bool,
        dimension: int,
        capacity: int,
    ) -> None:
        self.func = func
        self.args = tuple(args)
        self.violation_func = violation
        self.vectorized = bool(vectorized)
        self.dimension = dimension
        # None until the first evaluation says whether func returns tuples.
        self._tuple_output: bool | None = None
        self.constrained = violation is not None
        self.nfev = 0
        self.best_x = np.full(dimension, np.nan)
        self.best_fun = np.inf
        self.best_violation = np.inf
        self._cap = capacity
        self._hist_f = np.empty(capacity)
        self._hist_v = np.empty(capacity)
        self._zeros = np.zeros(0)

    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """Best value and its violation after each evaluation so far, shape (nfev,) each."""
        n = self.nfev
        return self._hist_f[:n].copy(), self._hist_v[:n].copy() if self.constrained else np.zeros(n)

    def _as_values(self, out: Any, B: int, what: str) -> np.ndarray:
        try:
            a = np.asarray(out)
        except (TypeError, ValueError) as exc:  # e.g. ragged sequences
            raise RuntimeError(f"{what} must return real numbers; got {type(out).__name__}") from exc
        if a.dtype.kind not in "biuf":
            raise RuntimeError(
                f"{what} must return real numbers; got {type(out).__name__} "
                f"of dtype {a.dtype}"
            )
        if a.dtype != np.float64:
            a = a.astype(np.float64)
        if self.vectorized:
            if a.shape != (B,):
                raise RuntimeError(
                    f"{what} was called with an array of shape ({B}, {self.dimension}) "
                    f"(vectorized=True) and must return shape ({B},); got shape {a.shape}"
                )
        elif a.ndim != 0:
            raise RuntimeError(
                f"{what} was called with one point of shape ({self.dimension},) "
                f"(vectorized=False) and must return a scalar; got shape {a.shape}"
            )
        return a

    def _split(self, out: Any) -> tuple[Any, Any]:
        is_tuple = isinstance(out, tuple)
        if self._tuple_output is None:
            if is_tuple and self.violation_func is not None:
                raise RuntimeError(
                    "func returned a (value, violation) tuple although a separate "
                    "violation callable was given; use one or the other"
                )
            self._tuple_output = is_tuple
            if is_tuple:
                self.constrained = True
        elif is_tuple != self._tuple_output:
            raise RuntimeError(
                "func returned a (value, violation) tuple on some calls and not on others"
            )
        if is_tuple:
            if len(out) != 2:
                raise RuntimeError(
                    f"func returned a tuple of length {len(out)}; expected (values, violations)"
                )
            return out
        return out, None

    def _call(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Evaluate the rows of X; validates, does not count or record."""
        B = X.shape[0]
        if self.vectorized:
            fo, vo = self._split(self.func(X, *self.args))
            f = self._as_values(fo, B, "func")
            if vo is None and self.violation_func is not None:
                vo = self.violation_func(X, *self.args)
            v = None if vo is None else self._as_values(vo, B, "the violation")
        else:
            f = np.empty(B)
            v = None
            fast = self._tuple_output is False and self.violation_func is None
            for b in range(B):
                out = self.func(X[b], *self.args)
                if fast and isinstance(out, float):
                    f[b] = out  # fast path for Python / numpy floats
                    continue
                fo, vo = self._split(out)
                f[b] = self._as_values(fo, 1, "func")
                if vo is None and self.violation_func is not None:
                    vo = self.violation_func(X[b], *self.args)
                if vo is not None:
                    if v is None:
                        v = np.empty(B)
                    v[b] = self._as_values(vo, 1, "the violation")
        total = f.sum()
        if total != total:  # some NaN (or +inf and -inf): map NaN to +inf
            f = clean_values(f)
        if v is not None:
            v = clean_violations(v)
        return f, v

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Evaluate, count, and update best-so-far and history, in row order."""
        f, v = self._call(X)
        B = f.size
        n0 = self.nfev
        if n0 + B > self._cap:  # only possible without max_evals; grow
            new = max(2 * self._cap, n0 + B)
            self._hist_f = np.resize(self._hist_f, new)
            self._hist_v = np.resize(self._hist_v, new)
            self._cap = new
        if v is None:  # unconstrained: better() with both violations 0 is f < best, vectorised here
            if self._zeros.size < B:
                self._zeros = np.zeros(B)
            v = self._zeros[:B]  # read-only use by the callers
            if B == 1:
                fb = f[0]
                if fb < self.best_fun:
                    self.best_fun = float(fb)
                    self.best_x = X[0].copy()
                    self.best_violation = 0.0
                self._hist_f[n0] = self.best_fun
            else:
                prev = self.best_fun
                run = np.minimum.accumulate(f)
                if run[-1] < prev:
                    b = int(np.argmin(f))
                    self.best_fun = float(f[b])
                    self.best_x = X[b].copy()
                    self.best_violation = 0.0
                np.minimum(run, prev, out=self._hist_f[n0:n0 + B])
        else:
            bf, bv = self.best_fun, self.best_violation
            bx = None
            hf, hv = self._hist_f, self._hist_v
            for b, (fb, vb) in enumerate(zip(f.tolist(), v.tolist(), strict=True)):
                if better(fb, vb, bf, bv):
                    bf, bv, bx = fb, vb, b
                hf[n0 + b] = bf
                hv[n0 + b] = bv
            if bx is not None:
                self.best_fun, self.best_violation = float(bf), float(bv)
                self.best_x = X[bx].copy()
        if n0 == 0 and np.isnan(self.best_x).any():  # every first value is +inf or NaN: the first point stands
            self.best_x = X[0].copy()
            self.best_fun = float(f[0])
            self.best_violation = float(v[0])
        self.nfev = n0 + B
        return f, v

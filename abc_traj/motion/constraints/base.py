"""The base of every constraint: from one definition, its share of the violation, its slacks for a
local solver and what it breaks at the dense check (docs/METHOD.md §4)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from ..evaluation import Evaluation

__all__ = ["Constraint", "JointPeakLimit", "broken_constraint", "broken_intervals", "worst_of"]


class Constraint(ABC):
    """One constraint of a planning problem, read from an :class:`~abc_traj.motion.evaluation.Evaluation`.

    Each gives, for a batch of B motions, its :meth:`excess` (B,), ≥ 0 and 0 where it holds,
    relative to its limit's size, which the violation sums; its :meth:`slacks` (B, C), ≥ 0 where
    it holds and smooth in x, which a local solver linearises; and, for one motion at the dense
    check, :meth:`broken`: each limit it breaks, named, placed in time and measured.
    """

    #: ``fitness.infeasibility[].constraint`` in result.json
    name: ClassVar[str]
    #: a broken one in words, for the report and the replay panel
    description: ClassVar[str]
    #: a limit of the robot (torque, joint angle, speed), which ``Evaluation.limit_excess`` and the
    #: timing repair's dense excess count; False: of the scene (the obstacles)
    robot_limit: ClassVar[bool] = True

    @abstractmethod
    def excess(self, evaluation: Evaluation) -> np.ndarray:
        """(B,) ≥ 0: how far each motion breaks this constraint while optimising."""

    def dense_excess(self, evaluation: Evaluation) -> np.ndarray:
        """(B,) ≥ 0: how far each motion breaks it at the dense check (by default :meth:`excess`)."""
        return self.excess(evaluation)

    @abstractmethod
    def slacks(self, evaluation: Evaluation) -> np.ndarray:
        """(B, C) slack of each of its scalar constraints, ≥ 0 where kept."""

    @abstractmethod
    def broken(self, dense: Evaluation) -> list[dict]:
        """What the first motion of a dense evaluation breaks (entries of :func:`broken_constraint`)."""


class JointPeakLimit(Constraint):
    """A limit on the size of one quantity per joint at the samples (a torque, a speed): each
    limited joint's largest ``|value|`` over its limit, relative to the limit. A subclass says
    which quantity (:meth:`values`) and its unit.

    Parameters
    ----------
    limits
        (n,) the limits, in :attr:`unit`; NaN where a joint has none.
    joint_names
        The joints' names, for the report.
    """

    unit: ClassVar[str]

    def __init__(self, limits: np.ndarray, joint_names: Sequence[str]) -> None:
        self.limits = np.ascontiguousarray(limits, float)
        self.given = ~np.isnan(self.limits)
        self.joint_names = list(joint_names)

    @abstractmethod
    def values(self, evaluation: Evaluation) -> np.ndarray:
        """(B, N, n) the limited quantity at every sample."""

    def excess(self, evaluation: Evaluation) -> np.ndarray:
        limits = self.limits[self.given]
        relative = (np.abs(self.values(evaluation)[..., self.given]).max(axis=1) - limits) / limits
        return np.maximum(relative, 0.0).sum(axis=1)

    def slacks(self, evaluation: Evaluation) -> np.ndarray:
        slack = 1.0 - np.abs(self.values(evaluation)[..., self.given]) / self.limits[self.given]
        return slack.reshape(len(slack), -1)

    def broken(self, dense: Evaluation) -> list[dict]:
        t, size = dense.samples.t[0], np.abs(self.values(dense)[0])
        found = (worst_of(t, size[:, j] - limit, self.name, f"joint {self.joint_names[j]}", limit, self.unit)
                 for j, limit in enumerate(self.limits) if np.isfinite(limit))
        return [entry for entry in found if entry]


def broken_intervals(t_s: np.ndarray, over: np.ndarray, tolerance: float = 0.0) -> list[dict]:
    """The runs of samples where ``over`` (N,) is above ``tolerance``, each with its first and last
    sample time, the time of its largest ``over`` and that amount (s, s, s, the unit of ``over``)."""
    bad = np.concatenate([[False], over > tolerance, [False]])
    edges = np.flatnonzero(bad[1:] != bad[:-1]).reshape(-1, 2)  # [first, past the last) of each run
    runs = []
    for first, past in edges:
        worst = first + int(np.argmax(over[first:past]))
        runs.append({"start_s": float(t_s[first]), "end_s": float(t_s[past - 1]), "worst_s": float(t_s[worst]),
                     "amount": float(over[worst])})
    return runs


def broken_constraint(constraint: str, where: str, time_s: float, amount: float, limit: float, unit: str,
                      intervals: list[dict] | None = None) -> dict:
    """One entry of a plan's ``infeasibility``: which constraint, where, when (its worst instant)
    and by how much, with the intervals where it is broken (by default that instant alone)."""
    if intervals is None:
        intervals = [{"start_s": float(time_s), "end_s": float(time_s), "worst_s": float(time_s),
                      "amount": float(amount)}]
    return {"constraint": constraint, "where": where, "time_s": float(time_s), "amount": float(amount),
            "limit": float(limit), "unit": unit, "intervals": intervals}


def worst_of(t_s: np.ndarray, over: np.ndarray, constraint: str, where: str, limit: float, unit: str,
             tolerance: float = 0.0) -> dict | None:
    """The entry for a limit broken where ``over`` (N,) is above ``tolerance``, or None where it holds."""
    intervals = broken_intervals(t_s, over, tolerance)
    if not intervals:
        return None
    worst = max(intervals, key=lambda run: run["amount"])
    return broken_constraint(constraint, where, worst["worst_s"], worst["amount"], limit, unit, intervals)

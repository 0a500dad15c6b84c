"""The base of every constraint: from one definition, its share of the violation, its slacks for a
local solver and what it breaks at the dense check (docs/METHOD.md §4)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ..evaluation import Evaluation

__all__ = ["Constraint", "broken_constraint", "broken_intervals", "worst_of"]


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

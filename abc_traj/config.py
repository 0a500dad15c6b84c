"""The defaults of a plan, in one place: :data:`DEFAULTS`, a :class:`PlanConfig`.

The planning problem (:class:`~abc_traj.planning.problem.PlanningProblem`), the planner
(:func:`~abc_traj.planning.planner.plan`), the command line (its defaults and their help), the batch
runner, the experiments and the scripts take their defaults from here; the docs quote them. The
paper's colony and budget are defined here and are the bee colony's own defaults
(:mod:`abc_traj.optimize.abc` imports them); the default planner's colony is one of its tuned settings
(:data:`abc_traj.planning.hybrid.HYBRID`). This module imports nothing of the library.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PlanConfig", "DEFAULTS", "DEFAULT_COLONY_SIZE", "DEFAULT_MAX_EVALS"]

#: Evaluation budget used when neither ``max_iter`` nor ``max_evals`` is given
#: (the paper's budget: about 2000 cycles of a colony of 10).
DEFAULT_MAX_EVALS = 20000
#: Bees of the colony when none is given (the paper's colony, SN = 5 food sources).
DEFAULT_COLONY_SIZE = 10


@dataclass(frozen=True)
class PlanConfig:
    """Settings of a plan (SI units; the paper's where it gives them)."""

    via_points: int = 1  # via points between start and goal
    samples_per_segment: int = 50  # K: samples per trajectory segment for the cost
    margin_m: float = 0.01  # safety margin by which every obstacle grows while optimising
    joint_margin_rad: float = 0.01  # joint limits kept this far inside at the samples (docs/METHOD.md §4)
    link_radius: str = "urdf"  # links as capsules of their URDF collision geometry; "none": lines (docs/METHOD.md §3)
    method: str = "hybrid"  # the default planner; "paper" is the paper's plain ABC
    paper_colony_size: int = DEFAULT_COLONY_SIZE  # bees of the paper's ABC (SN = 5 food sources)
    max_evals: int = DEFAULT_MAX_EVALS  # evaluation budget of a plan
    seed: int = 0  # seed of every random choice


DEFAULTS = PlanConfig()

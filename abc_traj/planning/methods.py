"""Every method a user can ask for by name, in one place, with its :func:`abc_traj.planning.planner.plan`
keyword arguments.

The names are the bee colony's presets (:data:`PRESETS`: the planner's default ``hybrid``, the
paper's ABC ``paper`` and named variants of it) and every optimiser registered in
:mod:`abc_traj.optimize.registry` (``scipy DE``, ``CMA-ES``, ...), which minimises the paper's penalised
fitness. :func:`abc_traj.planning.planner.plan` checks its ``method`` here, the command line's ``--method``
and ``abc-traj batch --methods`` offer :func:`names`, and :mod:`abc_traj_studies.experiments` builds its
variants of the paper's ABC from the presets.
"""

from __future__ import annotations

from typing import Any

from ..optimize import registry as optimisers

__all__ = ["COLONY_METHODS", "PRESETS", "names", "plan_arguments", "runs_colony", "requirement"]

COLONY_METHODS = ("hybrid", "paper")  # plan()'s own bee colony methods; they take colony_size and limit

PRESETS: dict[str, dict[str, Any]] = {
    "hybrid": {"method": "hybrid"},  # the planner's default
    "paper": {"method": "paper"},  # the paper's ABC: penalty fitness, batch update, no polish
    "feasibility": {"method": "paper", "mode": "feasibility"},  # the paper's ABC under Deb's rules
    "polish": {"method": "paper", "polish": True},  # its last 10 % of the budget on a Nelder-Mead
    "sequential": {"method": "paper", "update": "sequential"},  # its bees updated one at a time
}


def names() -> list[str]:
    """Every method by name: the presets, then the registered optimisers."""
    return [*PRESETS, *(name for name in optimisers.names() if name not in PRESETS)]


def plan_arguments(name: str) -> dict[str, Any]:
    """The keyword arguments of :func:`abc_traj.planning.planner.plan` that the method ``name`` stands for
    (``method`` among them, a bee colony method or a registered optimiser); a ValueError naming
    every method for an unknown one."""
    if name in PRESETS:
        return dict(PRESETS[name])
    if name in optimisers.names():
        return {"method": name}
    raise ValueError(f"unknown method {name!r}; choose from {', '.join(names())}")


def runs_colony(name: str) -> bool:
    """Whether the method ``name`` is one of the bee colonies (its colony size can be chosen)."""
    return plan_arguments(name)["method"] in COLONY_METHODS


def requirement(name: str) -> str | None:
    """The optional Python module the method ``name`` needs and that is not installed, or None."""
    method = plan_arguments(name)["method"]
    return None if method in COLONY_METHODS or method in optimisers.available() else optimisers.requirement(method)

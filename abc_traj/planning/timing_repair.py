"""The timing repair: slow a plan down just enough that the dense re-check keeps every torque
limit (docs/METHOD.md §6, step 3)."""

from __future__ import annotations

import numpy as np

from .problem import DENSE_FACTOR, SEGMENT_TIME_BOUNDS_S, PlanningProblem

__all__ = ["stretch_timing"]


def stretch_timing(problem: PlanningProblem, x: np.ndarray, max_evals: int) -> tuple[np.ndarray, float, int]:
    """Slow the plan ``x`` down just enough that the dense re-check keeps every torque limit.

    Torques from velocities and accelerations shrink as the timing stretches (the path stays
    the same, see :meth:`PlanningProblem.time_scaled`); gravity's share does not. Scales are
    tried in batches of 8 at the dense check, each candidate counted as ``DENSE_FACTOR``
    evaluations, within ``max_evals``: first spread from 1.0001 to the slowest timing the
    bounds allow, then between the last scale that failed and the first that held. Returns
    (x, scale, evaluations): the smallest scale found that holds, or the input with scale 1
    where none is needed or none holds.
    """
    if max_evals < DENSE_FACTOR or problem.dense_excess(x)[0] == 0:
        return x, 1.0, min(DENSE_FACTOR, max_evals)
    nfev, batch = DENSE_FACTOR, 8
    times = problem.split(np.atleast_2d(x))[2][0]
    slowest = SEGMENT_TIME_BOUNDS_S[1] / times.max()
    if slowest <= 1.0:
        return x, 1.0, nfev
    failed, held = 1.0, None
    scales = 1.0 + np.geomspace(1e-4, max(slowest - 1.0, 1e-4), batch)
    while nfev + DENSE_FACTOR * batch <= max_evals:
        holds = problem.dense_excess(problem.time_scaled(x, scales)) == 0
        nfev += DENSE_FACTOR * batch
        if not holds.any() and held is None:
            break  # not even the slowest timing within the bounds holds
        first = int(np.argmax(holds)) if holds.any() else batch
        if first < batch:
            held = scales[first]
        if first > 0:
            failed = scales[first - 1]
        scales = np.linspace(failed, held, batch + 2)[1:-1]
    if held is None:
        return x, 1.0, nfev
    return problem.time_scaled(x, [held])[0], float(held), nfev

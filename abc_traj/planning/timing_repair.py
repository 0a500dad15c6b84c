"""The timing repair: slow a plan down just enough that the dense re-check keeps every torque and
velocity limit (docs/METHOD.md §6, step 3)."""

from __future__ import annotations

import numpy as np

from ..motion.decision import SEGMENT_TIME_BOUNDS_S
from .problem import DENSE_FACTOR, PlanningProblem

__all__ = ["stretch_timing"]


def stretch_timing(problem: PlanningProblem, x: np.ndarray, max_evals: int) -> tuple[np.ndarray, float, int]:
    """Slow the plan ``x`` down just enough that the dense re-check keeps every torque and
    velocity limit.

    Velocities shrink as 1/s when the timing stretches by s (the path stays the same, see
    :meth:`PlanningProblem.time_scaled`), and so do the torques from velocities and
    accelerations; gravity's share does not. Scales are tried in batches of up to 8 at the dense
    check (fewer where the budget left is smaller), each candidate counted as ``DENSE_FACTOR``
    evaluations, within ``max_evals``: first spread from 1.0001 to the slowest timing the
    bounds allow, then between the last scale that failed and the first that held. Returns
    (x, scale, evaluations): the smallest scale found that holds, or the input with scale 1
    where none is needed or none holds.
    """
    if max_evals < DENSE_FACTOR or problem.dense_excess(x)[0] == 0:
        return x, 1.0, min(DENSE_FACTOR, max_evals)
    nfev = DENSE_FACTOR
    batch = min(8, (max_evals - nfev) // DENSE_FACTOR)
    times = problem.split(np.atleast_2d(x))[2][0]
    slowest = SEGMENT_TIME_BOUNDS_S[1] / times.max()
    if slowest <= 1.0 or batch < 1:
        return x, 1.0, nfev
    failed, held = 1.0, None
    # from just above 1 to the slowest timing (the slowest alone where one scale is all there is)
    spread = np.geomspace(1e-4, max(slowest - 1.0, 1e-4), batch) if batch > 1 else np.array([slowest - 1.0])
    scales = 1.0 + spread
    while batch >= 1:
        holds = problem.dense_excess(problem.time_scaled(x, scales)) == 0
        nfev += DENSE_FACTOR * batch
        if not holds.any() and held is None:
            break  # not even the slowest timing within the bounds holds
        first = int(np.argmax(holds)) if holds.any() else batch
        if first < batch:
            held = scales[first]
        if first > 0:
            failed = scales[first - 1]
        batch = min(8, (max_evals - nfev) // DENSE_FACTOR)
        scales = np.linspace(failed, held, batch + 2)[1:-1]
    if held is None:
        return x, 1.0, nfev
    return problem.time_scaled(x, [held])[0], float(held), nfev

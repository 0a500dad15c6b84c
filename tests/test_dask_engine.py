"""The Dask engine: every task's outcome once, with its result or its error."""

import math

from abc_traj.batch.dask_engine import map_tasks


def test_engine_yields_every_task_once_with_its_result_or_error():
    outcomes = sorted(map_tasks(math.sqrt, [4.0, -1.0, 9.0], workers=2), key=lambda o: o[0])
    assert [(i, r) for i, r, e in outcomes] == [(0, 2.0), (1, None), (2, 3.0)]
    assert isinstance(outcomes[1][2], ValueError) and outcomes[0][2] is None
    assert list(map_tasks(math.sqrt, [])) == []

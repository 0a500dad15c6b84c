"""Many plans on Dask (``abc-traj batch``).

runner       The task list and the run: :func:`run_batch`, :func:`tasks_from_csv`, the table of plans.
dask_engine  Independent tasks on a Dask cluster, each outcome once.
"""

from .runner import (
    BadBatchInput,
    BatchSummary,
    PlanTask,
    expand,
    map_tasks,
    plan_task,
    read_table,
    run_batch,
    tasks_from_csv,
)

__all__ = [
    "PlanTask",
    "BatchSummary",
    "BadBatchInput",
    "map_tasks",
    "plan_task",
    "expand",
    "tasks_from_csv",
    "run_batch",
    "read_table",
]

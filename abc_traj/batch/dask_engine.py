"""The Dask engine: independent tasks run on ``dask.distributed``, each outcome yielded once.

:func:`map_tasks` sends the tasks to an embedded ``LocalCluster`` of single-threaded worker
processes by default, or to an existing cluster given by its scheduler address, and yields each
task's outcome as it finishes; a worker that dies takes no result with it, because the scheduler
runs its unfinished tasks again elsewhere. :mod:`abc_traj.batch` (many plans, ``abc-traj
batch``) and the paper's experiments (:mod:`abc_traj_studies.experiments`) both run on it.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

__all__ = ["BadBatchInput", "map_tasks"]


class BadBatchInput(ValueError):
    """A task list or option that cannot be run (the message is one sentence)."""


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int):
    """A dask client: on the cluster at ``scheduler``, or on an embedded LocalCluster."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise BadBatchInput(f"cannot reach the dask scheduler at {scheduler}: {exc}") from None
        with client:
            yield client
        return
    # One thread per worker process: a plan is single-threaded numpy and Pinocchio work, and the
    # GIL would serialise threads of one process.
    # The embedded scheduler logs into this process; its start and stop are not news here.
    logger = logging.getLogger("distributed")
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR)
        with cluster, Client(cluster, set_as_default=False) as client:
            yield client
    finally:
        logger.setLevel(level)


def map_tasks(
    function: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    on_start: Callable[[Any], object] | None = None,
) -> Iterator[tuple[int, Any, BaseException | None]]:
    """Run ``function(task)`` for every task on Dask; yield (index, result, error) as each ends.

    Each index is yielded exactly once: with its result and ``None``, or with ``None`` and the
    exception (raised by the function, or the scheduler's ``KilledWorker`` when workers running
    it died too often). ``scheduler`` is the address of a running scheduler (``tcp://HOST:PORT``);
    without it an embedded LocalCluster with ``workers`` processes (default: the cores) is started
    and stopped. ``on_start`` receives the client just before the tasks are submitted. ``function`` and the
    tasks must be importable and picklable where the workers run.
    """
    if not tasks:
        return
    from distributed import as_completed

    workers = max(1, min(workers or os.cpu_count() or 1, len(tasks)))
    with _client(scheduler, workers) as client:
        if on_start is not None:
            on_start(client)
        # pure=False: two equal tasks are two plans, each with its own key.
        futures = client.map(function, list(tasks), pure=False)
        index_of = {future.key: i for i, future in enumerate(futures)}
        done: set[int] = set()
        # with_results: as_completed itself waits for each result, also when the worker holding
        # it died first and the scheduler computes it again (the future passes through "lost").
        for future, result in as_completed(futures, loop=client.loop, with_results=True, raise_errors=False):
            i = index_of[future.key]
            if i in done:
                continue
            done.add(i)
            if future.status == "error":
                yield i, None, future.exception()
            elif future.cancelled():
                yield i, None, RuntimeError("the scheduler cancelled the task")
            else:
                yield i, result, None
            future.release()

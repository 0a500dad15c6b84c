"""The Dask engine: independent tasks run on ``dask.distributed``, each outcome yielded once.

:func:`map_tasks` sends the tasks to an embedded ``LocalCluster`` of single-threaded worker
processes by default, or to an existing cluster given by its scheduler address, and yields each
task's outcome as it finishes; a worker that dies takes no result with it, because the scheduler
runs its unfinished tasks again elsewhere. :mod:`abc_traj.batch` (many plans, ``abc-traj
batch``) and the paper's experiments (:mod:`abc_traj_studies.experiments`) both run on it.
:class:`Attempts` counts the workers lost and the tasks run again, and the time lost with them.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import os
import socket
import uuid
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from typing import Any
from urllib.parse import urlsplit

from ..io.outputs import SignalGuard

__all__ = ["BadBatchInput", "Attempts", "scheduler_address", "map_tasks"]

SCHEMES = ("tcp", "tls", "ws", "wss")  # distributed's schemes that reach another process over TCP
CONNECT_TIMEOUT_S = 10
ATTEMPTS_TOPIC = "abc-traj-attempt"  # the event each task's attempt logs as it starts


class BadBatchInput(ValueError):
    """A task list or option that cannot be run (the message is one sentence)."""


def scheduler_address(text: str) -> tuple[str, int]:
    """The host and port of a scheduler address ``tcp://HOST:PORT`` (or tls://, ws://, wss://; no
    scheme means tcp, as for dask); BadBatchInput with one sentence on anything else."""
    scheme, sep, rest = text.strip().partition("://")
    if not sep:
        scheme, rest = "tcp", text.strip()
    if scheme not in SCHEMES:
        raise BadBatchInput(f"the scheduler address {text!r} must start with {', '.join(s + '://' for s in SCHEMES)}")
    parts = urlsplit(f"//{rest}")
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None or port < 1 or parts.path or parts.query or parts.fragment:
        raise BadBatchInput(f"the scheduler address {text!r} is not {scheme}://HOST:PORT with a port from 1 to 65535")
    return parts.hostname, port


def _reachable(scheduler: str) -> None:
    """BadBatchInput unless something listens at the scheduler's address (seen at once, where dask
    would try again until its timeout)."""
    host, port = scheduler_address(scheduler)
    try:
        socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise BadBatchInput(f"cannot reach the dask scheduler at {scheduler}: {exc.strerror or exc}") from None


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int):
    """A dask client: on the cluster at ``scheduler``, or on an embedded LocalCluster.

    Ctrl-C or SIGTERM while either starts is held until it has (a cluster stopped half-started
    fails its own clean-up at exit, with a traceback), then raised as ``Interrupted``."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        _reachable(scheduler)
        try:
            with SignalGuard() as guard:
                client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise BadBatchInput(f"cannot reach the dask scheduler at {scheduler}: {exc}") from None
        with client:
            guard.check()
            yield client
        return
    # One thread per worker process: a plan is single-threaded numpy and Pinocchio work, and the
    # GIL would serialise threads of one process.
    # The embedded scheduler logs into this process; its start and stop are not news here.
    logger = logging.getLogger("distributed")
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        with SignalGuard() as guard:
            # no dashboard; its HTTP server (health checks) on a free port, so that a dask cluster
            # of the user's on 8787 brings no warning about a port in use
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                                   scheduler_kwargs={"dashboard": False}, silence_logs=logging.ERROR)
        with cluster:
            guard.check()
            with Client(cluster, set_as_default=False) as client:
                yield client
    finally:
        logger.setLevel(level)


class Attempts:
    """What the workers that died cost a :func:`map_tasks` run: the workers lost (removed from the
    cluster without being closed), the attempts of tasks after their first, and each task's time
    lost, from the start of an attempt to the loss of its worker (on the scheduler's clock).

    It reads the scheduler's events: each attempt logs its start (:data:`ATTEMPTS_TOPIC`), and the
    scheduler logs every worker it removes."""

    def __init__(self) -> None:  # noqa: D107
        self.lost_workers = 0  # any worker of the cluster, while the tasks ran: each costs its tasks
        self._keys: list[str] = []
        self._ours: set[str] = set()  # a shared scheduler reports other clients' tasks too
        self._starts: dict[str, int] = defaultdict(int)
        self._running: dict[str, dict[str, float]] = defaultdict(dict)  # worker → key → start time
        self._lost_s: dict[str, float] = defaultdict(float)

    @property
    def retries(self) -> int:
        """Attempts after the first of each task: each is a task run again after a lost worker."""
        return sum(max(0, count - 1) for count in self._starts.values())

    def lost_time_s(self, index: int) -> float:
        """The time (s) that task ``index`` ran in attempts whose worker was lost."""
        return self._lost_s.get(self._keys[index], 0.0) if index < len(self._keys) else 0.0

    def _watch(self, client, keys: list[str]) -> None:
        """Follow the events of the tasks ``keys`` (in task order), from before they are submitted."""
        self._keys, self._ours = keys, set(keys)
        client.subscribe_topic(ATTEMPTS_TOPIC, self._on_attempt)
        client.subscribe_topic("all", self._on_cluster_event)

    def _unwatch(self, client) -> None:
        for topic in (ATTEMPTS_TOPIC, "all"):
            client.unsubscribe_topic(topic)

    def _on_attempt(self, event: tuple[float, dict]) -> None:
        started, message = event
        if message.get("key") not in self._ours:
            return
        self._starts[message["key"]] += 1
        self._running[message["worker"]][message["key"]] = started

    def _on_cluster_event(self, event: tuple[float, dict]) -> None:
        removed, message = event
        if not isinstance(message, dict) or message.get("action") != "remove-worker":
            return
        running = self._running.pop(message.get("worker"), {})
        if message.get("expected"):  # closed on purpose: nothing was lost
            return
        self.lost_workers += 1
        processing = set(message.get("processing-tasks") or ())  # the attempts it took with it; the rest ended
        for key, started in running.items():
            if key in processing:
                self._lost_s[key] += max(0.0, removed - started)


def _attempt(function: Callable[[Any], Any], task: Any) -> Any:
    """``function(task)`` on a worker, after logging the attempt's start for :class:`Attempts`."""
    from distributed import get_worker

    worker = get_worker()
    worker.log_event(ATTEMPTS_TOPIC, {"key": str(worker.get_current_task()), "worker": worker.address})
    return function(task)


def map_tasks(
    function: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    on_start: Callable[[Any], object] | None = None,
    attempts: Attempts | None = None,
) -> Iterator[tuple[int, Any, BaseException | None]]:
    """Run ``function(task)`` for every task on Dask; yield (index, result, error) as each ends.

    Each index is yielded exactly once: with its result and ``None``, or with ``None`` and the
    exception (raised by the function, or the scheduler's ``KilledWorker`` when workers running
    it died too often). ``scheduler`` is the address of a running scheduler (``tcp://HOST:PORT``);
    without it an embedded LocalCluster with ``workers`` processes (default: the cores) is started
    and stopped. ``on_start`` receives the client just before the tasks are submitted; ``attempts``
    counts what lost workers cost. ``function`` and the tasks must be importable and picklable where
    the workers run.
    """
    if not tasks:
        return
    from dask.utils import funcname

    workers = max(1, min(workers or os.cpu_count() or 1, len(tasks)))
    with _client(scheduler, workers) as client:
        if on_start is not None:
            on_start(client)
        # A key of its own for each task: two equal tasks are two plans.
        keys = [f"{funcname(function)}-{uuid.uuid4().hex}" for _ in tasks]
        if attempts is not None:
            attempts._watch(client, keys)
        try:
            yield from _outcomes(client, client.map(functools.partial(_attempt, function), list(tasks), key=keys))
        finally:
            if attempts is not None:  # before the client closes: the scheduler would write to a closed comm
                attempts._unwatch(client)


def _outcomes(client, futures: list) -> Iterator[tuple[int, Any, BaseException | None]]:
    """(index, result, error) of each future, once, as it ends."""
    from distributed import as_completed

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

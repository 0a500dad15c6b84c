"""The Dask engine: every task's outcome once, with its result or its error; lost workers, the
tasks run again and the time lost counted; scheduler addresses checked before any is used."""

import math
import os
import signal
import socket
import sys
import time
import warnings
from pathlib import Path

import pytest

from abc_traj.batch.dask_engine import Attempts, BadBatchInput, map_tasks, scheduler_address


def test_engine_yields_every_task_once_with_its_result_or_error():
    attempts = Attempts()
    outcomes = sorted(map_tasks(math.sqrt, [4.0, -1.0, 9.0], workers=2, attempts=attempts), key=lambda o: o[0])
    assert [(i, r) for i, r, e in outcomes] == [(0, 2.0), (1, None), (2, 3.0)]
    assert isinstance(outcomes[1][2], ValueError) and outcomes[0][2] is None
    assert list(map_tasks(math.sqrt, [])) == []
    assert (attempts.lost_workers, attempts.retries, attempts.lost_time_s(0)) == (0, 0, 0.0)


def test_the_embedded_cluster_leaves_the_dashboard_port_of_another_cluster_alone():
    held = socket.socket()
    try:
        held.bind(("", 8787))  # as a dask cluster of the user's would hold it (or something else already does)
        held.listen()
    except OSError:
        pass
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # dask warns when the port it wants is in use
            assert [r for _, r, _ in map_tasks(math.sqrt, [4.0], workers=1)] == [2.0]
    finally:
        held.close()


def die_once(marker: str) -> str:
    """Kill this worker (SIGKILL, no goodbye) a second into the first attempt; return on the next."""
    if not Path(marker).exists():
        Path(marker).write_text("")
        time.sleep(1.0)
        os.kill(os.getpid(), signal.SIGKILL)
    return "done"


@pytest.mark.slow
def test_a_lost_worker_its_retry_and_the_time_lost_are_counted(tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers need not import the tests
    attempts = Attempts()
    outcomes = list(map_tasks(die_once, [str(tmp_path / "died"), str(tmp_path / "other")], workers=1,
                              attempts=attempts))
    assert sorted(r for _, r, _ in outcomes) == ["done", "done"]
    assert (attempts.lost_workers, attempts.retries) == (2, 2)  # each task killed its worker once
    assert 1.0 <= attempts.lost_time_s(0) < 30 and 1.0 <= attempts.lost_time_s(1) < 30


@pytest.mark.parametrize("address, message", [
    ("tcp://127.0.0.1:99999", "with a port from 1 to 65535"),
    ("tcp://127.0.0.1:0", "with a port from 1 to 65535"),
    ("bogus", "is not tcp://HOST:PORT"),
    ("", "is not tcp://HOST:PORT"),
    ("http://127.0.0.1:8786", "must start with tcp://, tls://, ws://, wss://"),
    ("tcp://127.0.0.1:8786/path", "is not tcp://HOST:PORT"),
])
def test_malformed_scheduler_addresses_are_refused_in_one_sentence(address, message):
    with pytest.raises(BadBatchInput, match=message):
        scheduler_address(address)


def test_an_address_nothing_listens_at_is_refused_at_once():
    assert scheduler_address("tcp://[::1]:8786") == ("::1", 8786) and scheduler_address("host:1") == ("host", 1)
    started = time.monotonic()
    refused = r"^cannot reach the dask scheduler at tcp://127.0.0.1:1: Connection refused$"
    with pytest.raises(BadBatchInput, match=refused):
        list(map_tasks(math.sqrt, [1.0], scheduler="tcp://127.0.0.1:1"))
    assert time.monotonic() - started < 5  # not dask's own wait until its timeout

"""Strict JSON, the signal guard and writing a result folder all or nothing (in-process)."""

import json
import os
import signal

import numpy as np
import pytest

from abc_traj.inputs import BadInput
from abc_traj.outputs import Interrupted, SignalGuard, check_output_folder, strict_json, write_folder


def strict_load(text: str):
    def refuse(token):
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def test_strict_json_writes_null_for_values_that_are_not_finite():
    document = {"f": float("inf"), "x": np.array([1.0, np.nan, -np.inf]), "n": np.int64(3), "ok": np.bool_(True)}
    text = strict_json(document)
    assert "Infinity" not in text and "NaN" not in text
    assert strict_load(text) == {"f": None, "x": [1.0, None, None], "n": 3, "ok": True}


def test_a_held_signal_waits_for_the_block_and_later_ones_are_ignored_once_dealt_with():
    order = []
    with SignalGuard() as guard:
        with pytest.raises(Interrupted) as caught:
            with guard.held():
                os.kill(os.getpid(), signal.SIGTERM)
                order.append("block finished")
        guard.ignore_further()
        os.kill(os.getpid(), signal.SIGINT)  # the clean-up after the first signal is not interrupted
        order.append("after a second signal")
    assert caught.value.signum == signal.SIGTERM and caught.value.exit_code == 143
    assert order == ["block finished", "after a second signal"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_released_raises_at_once_inside_a_held_block():
    with SignalGuard() as guard:
        with pytest.raises(Interrupted) as caught, guard.held(), guard.released():
            os.kill(os.getpid(), signal.SIGINT)
            pytest.fail("the signal did not interrupt the released block")
    assert caught.value.exit_code == 130


def test_a_signal_swallowed_by_a_finaliser_is_raised_at_the_next_check(capfd):
    import weakref

    class Thing:
        pass

    with SignalGuard() as guard:
        thing = Thing()
        weakref.finalize(thing, os.kill, os.getpid(), signal.SIGTERM)
        hook = weakref.ref(thing, lambda _: [os.getpid() for _ in range(10_000)])  # Python code runs in it
        del thing  # the signal arrives while the finaliser runs; Python swallows what it raises
        with pytest.raises(Interrupted) as caught:
            for _ in range(10_000):
                guard.check()
            pytest.fail("the pending signal was lost")
        guard.ignore_further()
    assert caught.value.signum == signal.SIGTERM
    assert hook() is None
    assert "Exception ignored" not in capfd.readouterr().err


def earlier_result(out):
    out.mkdir()
    (out / "result.json").write_text('{"earlier": true}')
    (out / "notes.txt").write_text("the user's own file")


@pytest.mark.parametrize("exists", [False, True])
def test_write_folder_puts_the_whole_set_in_place_and_leaves_no_staging(tmp_path, exists):
    out = tmp_path / "out"
    if exists:
        earlier_result(out)

    def fill(staging):
        (staging / "result.json").write_text('{"new": true}')
        (staging / "trajectory.csv").write_text("t_s\n0\n")

    written = []
    with SignalGuard() as guard:
        write_folder(out, fill, guard, written)
    assert sorted(p.name for p in written) == ["result.json", "trajectory.csv"]
    assert json.loads((out / "result.json").read_text()) == {"new": True}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    expected = {"result.json", "trajectory.csv"} | ({"notes.txt"} if exists else set())
    assert {p.name for p in out.iterdir()} == expected


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_filling_keeps_the_earlier_result_and_removes_staging(tmp_path, signum):
    out = tmp_path / "out"
    earlier_result(out)

    def fill(staging):
        (staging / "result.json").write_text('{"half": ')
        os.kill(os.getpid(), signum)
        (staging / "trajectory.csv").write_text("never")

    written = []
    with SignalGuard() as guard, pytest.raises(Interrupted):
        write_folder(out, fill, guard, written)
    assert written == []
    assert (out / "result.json").read_text() == '{"earlier": true}'
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "result.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_output_folder_problems_are_one_sentence(tmp_path):
    (tmp_path / "file").write_text("x")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    cases = {
        tmp_path / "file": "exists and is not a folder",
        tmp_path / "file" / "out": "does not exist",
        tmp_path / "missing" / "out": "does not exist",
        tmp_path / "dangling": "symbolic link to",
        tmp_path / "loop" / "out": "cannot",
        tmp_path / ("x" * 300): "cannot write",
    }
    for out, message in cases.items():
        with pytest.raises(BadInput, match=message) as refused:
            check_output_folder(out)
        assert "\n" not in str(refused.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling", "file", "loop"]
    check_output_folder(tmp_path / "new")  # fine, and leaves nothing behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling", "file", "loop"]

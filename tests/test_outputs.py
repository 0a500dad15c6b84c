"""Strict JSON, the signal guard and writing a result folder all or nothing (in-process)."""

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest

from abc_traj.io.inputs import BadInput
from abc_traj.io.outputs import (
    Interrupted,
    OutputFolderError,
    SignalGuard,
    TerminalOutput,
    atomic_path,
    check_output_folder,
    strict_json,
    write_csv,
    write_folder,
    write_json,
    write_samples_csv,
    write_text,
)


def strict_load(text: str):
    def refuse(token):
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def test_strict_json_writes_null_for_values_that_are_not_finite():
    document = {"f": float("inf"), "x": np.array([1.0, np.nan, -np.inf]), "n": np.int64(3), "ok": np.bool_(True)}
    text = strict_json(document)
    assert "Infinity" not in text and "NaN" not in text
    assert strict_load(text) == {"f": None, "x": [1.0, None, None], "n": 3, "ok": True}


def test_a_signal_is_raised_at_the_next_check_and_never_in_between(default_signals):
    order = []
    with SignalGuard() as guard:
        os.kill(os.getpid(), signal.SIGTERM)
        order.append("work goes on")  # e.g. moving the finished files into place
        os.kill(os.getpid(), signal.SIGINT)
        with pytest.raises(Interrupted) as caught:
            guard.check()
    assert order == ["work goes on"]
    assert caught.value.signum == signal.SIGTERM and caught.value.exit_code == 143
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_a_signal_that_was_ignored_stays_ignored(default_signals):
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # as in a shell script's background job
    with SignalGuard() as guard:
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        os.kill(os.getpid(), signal.SIGINT)
        guard.check()  # nothing recorded
        os.kill(os.getpid(), signal.SIGTERM)  # still handled
        with pytest.raises(Interrupted) as caught:
            guard.check()
    assert caught.value.signum == signal.SIGTERM
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_sighup_is_handled_as_sigterm_and_ignored_when_it_was(default_signals):
    with SignalGuard() as guard:
        os.kill(os.getpid(), signal.SIGHUP)  # the terminal closed
        with pytest.raises(Interrupted) as caught:
            guard.check()
    assert caught.value.exit_code == 129 and str(caught.value) == "SIGHUP"
    assert signal.getsignal(signal.SIGHUP) is signal.SIG_DFL
    signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as under nohup
    with SignalGuard() as guard:
        os.kill(os.getpid(), signal.SIGHUP)
        guard.check()
    assert guard.received is None


def test_inside_raising_the_first_signal_raises_at_once_and_a_second_is_only_recorded(default_signals):
    cleaned_up = False
    with SignalGuard() as guard:
        with guard.raising():
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                pytest.fail("SIGTERM did not raise")
            except KeyboardInterrupt:  # e.g. the live server stopping
                os.kill(os.getpid(), signal.SIGINT)  # recorded only: the cleaning up goes on
                cleaned_up = True
        assert cleaned_up and guard.received == signal.SIGTERM
        with pytest.raises(KeyboardInterrupt), guard.raising():  # a signal received before: at once
            pytest.fail("not raised on entry")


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

    written = write_folder(out, fill)
    assert sorted(p.name for p in written) == ["result.json", "trajectory.csv"]
    assert json.loads((out / "result.json").read_text()) == {"new": True}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    expected = {"result.json", "trajectory.csv"} | ({"notes.txt"} if exists else set())
    assert {p.name for p in out.iterdir()} == expected


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_filling_keeps_the_earlier_result_and_removes_staging(tmp_path, signum, default_signals):
    out = tmp_path / "out"
    earlier_result(out)

    def fill(staging, guard):
        (staging / "result.json").write_text('{"half": ')
        os.kill(os.getpid(), signum)
        (staging / "trajectory.csv").write_text("half")
        guard.check()  # the signal ends the write here
        pytest.fail("not interrupted")

    with SignalGuard() as guard, pytest.raises(Interrupted):
        write_folder(out, lambda staging: fill(staging, guard))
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


def test_a_file_is_replaced_whole_or_left_as_it_was(tmp_path):
    target = tmp_path / "page.html"
    write_text(target, "earlier")
    with pytest.raises(RuntimeError), atomic_path(target) as temporary:
        temporary.write_text("half of the new")
        raise RuntimeError("the writer failed")
    assert target.read_text() == "earlier" and [p.name for p in tmp_path.iterdir()] == ["page.html"]
    with atomic_path(target) as temporary:
        assert temporary.parent == tmp_path and temporary.suffix == ".html" and not temporary.exists()
        temporary.write_text("new")
        assert target.read_text() == "earlier"  # until the block ends
    assert target.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["page.html"]


def test_written_files_have_the_usual_permissions_and_their_folder_is_made(tmp_path):
    umask = os.umask(0o022)
    try:
        path = write_text(tmp_path / "new" / "folder" / "notes.txt", "a\r\nb\n")
    finally:
        os.umask(umask)
    assert path.read_bytes() == b"a\r\nb\n"  # UTF-8, line ends as given
    assert path.stat().st_mode & 0o777 == 0o644  # not the 0o600 of a private temporary file


def test_json_documents_are_strict_and_tables_keep_empty_cells(tmp_path):
    write_json(tmp_path / "result.json", {"f": float("nan"), "x": np.array([1.5, 2.0])})
    assert strict_load((tmp_path / "result.json").read_text()) == {"f": None, "x": [1.5, 2.0]}
    write_csv(tmp_path / "table.csv", ["a", "b"], [[1, None], ["x y", 2.5]])
    assert (tmp_path / "table.csv").read_bytes() == b"a,b\r\n1,\r\nx y,2.5\r\n"


def test_samples_are_one_row_each_with_every_column_named_with_its_unit(tmp_path):
    t = [0.0, 0.5]
    q, qd, qdd, tau = ([[1 / 3, -2.0], [k, 1e-12]] for k in (1.0, 2.0, 3.0, 4.0))
    tip = np.array([[0.25, -0.5], [0.125, 0.0]])
    write_samples_csv(tmp_path / "samples.csv", ["shoulder", "elbow"], t, q, qd, qdd, tau, tip)
    header, first, second = (tmp_path / "samples.csv").read_text().splitlines()
    assert header == ("t_s,q_shoulder_rad,q_elbow_rad,qd_shoulder_rad_s,qd_elbow_rad_s,qdd_shoulder_rad_s2,"
                      "qdd_elbow_rad_s2,tau_shoulder_Nm,tau_elbow_Nm,tip_x_m,tip_y_m")
    assert first == "0," + ",".join(["0.3333333333,-2"] * 4) + ",0.25,-0.5"  # 10 significant digits
    assert second == "0.5,1,1e-12,2,1e-12,3,1e-12,4,1e-12,0.125,0"
    with pytest.raises(ValueError):  # one row per sample in every quantity
        write_samples_csv(tmp_path / "bad.csv", ["a"], [0.0], [[1.0], [2.0]], [[0.0]], [[0.0]], [[0.0]], [[0, 0]])
    assert not (tmp_path / "bad.csv").exists()


# ------------------------------------------------------------------ a swap that fails part way
NEW_FILES = {"result.json": '{"new": true}', "torques.png": "new figure", "trajectory.csv": "t_s\nnew\n"}


def fill_new(staging):
    for name, text in NEW_FILES.items():
        (staging / name).write_text(text)


def earlier_run(out):
    """--out holding an earlier run's files of the same names and a file of the user's."""
    out.mkdir()
    for name in NEW_FILES:
        (out / name).write_text(f"earlier {name}")
    (out / "notes.txt").write_text("the user's own file")
    return snapshot(out)


def snapshot(folder):
    return {str(p.relative_to(folder)): p.read_text() if p.is_file() else None for p in sorted(folder.rglob("*"))}


def test_an_earlier_entry_that_is_a_folder_is_replaced_with_the_rest(tmp_path):
    out = tmp_path / "out"
    earlier_run(out)
    (out / "torques.png").unlink()
    (out / "torques.png").mkdir()  # where a result file goes
    (out / "torques.png" / "inside").write_text("x")
    write_folder(out, fill_new)
    assert {name: (out / name).read_text() for name in NEW_FILES} == NEW_FILES
    assert (out / "notes.txt").read_text() == "the user's own file"
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", *sorted(NEW_FILES)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@contextlib.contextmanager
def immutable(path, monkeypatch):
    """``path`` cannot be renamed or replaced: chattr +i where it works (root on ext4, tmpfs...),
    else os.rename and os.replace fail for it as they would."""
    if shutil.which("chattr") and subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode == 0:
        try:
            yield
        finally:
            subprocess.run(["chattr", "-i", str(path)], check=True)
        return
    for name in ("rename", "replace"):
        real = getattr(os, name)

        def refuse(source, target, *args, real=real, **kwargs):
            if os.fspath(source) == os.fspath(path) or os.fspath(target) == os.fspath(path):
                raise PermissionError(1, "Operation not permitted", os.fspath(path))
            return real(source, target, *args, **kwargs)

        monkeypatch.setattr(os, name, refuse)
    yield


def test_an_earlier_folder_that_cannot_be_removed_is_named_and_the_new_result_is_complete(tmp_path, monkeypatch):
    out = tmp_path / "out"
    earlier_run(out)
    (out / "torques.png").unlink()
    (out / "torques.png").mkdir()
    inside = out / "torques.png" / "inside"
    inside.write_text("x")
    chattr = shutil.which("chattr") and subprocess.run(["chattr", "+i", str(inside)]).returncode == 0
    if not chattr:  # the removal fails as it would for an immutable file
        real = os.unlink

        def unlink(path, *args, **kwargs):
            if os.path.basename(os.fspath(path)) == "inside":
                raise PermissionError(1, "Operation not permitted", os.fspath(path))
            return real(path, *args, **kwargs)

        monkeypatch.setattr(os, "unlink", unlink)
    try:
        with pytest.raises(OutputFolderError) as failed:
            write_folder(out, fill_new)
    finally:
        for path in tmp_path.rglob("inside"):
            if chattr:
                subprocess.run(["chattr", "-i", str(path)], check=True)
    monkeypatch.undo()
    aside = next(out.glob(".abc-traj-staging-*/.abc-traj-earlier"))
    assert str(failed.value) == (f"the results are written to '{out}', but what was there before under their "
                                 f"names could not all be removed: it is in '{aside}'")
    assert {name: (out / name).read_text() for name in NEW_FILES} == NEW_FILES
    assert (aside / "torques.png" / "inside").read_text() == "x"


@pytest.mark.parametrize("locked", ["result.json", "trajectory.csv"])  # the first name moved, the last
def test_a_file_that_cannot_be_replaced_leaves_the_earlier_run_as_it_was(tmp_path, monkeypatch, locked):
    out = tmp_path / "out"
    before = earlier_run(out)
    with immutable(out / locked, monkeypatch), pytest.raises(OutputFolderError) as failed:
        write_folder(out, fill_new)
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no staging folder
    message = str(failed.value)
    assert "Operation not permitted" in message and "the earlier files there are as they were" in message
    assert "\n" not in message


def test_a_rename_that_fails_after_some_new_files_are_in_puts_the_earlier_ones_back(tmp_path, monkeypatch):
    out = tmp_path / "out"
    before = earlier_run(out)
    real = os.rename

    def rename(source, target):  # the last new file cannot go in; its earlier one can go back
        if os.fspath(target) == os.fspath(out / "trajectory.csv") and ".abc-traj-earlier" not in os.fspath(source):
            raise OSError(28, "No space left on device", os.fspath(target))
        return real(source, target)

    monkeypatch.setattr(os, "rename", rename)
    with pytest.raises(OutputFolderError, match="the earlier files there are as they were"):
        write_folder(out, fill_new)
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_when_putting_back_fails_too_the_message_says_where_the_earlier_files_are(tmp_path, monkeypatch):
    out = tmp_path / "out"
    earlier_run(out)
    real = os.rename

    def rename(source, target):
        source, target = os.fspath(source), os.fspath(target)
        if target == os.fspath(out / "trajectory.csv") and ".abc-traj-earlier" not in source:
            raise OSError(28, "No space left on device", target)
        if source.endswith(os.path.join(".abc-traj-earlier", "result.json")):
            raise OSError(5, "Input/output error", source)  # the earlier result.json cannot go back
        return real(source, target)

    monkeypatch.setattr(os, "rename", rename)
    with pytest.raises(OutputFolderError) as failed:
        write_folder(out, fill_new)
    message = str(failed.value)
    aside = next(out.glob(".abc-traj-staging-*/.abc-traj-earlier"))  # kept: it holds the earlier file
    assert message.endswith(f"undoing the swap failed too: the earlier result.json is in '{aside}'")
    assert (aside / "result.json").read_text() == "earlier result.json" and not (out / "result.json").exists()
    assert (out / "torques.png").read_text() == "earlier torques.png"  # the rest went back


def test_a_failure_while_filling_names_the_folder_and_leaves_it(tmp_path):
    out = tmp_path / "out"
    before = earlier_run(out)

    def fill(staging):
        raise OSError(28, "No space left on device")

    with pytest.raises(OutputFolderError) as failed:
        write_folder(out, fill)
    assert str(failed.value) == (f"cannot write the results to '{out}': No space left on device; "
                                 "the earlier files there are as they were")
    assert snapshot(out) == before


def test_an_out_path_too_long_for_the_files_in_it_is_refused_up_front(tmp_path):
    parent = tmp_path
    while len(os.fsencode(parent)) < 3800:  # components well under NAME_MAX, the whole near PATH_MAX
        parent = parent / ("d" * 200)
    parent.mkdir(parents=True)
    out = parent / ("o" * (4050 - len(os.fsencode(parent))))
    with pytest.raises(BadInput, match="the path is too long"):
        check_output_folder(out)
    assert list(parent.iterdir()) == []
    check_output_folder(parent / "out")  # room enough


# ----------------------------------------------------------------------------- the terminal
class Failing:
    """A stream whose writes fail as a closed pipe's do."""

    encoding = "utf-8"

    def write(self, text):
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self):
        raise BrokenPipeError(32, "Broken pipe")

    def isatty(self):
        return False

    def fileno(self):
        raise OSError("no descriptor")


def test_output_that_the_terminal_cannot_take_is_dropped_and_remembered(monkeypatch):
    monkeypatch.setattr(sys, "stdout", Failing())
    with TerminalOutput() as terminal:
        print("the report")
        print("more", flush=True)
        assert not sys.stdout.isatty()
    assert terminal.failure == "Broken pipe"
    monkeypatch.setattr(sys, "stdout", None)  # started with stdout closed
    with TerminalOutput() as terminal:
        print("the report")
        sys.stdout.flush()
    assert terminal.failure == "it is closed" and sys.stdout is None

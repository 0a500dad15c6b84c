"""Every file the package writes is written here, so that nothing is ever half-written.

* :func:`write_text`, :func:`write_json` (strict JSON), :func:`write_csv` and
  :func:`write_samples_csv` (a motion's samples) write one file all or nothing; a library that
  writes a file itself (matplotlib's ``savefig``, pyarrow) writes into the temporary path that
  :func:`atomic_path` gives it.
* :func:`strict_json`: JSON with no ``NaN`` or ``Infinity`` tokens (they are not JSON); a value
  that is not finite is written as ``null``.
* :class:`SignalGuard`: SIGINT, SIGTERM and SIGHUP are recorded and end the command, as an
  :class:`Interrupted` exception, at its next :meth:`SignalGuard.check`.
* :class:`TerminalOutput`: stdout and stderr that cannot fail (a closed pipe, a full disk, a
  closed descriptor): the command goes on, writes its files and then says so.
* :func:`check_output_folder` before the work, :func:`write_folder` after it: the files are
  made in a staging folder and swapped into place with no check in between, so an
  interruption or a failure at any instant leaves either the earlier files untouched or the
  complete new set, never a mix and never a staging folder (:class:`OutputFolderError` says
  which, when the swap fails).

Only the standard library is imported here (see :mod:`abc_traj.io.inputs`): the writers take plain
numbers and sequences, numpy arrays among them.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import threading
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path

from .inputs import BadInput

__all__ = [
    "Interrupted",
    "SignalGuard",
    "TerminalOutput",
    "OutputFolderError",
    "strict_json",
    "atomic_path",
    "write_text",
    "write_json",
    "write_csv",
    "write_samples_csv",
    "check_output_folder",
    "write_folder",
]

_STAGING_PREFIX = ".abc-traj-staging-"


class Interrupted(BaseException):
    """SIGINT, SIGTERM or SIGHUP arrived (a BaseException, like KeyboardInterrupt: ``except
    Exception`` does not swallow it). ``kept`` says what was written before, if anything was."""

    def __init__(self, signum: int, kept: str | None = None) -> None:  # noqa: D107
        self.signum = int(signum)
        self.kept = kept
        super().__init__(signal.Signals(self.signum).name)

    @property
    def exit_code(self) -> int:
        """The shell's code for death by this signal: 130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP."""
        return 128 + self.signum


class SignalGuard:
    """SIGINT, SIGTERM and SIGHUP inside ``with SignalGuard() as guard:`` end the command at the
    next :meth:`check`, as an :class:`Interrupted` exception. SIGHUP (the terminal closed) is
    handled as SIGTERM is.

    The handler only records the signal. Raising from it would put the exception at an
    arbitrary instant: inside an import or a C extension's initialisation (the interpreter then
    aborts at exit), in a finaliser (Python swallows it), or in a library that catches every
    exception on an optional import. So the command calls :meth:`check` between its steps (each
    optimiser cycle, each output file) and nowhere else; work between two checks, such as moving
    the finished files into place, is never cut short. Only inside :meth:`raising` (waiting on a
    live server or a cluster, which may be cut short) does a signal raise at once. Signals ignored
    when the guard starts (SIGINT in a background job, SIGHUP under nohup) stay ignored; outside
    the main thread the guard does nothing.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self) -> None:  # noqa: D107
        self._previous: dict[int, object] = {}
        self._raising = False
        self.received: int | None = None  # the first signal, if any

    def __enter__(self) -> SignalGuard:
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                if signal.getsignal(signum) is not signal.SIG_IGN:
                    self._previous[signum] = signal.signal(signum, self._on_signal)
        return self

    def __exit__(self, *exc_info) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    def _on_signal(self, signum: int, frame) -> None:
        self.received = self.received or signum
        if self._raising:
            self._raising = False  # once: a second signal must not cut short the cleaning up
            raise KeyboardInterrupt

    def check(self) -> None:
        """Raise :class:`Interrupted` if SIGINT, SIGTERM or SIGHUP has arrived."""
        if self.received is not None:
            raise Interrupted(self.received)

    @contextlib.contextmanager
    def raising(self) -> Iterator[None]:
        """Inside this block the first signal (or one received before it) raises KeyboardInterrupt
        at once, as Ctrl-C does by default, whichever of the guarded signals it is; for waiting
        that may be cut short at any instant (a live server, a cluster), whose code stops
        cleanly on KeyboardInterrupt. :attr:`received` says which signal it was."""
        if self.received is not None:
            raise KeyboardInterrupt
        self._raising = True
        try:
            yield
        finally:
            self._raising = False


class _SafeStream:
    """A text stream that never raises: the first failure to write (or a stream that is None,
    a closed descriptor) is recorded in :attr:`failure` and everything later is dropped."""

    def __init__(self, stream) -> None:  # noqa: D107
        self._stream = stream
        self.failure: str | None = None if stream is not None else "it is closed"

    def _failed(self, exc: Exception) -> None:
        self.failure = getattr(exc, "strerror", None) or str(exc)
        # The interpreter flushes the real stream once more at exit, and would print the same
        # error then: what it still holds goes to /dev/null instead.
        with contextlib.suppress(Exception):
            descriptor = os.open(os.devnull, os.O_WRONLY)
            os.dup2(descriptor, self._stream.fileno())
            os.close(descriptor)

    def write(self, text: str) -> int:
        if self.failure is None:
            try:
                self._stream.write(text)
            except (OSError, ValueError) as exc:  # ValueError: the stream was closed
                self._failed(exc)
        return len(text)

    def flush(self) -> None:
        if self.failure is None:
            try:
                self._stream.flush()
            except (OSError, ValueError) as exc:
                self._failed(exc)

    def isatty(self) -> bool:
        return self.failure is None and self._stream.isatty()

    @property
    def encoding(self) -> str:
        return getattr(self._stream, "encoding", None) or "utf-8"

    def __getattr__(self, name: str):  # errors, fileno, buffer, ... of the real stream
        return getattr(self._stream, name)


class TerminalOutput:
    """Inside ``with TerminalOutput() as terminal:`` writing to ``sys.stdout`` or ``sys.stderr``
    never raises, so that a plan is not lost because its report cannot be shown (``| head -1``,
    stdout on a full disk, a closed stdout); :attr:`failure` says afterwards why stdout failed."""

    def __enter__(self) -> TerminalOutput:
        self._previous = sys.stdout, sys.stderr
        self._stdout, self._stderr = _SafeStream(sys.stdout), _SafeStream(sys.stderr)
        sys.stdout, sys.stderr = self._stdout, self._stderr
        return self

    def __exit__(self, *exc_info) -> None:
        self._stdout.flush()
        sys.stdout, sys.stderr = self._previous

    @property
    def failure(self) -> str | None:
        """Why stdout could not take the output ("Broken pipe", "No space left on device", "it is
        closed"), or None."""
        self._stdout.flush()
        return self._stdout.failure


def _json_ready(value):
    if isinstance(value, dict):
        return {key: _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return _json_ready(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def strict_json(document) -> str:
    """``document`` as JSON text; NaN and ±inf become ``null`` (JSON has no token for them)."""
    return json.dumps(_json_ready(document), indent=1, allow_nan=False)


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike) -> Iterator[Path]:
    """A temporary path next to ``target`` for one writer to fill; when the block ends, the file
    is flushed to disk and renamed over ``target`` in one step, so that a reader finds the earlier
    file or the complete new one, never a part. On an error or an interruption the temporary file
    is removed and ``target`` is left as it was. The folder is made if it is missing; the
    temporary name ends like ``target`` (writers that choose the format by the suffix)."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = target.with_name(f".{target.name}.{uuid.uuid4().hex}{target.suffix}")
    try:
        yield temporary
        descriptor = os.open(temporary, os.O_RDONLY)
        try:
            os.fsync(descriptor)  # the data is on disk before the name points to it
        finally:
            os.close(descriptor)
        os.replace(temporary, target)
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` in UTF-8, all or nothing (:func:`atomic_path`); line ends are
    written as they are in ``text``."""
    with atomic_path(path) as temporary, open(temporary, "x", encoding="utf-8", newline="") as handle:
        handle.write(text)
    return Path(path)


def write_json(path: str | os.PathLike, document) -> Path:
    """Write ``document`` (a result.json document, say) as strict JSON (:func:`strict_json`)."""
    return write_text(path, strict_json(document))


def write_csv(path: str | os.PathLike, header: Sequence[str], rows: Iterable[Sequence]) -> Path:
    """Write a CSV table: the header row, then ``rows`` (``None`` cells are empty), with the csv
    module's default dialect (CR LF line ends)."""
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(header)
    writer.writerows(rows)
    return write_text(path, text.getvalue())


_SAMPLE_COLUMNS = (("q", "rad"), ("qd", "rad_s"), ("qdd", "rad_s2"), ("tau", "Nm"))  # per joint, after t_s


def write_samples_csv(
    path: str | os.PathLike, joint_names: Sequence[str], t_s: Sequence[float], q_rad: Sequence[Sequence[float]],
    qd_rad_s: Sequence[Sequence[float]], qdd_rad_s2: Sequence[Sequence[float]], tau_Nm: Sequence[Sequence[float]],
    tip_m: Sequence[Sequence[float]],
) -> Path:
    """A motion's samples as CSV, one row per sample: t (N,) in s; q, q̇, q̈, τ (N, n), one column
    per joint and quantity, in rad, rad/s, rad/s², N·m; the tip (N, 2), x and y in m. Numbers
    have 10 significant digits; the header names every column with its unit."""
    header = ["t_s", *(f"{label}_{name}_{unit}" for label, unit in _SAMPLE_COLUMNS for name in joint_names),
              "tip_x_m", "tip_y_m"]
    rows = ([t, *q, *qd, *qdd, *tau, *tip] for t, q, qd, qdd, tau, tip in
            zip(t_s, q_rad, qd_rad_s, qdd_rad_s2, tau_Nm, tip_m, strict=True))
    return write_csv(path, header, ([f"{value:.10g}" for value in row] for row in rows))


# Below the staging folder the writers make temporary files named ".NAME.<32 hex digits>.SUFFIX"
# (atomic_path): the longest result name (16 characters) makes them 54 bytes; room is left for 64.
_TEMPORARY_NAME_BYTES = 64
_PATH_MAX_BYTES = 4096  # Linux's, where the file system does not say


def _staging_parent(out: Path) -> Path:
    """Where :func:`write_folder` stages: in ``out`` when it is a folder (the same file system as its
    entries), else beside it."""
    return out if out.is_dir() else out.resolve().parent


def check_output_folder(out: Path, option: str = "--out") -> None:
    """Make sure results can be written to ``out`` before any work is done; else :class:`BadInput`.

    ``out`` must be a folder or not exist yet, the folder the results are staged in must take
    new entries, and no path to be written may be longer than the system allows. Writing is
    tried, not read from permission bits (which say nothing when run as root, on read-only file
    systems or on network shares): a probe folder is made and removed again.
    """
    where = f"{option} '{out}'"
    try:
        if out.is_symlink() and not out.exists():
            raise BadInput(f"{where} is a symbolic link to '{os.readlink(out)}', which does not exist")
        if out.exists() and not out.is_dir():
            raise BadInput(f"{where} exists and is not a folder")
        parent = out.resolve().parent
        if not parent.is_dir():
            raise BadInput(f"{where}: its parent folder '{parent}' does not exist")
        folder = _staging_parent(out)
        probe = tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=folder)
        os.rmdir(probe)
        try:
            path_max = os.pathconf(folder, "PC_PATH_MAX")
        except (OSError, ValueError):
            path_max = _PATH_MAX_BYTES
        longest = max(len(os.fsencode(probe)), len(os.fsencode(out.absolute()))) + 1 + _TEMPORARY_NAME_BYTES
        if longest >= path_max:  # the limit counts the terminating NUL
            raise BadInput(f"{where}: the path is too long: the files in it would have paths of about "
                           f"{longest} bytes, more than the {path_max - 1} the system allows")
    except (OSError, RuntimeError) as exc:  # RuntimeError: a symlink loop in Python < 3.13
        raise BadInput(f"{where}: cannot write there ({getattr(exc, 'strerror', None) or exc})") from None


class OutputFolderError(OSError):
    """The results could not be put into their folder. The message is one sentence that says
    why and what the folder holds now: the earlier files as they were, or, if even putting
    them back failed, where they are."""

    def __str__(self) -> str:
        return self.strerror


_ASIDE = ".abc-traj-earlier"  # in the staging folder: the earlier entries while the new ones go in


def _reason(exc: OSError) -> str:
    """"'result.json': Operation not permitted", the entry by its name."""
    where = f"'{Path(exc.filename).name}': " if exc.filename else ""
    return f"{where}{exc.strerror or exc}"


def _verb(names: list[str]) -> str:
    return "is" if len(names) == 1 else "are"


def _swap_in(out: Path, staging: Path, names: list[str]) -> None:
    """Move the entries ``names`` of ``staging`` into the folder ``out``, replacing the entries of
    those names there (files, folders, links), all or none.

    The earlier entries are first renamed aside into ``staging``, then the new ones renamed into
    ``out``; if any rename fails, those done are undone in reverse order, so ``out`` is as it was.
    A rename within one file system cannot half-happen, and a name that cannot be moved (an
    immutable file) fails before anything of ``out`` has been replaced. Only if an undo fails
    too are earlier entries left aside; the :class:`OutputFolderError` then says where, and
    ``staging`` must be kept.
    """
    aside = staging / _ASIDE
    aside.mkdir()
    moved_aside: list[str] = []
    placed: list[str] = []
    try:
        for name in names:
            if os.path.lexists(out / name):
                os.rename(out / name, aside / name)
                moved_aside.append(name)
        for name in names:
            os.rename(staging / name, out / name)
            placed.append(name)
    except OSError as exc:
        undo = [(out / n, staging / n) for n in reversed(placed)]
        undo += [(aside / n, out / n) for n in reversed(moved_aside)]
        for source, target in undo:
            with contextlib.suppress(OSError):
                os.rename(source, target)
        earlier = sorted(p.name for p in aside.iterdir())
        # a new entry that could not be taken back is still new, unless its earlier one went back over it
        new = [n for n in placed if not os.path.lexists(staging / n) and (n not in moved_aside or n in earlier)]
        state = "the earlier files there are as they were"
        if earlier or new:
            parts = [f"the earlier {', '.join(earlier)} {_verb(earlier)} in '{aside}'"] if earlier else []
            parts += [f"{', '.join(new)} in '{out}' {_verb(new)} new"] if new else []
            state = "undoing the swap failed too: " + "; ".join(parts)
        raise OutputFolderError(exc.errno, f"cannot write the results to '{out}': {_reason(exc)}; {state}") from None
    shutil.rmtree(aside, ignore_errors=True)
    if aside.exists():  # an earlier folder of a result's name holds something that cannot be removed
        raise OutputFolderError(errno.ENOTEMPTY, f"the results are written to '{out}', but what was there before "
                                                 f"under their names could not all be removed: it is in '{aside}'")


def write_folder(out: Path, fill: Callable[[Path], None]) -> list[Path]:
    """Let ``fill(staging)`` write files into a new staging folder, then put them into ``out``.

    ``fill`` should call :meth:`SignalGuard.check` between its files and after the last one;
    what follows has no check and so is never cut short: a new ``out`` is the staging folder
    renamed (one atomic step); into an existing ``out`` the new entries are swapped with the
    earlier ones of the same names, all or none (:func:`_swap_in`), and its other entries are
    left as they are. The staging folder is removed whatever happens, unless it holds earlier
    entries that could not be put back. Returns the paths of the files in ``out``.

    Raises
    ------
    OutputFolderError
        A file could not be written, or the swap failed; the message says what ``out`` holds.
    """
    staging = Path(tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=_staging_parent(out)))
    try:
        umask = os.umask(0)
        os.umask(umask)
        staging.chmod(0o777 & ~umask)  # mkdtemp makes it private; out should not be
        try:
            fill(staging)
            names = sorted(item.name for item in staging.iterdir())
            if not out.is_dir():
                os.rename(staging, out)
                return [out / name for name in names]
        except OSError as exc:
            raise OutputFolderError(exc.errno, f"cannot write the results to '{out}': {_reason(exc)}; "
                                               "the earlier files there are as they were") from None
        _swap_in(out, staging, names)
        return [out / name for name in names]
    finally:
        aside = staging / _ASIDE
        if not (aside.is_dir() and any(aside.iterdir())):  # else it holds earlier entries, named in the error
            shutil.rmtree(staging, ignore_errors=True)

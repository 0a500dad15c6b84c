"""Every file the package writes is written here, so that nothing is ever half-written.

* :func:`write_text`, :func:`write_json` (strict JSON), :func:`write_csv` and
  :func:`write_samples_csv` (a motion's samples) write one file all or nothing; a library that
  writes a file itself (matplotlib's ``savefig``, pyarrow) writes into the temporary path that
  :func:`atomic_path` gives it.
* :func:`strict_json`: JSON with no ``NaN`` or ``Infinity`` tokens (they are not JSON); a value
  that is not finite is written as ``null``.
* :class:`SignalGuard`: SIGINT and SIGTERM are recorded and end the command, as an
  :class:`Interrupted` exception, at its next :meth:`SignalGuard.check`.
* :func:`check_output_folder` before the work, :func:`write_folder` after it: the files are
  made in a staging folder and moved into place with no check in between, so an interruption
  at any instant leaves either the earlier files untouched or the complete new set, never a
  mix and never a staging folder.

Only the standard library is imported here (see :mod:`abc_traj.io.inputs`): the writers take plain
numbers and sequences, numpy arrays among them.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import shutil
import signal
import tempfile
import threading
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path

from .inputs import BadInput

__all__ = [
    "Interrupted",
    "SignalGuard",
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
    """SIGINT or SIGTERM arrived (a BaseException, like KeyboardInterrupt: ``except Exception``
    does not swallow it)."""

    def __init__(self, signum: int) -> None:  # noqa: D107
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)

    @property
    def exit_code(self) -> int:
        """The shell's code for death by this signal: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + self.signum


class SignalGuard:
    """SIGINT and SIGTERM inside ``with SignalGuard() as guard:`` end the command at the next
    :meth:`check`, as an :class:`Interrupted` exception.

    The handler only records the signal. Raising from it would put the exception at an
    arbitrary instant: inside an import or a C extension's initialisation (the interpreter then
    aborts at exit), in a finaliser (Python swallows it), or in a library that catches every
    exception on an optional import. So the command calls :meth:`check` between its steps (each
    optimiser cycle, each output file) and nowhere else; work between two checks, such as moving
    the finished files into place, is never cut short. Signals ignored when the guard starts
    (SIGINT in a background job) stay ignored; outside the main thread the guard does nothing.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:  # noqa: D107
        self._previous: dict[int, object] = {}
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

    def check(self) -> None:
        """Raise :class:`Interrupted` if SIGINT or SIGTERM has arrived."""
        if self.received is not None:
            raise Interrupted(self.received)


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


def check_output_folder(out: Path, option: str = "--out") -> None:
    """Make sure results can be written to ``out`` before any work is done; else :class:`BadInput`.

    ``out`` must be a folder or not exist yet, and the folder the results are staged in must
    take new entries. That is tried, not read from permission bits (which say nothing when run
    as root, on read-only file systems or on network shares): a probe folder is made and
    removed again.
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
        folder = out if out.is_dir() else parent
        os.rmdir(tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=folder))
    except (OSError, RuntimeError) as exc:  # RuntimeError: a symlink loop in Python < 3.13
        raise BadInput(f"{where}: cannot write there ({getattr(exc, 'strerror', None) or exc})") from None


def write_folder(out: Path, fill: Callable[[Path], None]) -> list[Path]:
    """Let ``fill(staging)`` write files into a new staging folder, then put them into ``out``.

    ``fill`` should call :meth:`SignalGuard.check` between its files and after the last one;
    what follows has no check and so is never cut short: a new ``out`` is the staging folder
    renamed (one atomic step), into an existing ``out`` each file is moved with an atomic
    rename, replacing the earlier file of that name. The staging folder is removed whatever
    happens. Returns the paths of the files in ``out``.
    """
    staging_parent = out if out.is_dir() else out.resolve().parent  # the same file system as out
    staging = Path(tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=staging_parent))
    try:
        umask = os.umask(0)
        os.umask(umask)
        staging.chmod(0o777 & ~umask)  # mkdtemp makes it private; out should not be
        fill(staging)
        names = sorted(item.name for item in staging.iterdir())
        if out.is_dir():
            for name in names:
                os.replace(staging / name, out / name)
        else:
            os.rename(staging, out)
        return [out / name for name in names]
    finally:
        shutil.rmtree(staging, ignore_errors=True)

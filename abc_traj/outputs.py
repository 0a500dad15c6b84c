"""Writing results so that nothing is ever half-written: strict JSON, signals, atomic folders.

* :func:`strict_json`: JSON with no ``NaN`` or ``Infinity`` tokens (they are not JSON); a value
  that is not finite is written as ``null``.
* :class:`SignalGuard`: SIGINT and SIGTERM become an :class:`Interrupted` exception while a
  command runs, and wait while :meth:`SignalGuard.held` blocks (moving files, cleaning up) run.
* :func:`check_output_folder` before the work, :func:`write_folder` after it: the files are
  made in a staging folder and moved into place with signals held, so an interruption at any
  instant leaves either the earlier files untouched or the complete new set, never a mix and
  never a staging folder.

Only the standard library is imported here (see :mod:`abc_traj.inputs`).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import threading
from pathlib import Path
from typing import Callable, Iterator

from .inputs import BadInput

__all__ = [
    "Interrupted",
    "SignalGuard",
    "strict_json",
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
    """SIGINT and SIGTERM as :class:`Interrupted` inside ``with SignalGuard() as guard:``.

    Inside ``with guard.held():`` a signal waits and is raised when the block ends; inside
    ``with guard.released():`` (within a held block) it is raised at once. A signal that lands
    in a finaliser (Python then only prints "Exception ignored") stays pending and is raised at
    the next :meth:`check`, the end of a released block or the next signal; the printout is
    suppressed. Once the command has dealt with it (:meth:`ignore_further`), further signals
    are ignored. Signals ignored when the guard starts (a background job's SIGINT) stay ignored;
    outside the main thread the guard does nothing (Python handles signals in the main thread).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:  # noqa: D107
        self._previous: dict[int, object] = {}
        self._previous_hook = None
        self._holding = False
        self._pending: int | None = None
        self._ignoring = False

    def __enter__(self) -> "SignalGuard":
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                if signal.getsignal(signum) is not signal.SIG_IGN:
                    self._previous[signum] = signal.signal(signum, self._on_signal)
            self._previous_hook, sys.unraisablehook = sys.unraisablehook, self._on_unraisable
        return self

    def __exit__(self, *exc_info) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()
        if self._previous_hook is not None:
            sys.unraisablehook, self._previous_hook = self._previous_hook, None

    def _on_signal(self, signum: int, frame) -> None:
        if self._ignoring:
            return
        self._pending = self._pending or signum
        if not self._holding:
            raise Interrupted(self._pending)

    def _on_unraisable(self, info) -> None:
        if not isinstance(info.exc_value, Interrupted):  # ours stays pending; see check()
            self._previous_hook(info)

    def check(self) -> None:
        """Raise :class:`Interrupted` if a signal is pending (call it between steps of work)."""
        if self._pending is not None and not self._ignoring and not self._holding:
            raise Interrupted(self._pending)

    def ignore_further(self) -> None:
        """From now on signals are ignored (the command is ending and says why on its own)."""
        self._ignoring = True

    @contextlib.contextmanager
    def held(self) -> Iterator[None]:
        """Signals wait until the block has ended (then the first one is raised)."""
        before, self._holding = self._holding, True
        try:
            yield
        finally:
            self._holding = before
        self.check()

    @contextlib.contextmanager
    def released(self) -> Iterator[None]:
        """Signals are raised at once inside the block, also within a held block."""
        before, self._holding = self._holding, False
        try:
            self.check()
            yield
            self.check()
        finally:
            self._holding = before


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


def check_output_folder(out: Path, guard: SignalGuard | None = None, option: str = "--out") -> None:
    """Make sure results can be written to ``out`` before any work is done; else :class:`BadInput`.

    ``out`` must be a folder or not exist yet, and the folder the results are staged in must
    take new entries. That is tried, not read from permission bits (which say nothing when run
    as root, on read-only file systems or on network shares): a probe folder is made and
    removed again, with signals held so that it cannot be left behind.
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
        with guard.held() if guard else contextlib.nullcontext():
            os.rmdir(tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=folder))
    except (OSError, RuntimeError) as exc:  # RuntimeError: a symlink loop in Python < 3.13
        raise BadInput(f"{where}: cannot write there ({getattr(exc, 'strerror', None) or exc})") from None


def write_folder(out: Path, fill: Callable[[Path], None], guard: SignalGuard, written: list[Path]) -> None:
    """Let ``fill(staging)`` write files into a new staging folder, then put them into ``out``.

    A new ``out`` is the staging folder renamed (one atomic step); into an existing ``out`` each
    file is moved with an atomic rename, replacing the earlier file of that name. Signals are
    held all along except while ``fill`` runs, so the staging folder is always removed and the
    files are moved all or none. ``written`` receives the paths once they are in place (so a
    caller interrupted right after the move knows the result is complete).
    """
    with guard.held():
        staging_parent = out if out.is_dir() else out.resolve().parent  # same file system as out
        staging = Path(tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=staging_parent))
        try:
            umask = os.umask(0)
            os.umask(umask)
            staging.chmod(0o777 & ~umask)  # mkdtemp makes it private; out should not be
            with guard.released():
                fill(staging)
            names = sorted(item.name for item in staging.iterdir())
            if out.is_dir():
                for name in names:
                    os.replace(staging / name, out / name)
            else:
                os.rename(staging, out)
            written.extend(out / name for name in names)
        finally:
            shutil.rmtree(staging, ignore_errors=True)

"""How every command runs (plan, replay, plot, export, batch): :func:`run_command` gives it the signal
guard and a terminal that cannot fail, turns its exceptions into one sentence and an exit code,
and serves its live replay, if it has one, until a signal stops it.

Only the standard library and :mod:`abc_traj.io` at import time: the guard is in place before the
slow imports (numpy, Pinocchio) start.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import NamedTuple

from ..io.inputs import EXIT_BAD_INPUT, BadInput, tolerate_terminal_encoding
from ..io.outputs import Interrupted, OutputFolderError, SignalGuard, TerminalOutput

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILED", "Done", "run_command"]

EXIT_FAILED = 1  # the run could not finish: writing the results, the report or serving the replay failed


def _serve(prog: str, serve: Callable[[], object], guard: SignalGuard) -> int:
    """Run ``serve()`` (a live replay that waits for Ctrl-C) until Ctrl-C, SIGTERM or SIGHUP;
    each stops the server cleanly (the guard raises KeyboardInterrupt, which the replay server
    handles). A signal ignored when the command started (SIGINT in a background job, SIGHUP
    under nohup) stays ignored here too, as it was while planning."""
    from .. import replay

    try:
        with guard.raising():
            serve()
    except KeyboardInterrupt:  # while the server was starting
        print("Stopping the replay server.")
    except replay.ReplayError as exc:
        print(f"{prog}: error: the live replay could not be served: {exc}", file=sys.stderr)
        return EXIT_FAILED
    return 0


class Done(NamedTuple):
    """What a command did: its exit code, where its files are (for the message when the
    terminal failed) and, for a live replay, what serves it."""

    code: int
    written: str | None = None  # "the results are in out/"
    serve: Callable[[], object] | None = None


def run_command(prog: str, command: Callable[[SignalGuard], Done]) -> int:
    """Run ``command(guard)`` with the signal guard on and a terminal that cannot fail; return
    the exit code.

    Bad input: one sentence, 2. SIGINT, SIGTERM or SIGHUP before the files are in place: one
    sentence, 130, 143 or 129. Files that cannot be put in place: the sentence of
    :class:`~abc_traj.io.outputs.OutputFolderError`, 1; another OSError: its sentence, 1. A
    report that stdout could not take (a closed pipe, a full disk): the files are written, one
    sentence on stderr, 1, and no live replay (its address could not be shown). Otherwise the
    command's code, after serving its live replay, if it has one, until a signal stops it.
    """
    tolerate_terminal_encoding()
    with SignalGuard() as guard, TerminalOutput() as terminal:
        try:
            done = command(guard)
        except BadInput as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except Interrupted as exc:
            print(f"{prog}: interrupted ({exc}); {exc.kept or 'nothing written'}", file=sys.stderr)
            return exc.exit_code
        except OutputFolderError as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return EXIT_FAILED
        except OSError as exc:  # before the files were made: write_folder names its own
            where = f" ('{exc.filename}')" if exc.filename else ""
            print(f"{prog}: error: {exc.strerror or exc}{where}; nothing written", file=sys.stderr)
            return EXIT_FAILED
        if terminal.failure:
            kept = f"; {done.written}" if done.written else ""
            print(f"{prog}: error: the report could not be written to stdout ({terminal.failure}){kept}",
                  file=sys.stderr)
            return EXIT_FAILED
        if done.serve is None or guard.received:  # a signal as the files were moved: they are complete
            return done.code
        return _serve(prog, done.serve, guard) or done.code

#!/usr/bin/env python3
"""Plan an optimal motion for a planar arm: ``python scripts/plan.py URDF [options]``.

A thin entry point; the command line lives in ``abc_traj.cli`` (also installed as
``abc-traj-plan``). Run with ``--help`` for the options.
"""

import os
import signal


def _exit_quietly(signum, frame):
    """Ctrl-C or SIGTERM while Python is still importing: one line instead of a traceback."""
    os.write(2, b"abc-traj-plan: interrupted while starting; nothing written\n")
    os._exit(128 + signum)


if __name__ == "__main__":  # before the imports: abc_traj.cli's own handling starts in main()
    for signum in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, _exit_quietly)

import sys  # noqa: E402

from abc_traj.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())

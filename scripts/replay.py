#!/usr/bin/env python3
"""Replay saved results in the browser: ``python scripts/replay.py RESULT.json [MORE.json ...]``.

A thin entry point; the command line lives in ``abc_traj.cli`` (also installed as
``abc-traj replay``). Run with ``--help`` for the options.
"""

import sys

from abc_traj.cli import replay_main

if __name__ == "__main__":
    sys.exit(replay_main())

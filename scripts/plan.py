#!/usr/bin/env python3
"""Plan an optimal motion for a planar arm: ``python scripts/plan.py URDF [options]``.

A thin entry point; the command line lives in ``abc_traj.cli`` (also installed as
``abc-traj-plan``). Run with ``--help`` for the options.
"""

import sys

from abc_traj.cli import main

if __name__ == "__main__":
    sys.exit(main())

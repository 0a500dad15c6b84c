#!/usr/bin/env python3
"""Plan many motions on Dask: ``python scripts/batch.py TASKS.csv [options]`` (= ``abc-traj batch``).

The logic lives in ``abc_traj.batch``.
"""

import sys

from abc_traj.cli.batch import main

if __name__ == "__main__":
    sys.exit(main())

"""abc-traj: optimal point-to-point motions for planar robot arms.

Subpackages, from the lowest layer to the highest (a module imports only from its own layer or
lower ones; ``tests/test_layout.py`` checks it):

config     The defaults of a plan in one place (DEFAULTS, a PlanConfig); imports nothing of the library.
optimize   Generic optimisers: the Artificial Bee Colony and its parts, local refinements, the
           registry of optimisers by name (imports nothing from the robot side).
model      The robot model: URDF reading, the planar arm (Pinocchio), plane geometry.
motion     The motion and its constraints: trajectories, obstacles, cost terms, constraints,
           the compiled evaluation, collision radii and exact clearance.
io         Input and output: checked inputs, files written all or nothing, scene files, saved
           results, figures.
planning   The planning problem, the planner, the default hybrid method, timing repair, retiming.
replay     meshcat replay: scene, self-contained page, live server.
batch      Many plans on Dask (``abc-traj batch``).
cli        The ``abc-traj`` / ``abc-traj-plan`` / ``scripts/plan.py`` command line.

The studies and benchmarks (the paper's experiments, the results pages, random scenes, test
functions) are the separate package ``abc_traj_studies``. The module paths of the flat layout
(``abc_traj.problem``, ``abc_traj.robot``, ...) still import, with a DeprecationWarning, for one
release (:mod:`abc_traj._moved`).
"""

from . import _moved

_moved.install()

__version__ = "0.1.0"

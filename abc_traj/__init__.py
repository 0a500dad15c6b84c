"""abc-traj: optimal point-to-point motions for planar robot arms.

Modules
-------
robot       Pinocchio model of a planar serial arm: limits, batched dynamics and kinematics, IK.
urdf        Reading a URDF: example-robot-data by name, physics checks, Pinocchio model, link geometry.
plane_geometry  The plane frame; closed-form geometry of a planar chain (reach, two-link IK, posture map).
trajectory  Via-point polynomial joint trajectories (quartic segments, quintic last segment).
obstacles   Obstacle shapes in the motion plane (circle, rectangle, polygon, capsule), link gaps, swept bound.
cost        The paper's fitness terms evaluated on sampled motions.
problem     A planning problem: decision vector, bounds, batched evaluation, decoding.
abc         A generic Artificial Bee Colony minimiser (imports nothing from the robot side).
abc_*       Its parts: colony and phases, rules, variants of the move, call convention, polish.
benchmark_functions  Standard test functions for the optimiser.
config      The defaults of a plan in one place (DEFAULTS, a PlanConfig).
planner     Runs the ABC on a problem; the result document and CSV.
replay      meshcat replay: scene, self-contained page, live server (a package).
plots       Figures in the manner of the paper.
cli         The ``abc-traj`` / ``abc-traj-plan`` / ``scripts/plan.py`` command line.
cli_args    The arguments of ``abc-traj plan`` and the planning problem they describe.
report      The report of a plan printed on the terminal.
inputs      Checked command-line numbers (with their ranges) and folder names, for every subcommand.
outputs     Strict JSON, SIGINT/SIGTERM handling and result folders written all or nothing.
dask_engine Independent tasks on a Dask cluster, each outcome once.
batch       Many plans on Dask (``abc-traj batch``).
experiments The paper's cases over many seeds, other optimisers, best-known optima.
results     ``docs/RESULTS.md`` from the experiments.
"""

__version__ = "0.1.0"

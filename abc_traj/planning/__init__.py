"""Planning: the problem, the planner and its methods.

problem        A planning problem: decision vector, bounds, batched evaluation, decoding.
planner        Runs an optimiser on a problem (:func:`~abc_traj.planning.planner.plan`); the result document and CSV.
hybrid         The default planner: the ABC with local refinements and timing repair.
timing_repair  Stretching a motion's segment times until its limits hold.
retime         The time-optimal retiming of a planned path (TOPP-RA).
methods        The planning methods by name.
scene_problem  A Scene as its robot, planning problem and planner settings (:func:`problem_from_scene`).
"""

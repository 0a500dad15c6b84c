"""The motion and its constraints.

trajectory     Via-point polynomial joint trajectories (quartic segments, quintic last segment).
obstacles      Obstacle shapes in the motion plane, link gaps, swept bound (a package).
cost           The paper's fitness terms evaluated on sampled motions.
constraints    The slacks of every constraint that a motion's violation sums.
infeasibility  What a motion breaks, in words, and the joint-limit tolerance.
fused          The compiled evaluation: cost, limit excess and swept obstacle violation in one pass.
collision      URDF collision radii of the links and coal's exact clearance.
"""

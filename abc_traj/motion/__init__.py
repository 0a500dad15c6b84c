"""The motion and its constraints.

trajectory     Via-point polynomial joint trajectories (quartic segments, quintic last segment).
obstacles      Obstacle shapes in the motion plane, link gaps, swept bound (a package).
cost           The paper's fitness terms evaluated on sampled motions.
evaluation     What evaluating a batch of motions yields (the constraints read it).
constraints    One module per constraint (torque, joint and velocity limits, clearance): its share
               of the violation, its slacks and what it breaks, with when.
fused          The compiled evaluation: cost, limit excess and swept obstacle violation in one pass.
collision      URDF collision radii of the links and coal's exact clearance.
"""

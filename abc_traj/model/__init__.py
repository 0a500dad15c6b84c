"""The robot model.

urdf            Reading a URDF: example-robot-data by name, physics checks, Pinocchio model, link geometry.
robot           A planar serial arm (``PlanarArm``): limits, batched dynamics and kinematics, IK.
plane_geometry  The plane frame; closed-form geometry of a planar chain (reach, two-link IK, posture map).
"""

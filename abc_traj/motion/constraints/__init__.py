"""The constraints of a planning problem, one module each on the small base of :mod:`.base`
(docs/METHOD.md §4): torque limits, joint limits, joint velocity limits and the clearance to the
obstacles. Each gives its share of the violation, its slacks for a local solver and what it breaks
at the dense check; coal's exact check of the plan is :mod:`abc_traj.motion.collision`."""

from __future__ import annotations

from .base import Constraint, broken_constraint, broken_intervals
from .clearance import Clearance
from .joints import JOINT_LIMIT_TOLERANCE_RAD, JointLimits
from .torque import TorqueLimits
from .velocity import VelocityLimits

__all__ = ["Constraint", "TorqueLimits", "JointLimits", "VelocityLimits", "Clearance", "broken_constraint",
           "broken_intervals", "JOINT_LIMIT_TOLERANCE_RAD", "DESCRIPTIONS"]

#: each constraint's ``name`` (result.json's ``fitness.infeasibility[].constraint``) → its words
DESCRIPTIONS = {kind.name: kind.description for kind in (TorqueLimits, JointLimits, VelocityLimits, Clearance)}

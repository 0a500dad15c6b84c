"""The report of a plan printed on the terminal: f and its terms, feasibility and why not,
clearance, peak torques, evaluations; the joint angles used; what the time-optimal timing saves."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

    from ..planning.planner import PlanResult
    from ..planning.retime import RetimeError, TimeOptimal


def _angles(names: Sequence[str], q: np.ndarray) -> str:
    return ", ".join(f"{name} {value:.4f}" for name, value in zip(names, q, strict=False)) + " rad"


def format_joint_angles(result: PlanResult) -> str:
    """The start and goal joint angles the plan used, also when points were given."""
    problem, arm = result.problem, result.problem.arm
    start_from = "as given" if problem.start_point is None else "from the start point"
    if problem.goal_point is None:
        goal_from = "as given"
    elif problem.num_posture_params:
        goal_from = "from the goal point, posture optimised"
    else:
        goal_from = "from the goal point"
    return "\n".join([
        f"  start q        {_angles(arm.joint_names, result.solution.q_start)}  ({start_from})",
        f"  goal q         {_angles(arm.joint_names, result.solution.q_goal)}  ({goal_from})",
    ])


def format_time_optimal(reference: TimeOptimal | RetimeError, plan_duration_s: float) -> str:
    """What the time-optimal timing of the plan's path leaves on the table, or why there is none."""
    from ..planning.retime import RetimeError

    if isinstance(reference, RetimeError):
        return f"  time-optimal   - ({reference})"
    check = "feasible" if reference.feasible else "NOT feasible"
    if not reference.within_torque_limits:
        check += ", torques over the limits"
    if reference.speed_bound_reached:
        check += f", joint speed at its {reference.speed_bound_rad_s:g} rad/s bound"
    return (f"  time-optimal   {reference.duration_s:.4g} s on the same path and torque limits (toppra): "
            f"{reference.saved_s:.4g} s, {100 * reference.saved_fraction:.0f} % of the plan's "
            f"{plan_duration_s:.4g} s, left on the table  (dense check: {check})")


def format_report(result: PlanResult) -> str:
    """A short table of the result: f and each term, feasibility, clearance, torques, effort."""
    import numpy as np

    from ..io.saved import describe_infeasibility
    from ..motion.cost import TERMS
    from ..planning.problem import DENSE_FACTOR

    s, problem, arm = result.solution, result.problem, result.problem.arm
    t = s.terms

    lines = [f"  f      {t.f:12.6g}      (f_f {t.f_f:.6g} / f_ob {t.f_ob:.6g})"]
    for name, value in t.values.items():
        term = TERMS[name]
        lines.append(f"  {name:6s} {value:12.6g} {term.unit:4s} {term.description}"
                     f"  (weight {problem.term_weights[name]:g})")
    lines.append(f"  segments       {', '.join(f'{v:.4g}' for v in s.segment_times_s)} s")
    coal = "" if result.exact_clearance is None else "; coal on the URDF's collision geometry"
    lines.append(f"  feasible       {'yes' if result.feasible else 'NO'}  (dense check, {DENSE_FACTOR}x samples{coal})")
    for broken in result.infeasibility:
        lines.append(f"    {describe_infeasibility(broken)}")
    for reason in problem.no_feasible_motion:
        lines.append(f"    no motion can be feasible: {reason}")
    if problem.obstacles:
        links = "capsule links" if np.any(problem.link_radii_m) else "line links"
        optimised = (f"{s.min_clearance_m * 1000:.2f} mm  (true obstacles, {links}; "
                     f"margin {problem.margin_m * 1000:g} mm)")
        exact = result.exact_clearance
        if exact is None:
            lines.append(f"  min clearance  {optimised}; not checked with coal (the URDF has no collision "
                         "geometry, or an obstacle's shape has no coal form)")
        else:
            lines.append(f"  min clearance  {exact.describe()}")
            lines.append(f"                 {optimised}")
            if exact.clearance_m <= 0 and problem.link_radius == "none":
                lines.append("    line links leave out the links' thickness: --link-radius urdf counts it")
    else:
        lines.append("  min clearance  - (no obstacles)")
    torques = []
    for name, peak, limit in zip(arm.joint_names, s.peak_torque_Nm, problem.torque_limits_Nm, strict=False):
        torques.append(f"{name} {peak:.3g}" + (f" / {limit:g} N·m" if np.isfinite(limit) else " N·m (no limit)"))
    lines.append("  peak torque    " + ", ".join(torques))
    speeds = []
    for name, peak, limit in zip(arm.joint_names, s.peak_velocity_rad_s, problem.velocity_limits_rad_s, strict=False):
        speeds.append(f"{name} {peak:.3g}" + (f" / {limit:g} rad/s" if np.isfinite(limit) else " rad/s (no limit)"))
    lines.append("  peak speed     " + ", ".join(speeds))
    opt = result.optimizer
    local = "CMA-ES refinement and polish" if result.method == "hybrid" else "polish"
    polish = f", {opt.polish_nfev} in the {local}" if opt.polish_nfev else ""
    if result.time_scale != 1.0:
        lines.append(f"  timing         stretched x{result.time_scale:.6g} "
                     "so that the dense check keeps the torque and velocity limits")
    if result.colony_size:  # the bee colony methods
        how = f"{opt.nit} ABC cycles, {opt.nscout} scouts{polish}"
    else:  # a minimiser of abc_traj.optimize.registry (the report keeps its words of the flat layout)
        how = f"{opt.nit} iterations" if opt.nit else "a minimiser of abc_traj.optimize.registry"
    stopped = f"; stopped at the time limit of {result.time_limit_s:g} s" if result.stopped_by_time else ""
    lines.append(f"  evaluations    {opt.nfev} in {result.wall_time_s:.2f} s  (method {result.method}: {how}{stopped})")
    return "\n".join(lines)

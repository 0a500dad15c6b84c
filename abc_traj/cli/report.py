"""The report of a plan printed on the terminal: f and its terms, feasibility and why not,
clearance, peak torques, evaluations; the joint angles used; what the time-optimal timing saves."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

    from ..motion.collision import ExactClearance
    from ..motion.cost import CostTerms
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
    return (f"  time-optimal   {reference.duration_s:.4g} s on the same path, torque and velocity limits (toppra): "
            f"{reference.saved_s:.4g} s, {100 * reference.saved_fraction:.0f} % of the plan's "
            f"{plan_duration_s:.4g} s, left on the table  (its check: {check})")


def format_report(result: PlanResult, retimed: TimeOptimal | None = None) -> str:
    """A short table of the result: f and each term, feasibility, clearance, torques, effort.

    With ``retimed`` (the outputs show the time-optimal motion) every number is that motion's,
    and the planned timing's is given beside it, labelled.
    """
    import numpy as np

    from ..io.saved import describe_infeasibility
    from ..motion.cost import TERMS
    from ..planning.problem import DENSE_FACTOR

    s, problem, arm = result.solution, result.problem, result.problem.arm
    planned = _Numbers(s.terms, result.feasible, result.infeasibility, s.min_clearance_m, result.exact_clearance,
                       s.peak_torque_Nm, s.peak_velocity_rad_s, f"dense check, {DENSE_FACTOR}x samples")
    shown = planned if retimed is None else _Numbers(
        retimed.terms, retimed.feasible, retimed.infeasibility, retimed.min_clearance_m, retimed.exact_clearance,
        retimed.peak_torque_Nm, retimed.peak_velocity_rad_s,
        f"the retimed motion's check, {retimed.check_samples} samples on toppra's grid")

    def beside(text: str) -> str:  # the planned timing's number, where the motion shown is another
        return "" if retimed is None else f"   planned timing: {text}"

    t, before = shown.terms, planned.terms
    lines = [] if retimed is None else [
        f"  motion shown   the time-optimal timing of the plan's path ({retimed.duration_s:.4g} s, toppra); "
        "beside each number the planned timing's"]
    lines.append(f"  f      {t.f:12.6g}      (f_f {t.f_f:.6g} / f_ob {t.f_ob:.6g})" + beside(f"{before.f:.6g}"))
    for name, value in t.values.items():
        term = TERMS[name]
        lines.append(f"  {name:6s} {value:12.6g} {term.unit:4s} {term.description}"
                     f"  (weight {problem.term_weights[name]:g})" + beside(f"{before.values[name]:.6g}"))
    segments = f"{', '.join(f'{v:.4g}' for v in s.segment_times_s)} s"
    lines.append(f"  segments       {segments}" if retimed is None else f"  segments       -{beside(segments)}")
    coal = "" if shown.exact is None else "; coal on the URDF's collision geometry"
    lines.append(f"  feasible       {'yes' if shown.feasible else 'NO'}  ({shown.check}{coal})"
                 + beside("yes" if planned.feasible else "NO"))
    for broken in shown.infeasibility:
        lines.append(f"    {describe_infeasibility(broken)}")
    for reason in problem.no_feasible_motion:
        lines.append(f"    no motion can be feasible: {reason}")
    if problem.obstacles:
        links = "capsule links" if np.any(problem.link_radii_m) else "line links"

        def capsules(numbers: _Numbers) -> str:
            return f"{numbers.min_clearance_m * 1000:.2f} mm"

        optimised = f"{capsules(shown)}  (true obstacles, {links}; margin {problem.margin_m * 1000:g} mm)"
        if shown.exact is None:
            lines.append(f"  min clearance  {optimised}; not checked with coal (the URDF has no collision "
                         "geometry, or an obstacle's shape has no coal form)" + beside(capsules(planned)))
        else:
            lines.append(f"  min clearance  {shown.exact.describe()}")
            lines.append(f"                 {optimised}")
            if retimed is not None:
                lines.append(f"                 planned timing: {planned.exact.describe()}; {capsules(planned)}")
            if shown.exact.clearance_m <= 0 and problem.link_radius == "none":
                lines.append("    line links leave out the links' thickness: --link-radius urdf counts it")
    else:
        lines.append("  min clearance  - (no obstacles)")

    def peaks(values: np.ndarray, limits: np.ndarray, unit: str) -> str:
        return ", ".join(f"{name} {peak:.3g} " + (f"/ {limit:g} {unit}" if np.isfinite(limit) else f"{unit} (no limit)")
                         for name, peak, limit in zip(arm.joint_names, values, limits, strict=False))

    lines.append("  peak torque    " + peaks(shown.peak_torque_Nm, problem.torque_limits_Nm, "N·m")
                 + beside(peaks(planned.peak_torque_Nm, problem.torque_limits_Nm, "N·m")))
    lines.append("  peak speed     " + peaks(shown.peak_velocity_rad_s, problem.velocity_limits_rad_s, "rad/s")
                 + beside(peaks(planned.peak_velocity_rad_s, problem.velocity_limits_rad_s, "rad/s")))
    opt = result.optimizer
    local = "CMA-ES refinement and polish" if result.method == "hybrid" else "polish"
    polish = f", {opt.polish_nfev} in the {local}" if opt.polish_nfev else ""
    if result.time_scale != 1.0:
        lines.append(f"  timing         stretched x{result.time_scale:.6g} "
                     "so that the dense check keeps the torque and velocity limits"
                     f" (the search's best f: {opt.fun:.6g})")
    if result.colony_size:  # the bee colony methods
        how = f"{opt.nit} ABC cycles, {opt.nscout} scouts{polish}"
    else:  # a minimiser of abc_traj.optimize.registry (the report keeps its words of the flat layout)
        how = f"{opt.nit} iterations" if opt.nit else "a minimiser of abc_traj.optimize.registry"
    stopped = f"; stopped at the time limit of {result.time_limit_s:g} s" if result.stopped_by_time else ""
    lines.append(f"  evaluations    {opt.nfev} in {result.wall_time_s:.2f} s  (method {result.method}: {how}{stopped})")
    return "\n".join(lines)


@dataclass(frozen=True)
class _Numbers:
    """What the report gives of one motion: the plan's, or its retimed motion's."""

    terms: CostTerms
    feasible: bool
    infeasibility: tuple[dict, ...]
    min_clearance_m: float  # the capsule (or line) links'
    exact: ExactClearance | None  # coal's
    peak_torque_Nm: np.ndarray
    peak_velocity_rad_s: np.ndarray
    check: str  # which check found these


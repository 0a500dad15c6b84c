"""The fused evaluation: compiled (numba) kernels around one Pinocchio RNEA call per batch.

:meth:`PlanningProblem.evaluate_batch <abc_traj.planning.problem.PlanningProblem.evaluate_batch>` builds
every intermediate (trajectory coefficients, samples, chain points, distances, interval bounds)
with a few dozen numpy calls, which for a batch of 5 candidates cost several times the RNEA
itself. The optimiser only needs f and the constraint violation, so :class:`FusedEvaluator`
computes them in a few calls:

0. for an arm whose goal posture is free, :func:`goal_postures`: the goal angles of every candidate;
1. :func:`sample_motions`: the via-point polynomial coefficients (paper eqs. 4–17, the formulas of
   :class:`abc_traj.motion.trajectory.ViaPointTrajectory`) and q, q̇, q̈ at every sample, written straight
   into the (samples, n) arrays whose transposes Pinocchio reads without a copy;
2. ``pinocchio.rneaInParallel``: every torque; with obstacles of many vertices, on a helper
   thread while this one runs step 3 (Pinocchio holds the GIL, the kernels release it);
3. :func:`motion_terms`: plane kinematics, the links' gaps to every obstacle at the samples, f's
   terms but the torques', the joint-limit excess and, for the violation with obstacles, the
   swept lower bound on every gap between samples (:func:`abc_traj.motion.obstacles.swept_gaps`), one
   pass over the samples with nothing stored; :func:`joint_excess_between`: the joint-limit
   excess between the samples; :func:`velocity_excess_terms
   <abc_traj.motion.constraints.velocity.velocity_excess_terms>`: the velocity limits';
4. :func:`finish_terms`: the torque terms, f and the violation, summed in one fixed order.

Every shipped obstacle shape is a convex core (a point, a segment or a polygon) grown by its
curvature radius (:meth:`Obstacle.compiled_core <abc_traj.motion.obstacles.Obstacle.compiled_core>`),
and the kernels compute that core's signed distance to each link, a capsule of the link's radius
(a segment or polygon core first by its bounding circle: where that alone shows the link far
enough away, the distance is never needed, and f and the violation are the same to the bit).
The arithmetic follows the numpy evaluation term by term; ``tests/test_fused.py`` checks f and
the violation against it on random and on near-feasible candidates for every shape, with line
and capsule links. A shape or cost term of the user's without a compiled form is evaluated with
numpy (:func:`missing_compiled_form` says why).
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Sequence
from functools import partial
from typing import TYPE_CHECKING

import numba
import numpy as np
import pinocchio as pin

from ..model.plane_geometry import annulus
from .constraints.joints import JOINT_LIMIT_TOLERANCE_RAD
from .constraints.velocity import VelocityLimits, velocity_excess_terms
from .cost import PAPER_TERMS
from .obstacles import LARGEST_M, ConvexPolygon, Obstacle

if TYPE_CHECKING:
    from ..planning.problem import PlanningProblem

__all__ = ["FusedEvaluator", "missing_compiled_form", "compiled_obstacles", "goal_postures", "sample_motions",
           "motion_terms", "finish_terms", "joint_excess_between"]

SAMPLED, NOT_FINITE, NOT_POSITIVE_TIME = 0, 1, 2
_jit = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
_inline = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy", inline="always")

# A batch runs its RNEA on a helper thread while this one runs the kinematics and distances, when
# the process may use a second core, the batch has this many samples and the obstacles' cores this
# many vertices: with fewer, the distances cost less than the RNEA's hand-over between the threads
# (each wakes the other; measured in scripts/bench.py, whole runs of circles only were no faster).
OVERLAP_MIN_ROWS, OVERLAP_MIN_VERTICES = 400, 4
_SPARE_CORE = len(os.sched_getaffinity(0)) > 1 if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1) > 1


class _Helper:
    """A thread that runs one call at a time for the thread that made it: :meth:`start` hands it
    over, :meth:`result` waits for it (and raises what it raised). Two locks, not a pool's queue,
    since a batch's hand-over must cost microseconds; the waiting thread sleeps, so on a busy
    machine the call simply runs when a core is free."""

    def __init__(self) -> None:
        self._go, self._done = threading.Lock(), threading.Lock()
        self._go.acquire()
        self._done.acquire()
        self._call: Callable[[], object] | None = None
        self._out: tuple[bool, object] = (True, None)
        threading.Thread(target=self._serve, name="abc-traj RNEA", daemon=True).start()

    def _serve(self) -> None:
        while True:
            self._go.acquire()
            try:
                self._out = (True, self._call())
            except BaseException as exc:  # handed to the waiting thread
                self._out = (False, exc)
            self._done.release()

    def start(self, call: Callable[[], object]) -> None:
        self._call = call
        self._go.release()

    def result(self) -> object:
        self._done.acquire()
        ok, out = self._out
        if not ok:
            raise out
        return out


_helpers = threading.local()  # one helper per thread that evaluates, so that threads never share one
os.register_at_fork(after_in_child=lambda: _helpers.__dict__.clear())  # a forked child has no helper threads


def _helper() -> _Helper:
    helper = getattr(_helpers, "helper", None)
    if helper is None:
        helper = _helpers.helper = _Helper()
    return helper


@_jit
def sample_motions(X, q_start, q_goal, mp, fractions, q, qd, qdd, coefficients):
    """Fill q, qd, qdd (B·N, n) with the samples of B via-point motions, and coefficients
    (B, mp + 1, n, 6) with each segment's a0..a5; returns SAMPLED, or NOT_FINITE /
    NOT_POSITIVE_TIME (and fills nothing) for a bad X.

    X (B, D) holds via angles (mp·n), via velocities (mp·n), then mp + 1 segment times in s;
    q_start (n,) and q_goal (B, n) in rad (or (1, n): one goal for all); fractions (K,) the sample
    positions in [0, 1] of each segment. Segment s's first sample is segment s − 1's last and is written once, so
    N = (mp + 1)·(K − 1) + 1 rows per candidate.
    """
    batch, n, k_count = X.shape[0], q_start.shape[0], fractions.shape[0]
    per = (mp + 1) * (k_count - 1) + 1
    times0 = 2 * mp * n
    for b in range(batch):
        for d in range(X.shape[1]):
            if not math.isfinite(X[b, d]):
                return NOT_FINITE
        for i in range(mp + 1):
            if not X[b, times0 + i] > 0:
                return NOT_POSITIVE_TIME
    for b in range(batch):
        row = b * per
        goal = q_goal[b] if q_goal.shape[0] > 1 else q_goal[0]
        for j in range(n):
            position, velocity, acceleration = q_start[j], 0.0, 0.0
            for i in range(mp + 1):
                h = X[b, times0 + i]
                c0, c1, c2 = position, velocity, acceleration / 2
                if i < mp:  # quartic: meets the via point's angle and velocity
                    via, via_v = X[b, i * n + j], X[b, mp * n + i * n + j]
                    gap = via - c0 - c1 * h - c2 * h**2
                    gap_v = via_v - c1 - 2 * c2 * h
                    c3 = (4 * gap - h * gap_v) / h**3
                    c4 = (h * gap_v - 3 * gap) / h**4
                    c5 = 0.0
                    position, velocity = via, via_v
                    acceleration = 2 * c2 + 6 * c3 * h + 12 * c4 * h**2
                else:  # quintic: ends at the goal at rest
                    gap = goal[j] - c0 - c1 * h - c2 * h**2
                    gap_v = -c1 - 2 * c2 * h
                    gap_a = -2 * c2
                    c3 = (20 * gap - 8 * h * gap_v + h**2 * gap_a) / (2 * h**3)
                    c4 = (-30 * gap + 14 * h * gap_v - 2 * h**2 * gap_a) / (2 * h**4)
                    c5 = (12 * gap - 6 * h * gap_v + h**2 * gap_a) / (2 * h**5)
                coefficients[b, i, j, 0], coefficients[b, i, j, 1], coefficients[b, i, j, 2] = c0, c1, c2
                coefficients[b, i, j, 3], coefficients[b, i, j, 4], coefficients[b, i, j, 5] = c3, c4, c5
                first = 0 if i == 0 else 1
                # Power sums in rising order, as the numpy evaluation's matrix product adds them.
                d1, d2, d3, d4, d5 = c1, 2 * c2, 3 * c3, 4 * c4, 5 * c5
                e2, e3, e4, e5 = d2, 2 * d3, 3 * d4, 4 * d5
                for k in range(first, k_count):
                    s = h * fractions[k]
                    s2, s3 = s**2, s**3
                    s4, s5 = s**4, s**5
                    r = row + i * (k_count - 1) + k
                    q[r, j] = c0 + c1 * s + c2 * s2 + c3 * s3 + c4 * s4 + c5 * s5
                    qd[r, j] = d1 + d2 * s + d3 * s2 + d4 * s3 + d5 * s4
                    qdd[r, j] = e2 + e3 * s + e4 * s2 + e5 * s3
    return SAMPLED


@_jit
def goal_postures(X, first, point, lengths, annuli, link_angles, axis_signs, q_goal):
    """Goal joint angles (B, n) into ``q_goal`` of an arm with n ≥ 3 joints whose tip is at
    ``point`` (2,), m, for the posture parameters X[:, first:] (B, n − 2), rad: the map of
    :func:`abc_traj.model.plane_geometry.posture_angles` and :meth:`PlanarArm.ik_posture`, step by step.

    lengths (n,) the link lengths, m; annuli (n, 2) the inner and outer reach of the first k
    links in row k − 1, m; link_angles (n,) the links' plane angles at q = 0 and axis_signs (n,).
    """
    batch, n = q_goal.shape
    absolute = np.empty(n)
    for b in range(batch):
        tx, ty, elbow = point[0], point[1], 1.0
        for m in range(n, 2, -1):  # link m (1-based) from the outermost inwards
            s = min(max(X[b, first + m - 3] / np.pi, -1.0), 1.0)
            if m == 3:  # this parameter also chooses the elbow branch of links 1 and 2
                elbow = 1.0 if abs(s) <= 0.5 else -1.0
                s = 2.0 * s if abs(s) <= 0.5 else math.copysign(2.0 - 2.0 * abs(s), s)
            length, inner, outer = lengths[m - 1], annuli[m - 2, 0], annuli[m - 2, 1]
            rho = math.hypot(tx, ty)
            denom = 2.0 * rho * length
            cos_hi = (rho**2 + length**2 - inner**2) / denom if denom > 0 else 1.0
            cos_lo = (rho**2 + length**2 - outer**2) / denom if denom > 0 else -1.0
            psi_a = math.acos(min(max(cos_hi, -1.0), 1.0))
            psi_b = math.acos(min(max(cos_lo, -1.0), 1.0))
            psi = (1.0 if s >= 0 else -1.0) * (psi_a + abs(s) * (psi_b - psi_a))
            absolute[m - 1] = math.atan2(ty, tx) + psi
            tx, ty = tx - length * math.cos(absolute[m - 1]), ty - length * math.sin(absolute[m - 1])
        l1, l2 = lengths[0], lengths[1]
        bend = 0.0
        if l1 > 0 and l2 > 0:  # else a zero-length link: the bend does not move the tip
            bend = elbow * math.acos(min(max((tx**2 + ty**2 - l1**2 - l2**2) / (2.0 * l1 * l2), -1.0), 1.0))
        absolute[0] = math.atan2(ty, tx) - math.atan2(l2 * math.sin(bend), l1 + l2 * math.cos(bend))
        absolute[1] = absolute[0] + bend
        before = 0.0
        for j in range(n):  # joint angles wrapped to [−π, π)
            cumulative = absolute[j] - link_angles[j]
            q_goal[b, j] = (axis_signs[j] * (cumulative - before) + np.pi) % (2.0 * np.pi) - np.pi
            before = cumulative


@_inline
def _chain(q, r, arm, px, py, row):
    """Joint origins and tip (plane, m) of sample r into row ``row`` of px, py (2, n + 1)."""
    angle, x, y = 0.0, 0.0, 0.0
    px[row, 0], py[row, 0] = 0.0, 0.0
    for j in range(q.shape[1]):
        angle += arm[0, j] * q[r, j]
        link = angle + arm[1, j]
        x += math.cos(link) * arm[2, j]
        y += math.sin(link) * arm[2, j]
        px[row, j + 1], py[row, j + 1] = x, y


@_inline
def _point_distance_sq(ax, ay, bx, by, cx, cy):
    """Squared distance (m²) from the point (cx, cy) to the segment a → b, as
    :func:`abc_traj.motion.obstacles.geometry.segment_distances` computes the distance: the
    nearest of several is found on squares and rooted once (the root is monotone and correctly
    rounded, so the distance is the same to the bit)."""
    ux, uy = bx - ax, by - ay
    length_sq = ux * ux + uy * uy
    along = (cx - ax) * ux + (cy - ay) * uy
    # The clipped fraction along the segment, dividing only when it is inside (0, 1).
    if along <= 0 or not length_sq > 0:
        fraction = 0.0
    elif along >= length_sq:
        fraction = 1.0
    else:
        fraction = along / length_sq
    dx, dy = cx - (ax + fraction * ux), cy - (ay + fraction * uy)
    return dx * dx + dy * dy


@_inline
def _edge_height(x, y, normals, offsets, m, e):
    """Signed distance (m) of the point (x, y) to edge e's line of polygon m (positive outside)."""
    return x * normals[m, e, 0] + y * normals[m, e, 1] - offsets[m, e]


@_inline
def _largest_height(ax, ay, bx, by, normals, offsets, m, count, s):
    """The largest signed distance to polygon m's edge lines of the point at fraction s of a → b."""
    largest = -np.inf
    for e in range(count):
        h0 = _edge_height(ax, ay, normals, offsets, m, e)
        h1 = _edge_height(bx, by, normals, offsets, m, e)
        largest = max(largest, h0 + s * (h1 - h0))
    return largest


@_inline
def _segment_core_gap(ax, ay, bx, by, sx, sy, ex, ey):
    """Distance (m) from the link segment a → b to the segment core s → e: the nearest of the core's
    ends to the link and of the link's ends to the core, or 0 where the two cross at one interior
    point. Scalars only: an array argument costs reference counting on every call."""
    nearest_sq = min(_point_distance_sq(ax, ay, bx, by, sx, sy), _point_distance_sq(ax, ay, bx, by, ex, ey),
                     _point_distance_sq(sx, sy, ex, ey, ax, ay), _point_distance_sq(sx, sy, ex, ey, bx, by))
    cx, cy, lx, ly = ex - sx, ey - sy, bx - ax, by - ay
    sides_link = (cx * (ay - sy) - cy * (ax - sx)) * (cx * (by - sy) - cy * (bx - sx))
    sides_core = (lx * (sy - ay) - ly * (sx - ax)) * (lx * (ey - ay) - ly * (ex - ax))
    return 0.0 if sides_link < 0 and sides_core < 0 else math.sqrt(nearest_sq)


@_inline
def _polygon_core_gap(ax, ay, bx, by, cores, counts, normals, offsets, m):
    """Signed distance (m) from the link segment a → b to the counter-clockwise polygon core m
    (negative inside), whose edges have the outward unit ``normals[m]`` (V, 2) and ``offsets[m]``
    (V,)."""
    count = counts[m]
    nearest_sq = np.inf  # the nearest of its vertices to the link and of the link's ends to its edges
    for v in range(count):
        w = (v + 1) % count
        sx, sy, ex, ey = cores[m, v, 0], cores[m, v, 1], cores[m, w, 0], cores[m, w, 1]
        nearest_sq = min(nearest_sq, _point_distance_sq(ax, ay, bx, by, sx, sy),
                         _point_distance_sq(sx, sy, ex, ey, ax, ay), _point_distance_sq(sx, sy, ex, ey, bx, by))
    distance = math.sqrt(nearest_sq)
    # Inside, the deepest point of the link, where the largest of the edge lines' signed distances
    # is least (at an end or where two edges' lines cross); an edge line with both ends outside it
    # keeps the link out.
    for e in range(count):
        if _edge_height(ax, ay, normals, offsets, m, e) > 0 and _edge_height(bx, by, normals, offsets, m, e) > 0:
            return distance
    deepest = min(_largest_height(ax, ay, bx, by, normals, offsets, m, count, 0.0),
                  _largest_height(ax, ay, bx, by, normals, offsets, m, count, 1.0))
    for first in range(count):
        h0_first = _edge_height(ax, ay, normals, offsets, m, first)
        slope_first = _edge_height(bx, by, normals, offsets, m, first) - h0_first
        for second in range(first + 1, count):
            h0_second = _edge_height(ax, ay, normals, offsets, m, second)
            slope_second = _edge_height(bx, by, normals, offsets, m, second) - h0_second
            s = (h0_second - h0_first) / (slope_first - slope_second) if slope_first != slope_second else 0.0
            s = min(max(s, 0.0), 1.0) if math.isfinite(s) else 0.0
            deepest = min(deepest, _largest_height(ax, ay, bx, by, normals, offsets, m, count, s))
    return deepest if deepest < 0 else distance


def _core_kinds(counts: np.ndarray) -> np.ndarray:
    """The point, segment and polygon cores among ``counts`` (M,), as the kernels loop over them:
    row k holds how many of kind k there are, then their indices (3, M + 1)."""
    kinds = np.zeros((3, len(counts) + 1), np.int64)
    for k, of_kind in enumerate((counts == 1, counts == 2, counts >= 3)):
        indices = np.flatnonzero(of_kind)
        kinds[k, 0], kinds[k, 1: len(indices) + 1] = len(indices), indices
    return kinds


@_jit
def joint_excess_between(X, q, qd, per, mp, k_count, arm, true_limits, tolerance, terms, column):
    """Write joint j's limit excess between the samples into ``terms[b, column + j]`` (0 where it has no limits), as
    :func:`abc_traj.motion.trajectory.between_samples_range` and
    :meth:`abc_traj.motion.constraints.JointLimits.excess_between` has it; true_limits (3, n): lower and upper
    limits and span, rad. Intervals whose cubic cannot reach a limit (its extremes lie within
    4/27 · h (|q̇0| + |q̇1|) of its ends) are skipped."""
    batch, n = X.shape[0], q.shape[1]
    times0 = 2 * mp * n
    for b in range(batch):
        first = b * per
        for j in range(n):
            terms[b, column + j] = 0.0
            if not arm[3, j]:
                continue
            lower, upper = true_limits[0, j], true_limits[1, j]
            low, high = np.inf, -np.inf
            for r in range(first, first + per - 1):
                h = X[b, times0 + (r - first) // (k_count - 1)] / (k_count - 1)
                q0, q1, v0, v1 = q[r, j], q[r + 1, j], qd[r, j] * h, qd[r + 1, j] * h
                lo, hi = min(q0, q1), max(q0, q1)
                reach = 4.0 / 27.0 * (abs(v0) + abs(v1))
                if lo - reach > lower and hi + reach < upper:
                    continue
                c = 3 * (q1 - q0) - 2 * v0 - v1
                d = 2 * (q0 - q1) + v0 + v1
                root = math.sqrt(max(c * c - 3 * d * v0, 0.0))
                pivot = -(c + math.copysign(root, c))
                for k in range(2):
                    if k == 0:
                        u = pivot / (3 * d) if d != 0.0 else np.inf
                    else:
                        u = v0 / pivot if pivot != 0.0 else np.inf
                    if not (math.isfinite(u) and 0.0 < u < 1.0):
                        u = 0.0
                    value = q0 + u * (v0 + u * (c + u * d))
                    lo, hi = min(lo, value), max(hi, value)
                low, high = min(low, lo), max(high, hi)
            if low <= high:
                over = max(high - upper, lower - low)
                terms[b, column + j] = max(over - tolerance, 0.0) / true_limits[2, j]


# Binomial coefficients C(p, k) in row k: the k-th Taylor coefficient of Σ_p θ_p s^p about s0 is
# Σ_p θ_p C(p, k) s0^(p − k).
_BINOMIAL = np.array([[math.comb(p, k) for p in range(6)] for k in range(6)], float)


@_inline
def _add_link_angle(coefficients, b, i, link, arm, theta):
    """Add ``link``'s axis-signed joint polynomial (segment i of candidate b) to ``theta`` (6,),
    which holds the plane angle of the link before it: the plane angle of ``link``."""
    for p in range(6):
        theta[p] += arm[0, link] * coefficients[b, i, link, p]


@_jit
def _interval_motion(coefficients, b, i, start, h, arm, theta, movement, speed, acceleration):
    """Bounds over the interval [start, start + h] of segment i of candidate b (s) on how far,
    how fast and how sharply any point of each link moves (m, m/s, m/s²) into ``movement``,
    ``speed``, ``acceleration`` (n,): the Taylor terms of the plane angles at the interval's
    start (:meth:`ViaPointTrajectory.interval_bounds` and :meth:`PlanarArm.link_motion_bounds`)."""
    theta[:] = 0.0
    total_movement, total_speed, total_acceleration = 0.0, 0.0, 0.0
    for link in range(movement.shape[0]):
        _add_link_angle(coefficients, b, i, link, arm, theta)
        variation, rate, bend = 0.0, 0.0, 0.0
        h_below, h_power = 0.0, 1.0  # h^(order − 2) and h^(order − 1)
        for order in range(1, 6):
            value = 0.0  # Horner in start: the order-th Taylor coefficient at the interval's start
            for p in range(5, order - 1, -1):
                value = value * start + theta[p] * _BINOMIAL[order, p]
            term = abs(value)
            rate += term * order * h_power
            bend += term * order * (order - 1) * h_below
            h_below, h_power = h_power, h_power * h
            variation += term * h_power
        total_movement += arm[2, link] * variation
        total_speed += arm[2, link] * rate
        total_acceleration += arm[2, link] * (bend + rate**2)
        movement[link], speed[link], acceleration[link] = total_movement, total_speed, total_acceleration


@_jit
def _segment_movement(coefficients, b, i, duration, h, arm, theta, most_movement):
    """An upper bound (m) on :func:`_interval_motion`'s movement of each link over any interval of
    length h (s) of segment i of candidate b, which lasts ``duration`` (s), into ``most_movement``
    (n,): each Taylor term |θ⁽ᵏ⁾(s₀)|/k! at most Σ_p |θ_p|·C(p, k)·duration^(p − k)."""
    theta[:] = 0.0
    total = 0.0
    for link in range(most_movement.shape[0]):
        _add_link_angle(coefficients, b, i, link, arm, theta)
        variation, h_power = 0.0, 1.0
        for order in range(1, 6):
            bound = 0.0
            for p in range(5, order - 1, -1):
                bound = bound * duration + abs(theta[p]) * _BINOMIAL[order, p]
            h_power *= h
            variation += bound * h_power
        total += arm[2, link] * variation
        most_movement[link] = total
    return most_movement


@_inline
def _circle_gap(ax, ay, bx, by, circles, m):
    """Distance (m) from the link segment a → b to core m's bounding circle (centre, radius in
    ``circles[m]``; negative inside): never above the distance to the core."""
    return math.sqrt(_point_distance_sq(ax, ay, bx, by, circles[m, 0], circles[m, 1])) - circles[m, 2]


@_inline
def _core_gap(ax, ay, bx, by, cores, counts, normals, offsets, m):
    """Signed distance (m) from the link segment a → b to core m, of whichever kind."""
    if counts[m] == 1:
        return math.sqrt(_point_distance_sq(ax, ay, bx, by, cores[m, 0, 0], cores[m, 0, 1]))
    if counts[m] == 2:
        return _segment_core_gap(ax, ay, bx, by, cores[m, 0, 0], cores[m, 0, 1], cores[m, 1, 0], cores[m, 1, 1])
    return _polygon_core_gap(ax, ay, bx, by, cores, counts, normals, offsets, m)


@_jit
def _swept_low(g0, g1, movement, speed, acceleration, reach, h):
    """Lower bound (m) on a link's gap over an interval of length h (s) from its gaps g0, g1 at the
    ends, its motion bounds and its obstacle's inflated curvature radius ``reach`` plus the link's
    radius (:func:`abc_traj.motion.obstacles.swept_gaps`)."""
    first_order = 0.5 * (g0 + g1 - movement)
    nearest = reach + first_order
    curvature = acceleration + speed**2 / nearest if nearest > 0 else np.inf
    chord_low = min(g0, g1)
    if not math.isfinite(curvature):
        second_order = -np.inf
    elif curvature > 0:
        lowest_at = min(max(0.5 * h - (g1 - g0) / (curvature * h), 0.0), h)
        second_order = g0 + (g1 - g0) * lowest_at / h - 0.5 * curvature * lowest_at * (h - lowest_at)
    else:
        second_order = chord_low
    return max(first_order, min(second_order, chord_low))


@_jit
def motion_terms(X, q, coefficients, per, mp, k_count, arm, limits, shapes, link_radii, margin, with_swept, parts,
                 terms, obstacle_excess):
    """Everything of f and the violation but the torques, from the samples q (B·N, n) and the
    segments' coefficients (B, mp + 1, n, 6): f_q, f_c, the motion time T (s) and the deepest
    penetration (m) into ``parts`` (B, 4), joint j's joint-limit excess at the samples into
    ``terms[b, j]`` (0 where it has no limits) and, with ``with_swept``, the obstacle part of the
    violation into ``obstacle_excess`` (B,). :func:`finish_terms` adds the torques' part.

    arm (4, n): axis signs, link angles (rad) and lengths (m) at q = 0, and whether joint limits
    are given; limits (4, n): torque limits in N·m (NaN: none), the lower and upper joint limits
    kept while optimising and the true limits' span, rad; ``shapes`` the obstacles' compiled
    form (:func:`compiled_obstacles`); link_radii (n,) the links' capsule radii, m; margin the
    safety margin, m. It reads no torque, so it runs while Pinocchio computes them.

    The obstacle part is, for each obstacle, the deepest sampled depth in the inflated obstacle
    over its inflated size, plus the swept depth in the true obstacle over its size: over each
    interval between two samples, bounds on every link's movement, speed and acceleration and
    the larger of the first- and second-order lower bounds on each gap, never above the sampled
    gaps (:func:`abc_traj.motion.obstacles.swept_gaps`).
    """
    cores, counts, normals, offsets, reach, inflated_sizes, sizes, kinds, circles = shapes
    batch, n, count = X.shape[0], q.shape[1], counts.shape[0]
    times0 = 2 * mp * arm.shape[1]
    px, py = np.empty((2, n + 1)), np.empty((2, n + 1))  # chain points at the sample before and at this one
    gaps = np.empty((2, n, count))  # at the sample before and at this one, by the row's parity
    exact = np.empty((2, n, count), np.bool_)  # whether gaps holds the gap or a positive lower bound on it
    sampled, swept = np.empty(count), np.empty(count)
    theta = np.empty(6)
    movement, speed, acceleration, most_movement = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for b in range(batch):
        first = b * per
        # f_q and the joint-limit part
        f_q = 0.0
        for j in range(n):
            low, high = q[first, j], q[first, j]
            for r in range(first + 1, first + per):
                f_q += abs(q[r, j] - q[r - 1, j])
                low, high = min(low, q[r, j]), max(high, q[r, j])
            terms[b, j] = 0.0
            if arm[3, j]:
                terms[b, j] = max(max(high - limits[2, j], limits[1, j] - low) / limits[3, j], 0.0)
        # chain points, f_c, the gaps to each inflated obstacle and, between samples, the swept bound
        for m in range(count):
            sampled[m], swept[m] = np.inf, np.inf
        f_c, tip_x, tip_y = 0.0, 0.0, 0.0
        for r in range(first, first + per):
            now = (r - first) & 1
            before = 1 - now
            _chain(q, r, arm, px, py, now)
            x, y = px[now, n], py[now, n]
            if r > first:
                f_c += math.sqrt((x - tip_x) ** 2 + (y - tip_y) ** 2)
            tip_x, tip_y = x, y
            # The gaps of each link to each inflated obstacle (the shapes' numpy gaps,
            # abc_traj.motion.obstacles.geometry), one loop per kind of core (kinds: _core_kinds)
            # with only its own arithmetic inside, written out here: a loop that branches on the
            # kind, or a helper given arrays, costs several times the distances. A segment or
            # polygon core first gets the gap to its bounding circle; where that is positive it
            # stands in for the gap, which only counts where it is negative (the sampled depth)
            # or the swept bound needs it: with the swept bound, a gap the link's movement over
            # an interval of this segment could close is computed at once, and any other the swept
            # bound needs below.
            swept_here = with_swept and count and r > first
            if swept_here:
                interval = r - 1 - first
                i, kk = interval // (k_count - 1), interval % (k_count - 1)
                h = X[b, times0 + i] / (k_count - 1)
                if kk == 0:
                    _segment_movement(coefficients, b, i, X[b, times0 + i], h, arm, theta, most_movement)
            for j in range(n if count else 0):
                ax, ay, bx, by, radius = px[now, j], py[now, j], px[now, j + 1], py[now, j + 1], link_radii[j]
                closer = most_movement[j] if swept_here else (np.inf if with_swept else 0.0)
                for k in range(kinds[0, 0]):
                    m = kinds[0, k + 1]
                    gaps[now, j, m] = (math.sqrt(_point_distance_sq(ax, ay, bx, by, cores[m, 0, 0], cores[m, 0, 1]))
                                       - reach[m] - radius)
                    exact[now, j, m] = True
                for k in range(kinds[1, 0]):
                    m = kinds[1, k + 1]
                    low = _circle_gap(ax, ay, bx, by, circles, m) - reach[m] - radius
                    exact[now, j, m] = not low > closer
                    gaps[now, j, m] = low if low > closer else (_segment_core_gap(
                        ax, ay, bx, by, cores[m, 0, 0], cores[m, 0, 1], cores[m, 1, 0], cores[m, 1, 1])
                        - reach[m] - radius)
                for k in range(kinds[2, 0]):
                    m = kinds[2, k + 1]
                    low = _circle_gap(ax, ay, bx, by, circles, m) - reach[m] - radius
                    exact[now, j, m] = not low > closer
                    gaps[now, j, m] = low if low > closer else (
                        _polygon_core_gap(ax, ay, bx, by, cores, counts, normals, offsets, m) - reach[m] - radius)
                for m in range(count):
                    sampled[m] = min(sampled[m], gaps[now, j, m])
            if swept_here:
                # Where even the segment's largest movement keeps a link out of the true obstacle
                # (0.5·(g0 + g1 − V) ≥ −margin), its swept bound, which is never below that, adds
                # nothing to the violation (only a bound below −margin counts): such a pair is
                # skipped, and the interval's Taylor bounds are computed only for another.
                moving = False
                for j in range(n):
                    for m in range(count):
                        if not 0.5 * (gaps[before, j, m] + gaps[now, j, m] - most_movement[j]) < -margin:
                            continue
                        if not (exact[before, j, m] and exact[now, j, m]):  # a bounding circle's bound: the gaps
                            for row in (before, now):
                                if not exact[row, j, m]:
                                    gaps[row, j, m] = (_core_gap(px[row, j], py[row, j], px[row, j + 1],
                                                                 py[row, j + 1], cores, counts, normals, offsets, m)
                                                       - reach[m] - link_radii[j])
                                    exact[row, j, m] = True
                            if not 0.5 * (gaps[before, j, m] + gaps[now, j, m] - most_movement[j]) < -margin:
                                continue
                        if not moving:
                            _interval_motion(coefficients, b, i, h * kk, h, arm, theta, movement, speed, acceleration)
                            moving = True
                        swept[m] = min(swept[m], _swept_low(gaps[before, j, m], gaps[now, j, m], movement[j],
                                                            speed[j], acceleration[j], reach[m] + link_radii[j], h))
        penetration, obstacles = 0.0, 0.0
        for m in range(count):
            penetration = max(penetration, max(0.0, -sampled[m]))
            obstacles += max(0.0, -sampled[m]) / inflated_sizes[m]
            # the swept bound is never above the sampled gaps; the margin is kept at the samples only
            obstacles += max(0.0, -(min(swept[m], sampled[m]) + margin)) / sizes[m]
        t_total = 0.0
        for i in range(mp + 1):
            t_total += X[b, times0 + i]
        parts[b, 0], parts[b, 1], parts[b, 2], parts[b, 3] = f_q, f_c, t_total, penetration
        obstacle_excess[b] = obstacles


@_jit
def finish_terms(tau, per, limits, weights, gain, parts, terms, obstacle_excess, with_swept, f, violation):
    """f (B,) and the violation (B,) into ``f`` and ``violation`` from the torques tau (n, B·N) and
    :func:`motion_terms`' ``parts`` and ``obstacle_excess``: the torque terms, then ``terms``
    (B, T) in their order (joint limits at and between the samples, velocity limits) and, with
    ``with_swept``, the obstacle part; weights β1..β4, gain κ. The sums run in the order the
    single kernel before this split had, so f and the violation are the same to the bit."""
    n = tau.shape[0]
    for b in range(parts.shape[0]):
        first = b * per
        # f_ot and the torque part of the limit excess
        f_ot, excess = 0.0, 0.0
        for j in range(n):
            peak = 0.0
            for r in range(first, first + per):
                peak = max(peak, abs(tau[j, r]))
            limit = limits[0, j]
            if not math.isnan(limit):
                f_ot += max(0.0, peak - limit)
                excess += max((peak - limit) / limit, 0.0)
        for t in range(terms.shape[1]):
            excess += terms[b, t]
        f_f = weights[0] * f_ot + weights[1] * parts[b, 0] + weights[2] * parts[b, 1] + weights[3] * parts[b, 2]
        f[b] = f_f / (1.0 / (1.0 + gain * parts[b, 3]))
        violation[b] = excess + obstacle_excess[b] if with_swept else excess


def missing_compiled_form(problem: PlanningProblem) -> str | None:
    """Why the compiled kernels cannot evaluate ``problem`` (a cost term or an obstacle shape they
    do not know), or None where they can."""
    others = [name for name in problem.term_weights if name not in PAPER_TERMS]
    if others:
        return f"the cost term {others[0]!r} has no compiled form"
    for obstacle in problem.obstacles:
        if obstacle.compiled_core() is None:
            return f"the obstacle shape {type(obstacle).__name__} has no compiled form"
    return None


def _checked_core(obstacle: Obstacle) -> np.ndarray:
    """An obstacle's compiled core (V, 2), checked as the shipped shapes check theirs (a shape of
    the user's may give any): the kernels index and divide by what they are given."""
    core = np.asarray(obstacle.compiled_core(), float).reshape(-1, 2)
    sizes = np.array([obstacle.curvature_radius_m, obstacle.size_m], float)
    what = f"the compiled form of the obstacle {obstacle.describe()}"
    if len(core) == 0 or not np.all(np.abs(core) <= LARGEST_M) or not np.all(np.isfinite(sizes)) or sizes[1] <= 0:
        raise ValueError(f"{what} needs vertices within ±{LARGEST_M:g} m and a finite positive size")
    if len(core) < 3:
        return core
    try:
        return ConvexPolygon(tuple(map(tuple, core))).compiled_core()  # convex, made robust
    except ValueError as exc:
        raise ValueError(f"{what} is not a polygon the kernels can take: {exc}") from None


def compiled_obstacles(obstacles: Sequence[Obstacle], margin_m: float) -> tuple[np.ndarray, ...]:
    """The obstacles as the kernels read them, each a convex core grown by its curvature radius
    (:meth:`Obstacle.compiled_core <abc_traj.motion.obstacles.Obstacle.compiled_core>`): the cores'
    vertices (M, V, 2), padded, and their counts (M,), the polygon edges' outward unit normals
    (M, V, 2) and offsets (M, V), the curvature radii inflated by ``margin_m`` (M,), the
    inflated and true sizes that make depths relative (M,), m, and the cores by kind
    (:func:`_core_kinds`)."""
    cores = [_checked_core(o) for o in obstacles]
    most = max((len(c) for c in cores), default=1)
    vertices = np.zeros((len(cores), most, 2))
    normals, offsets = np.zeros((len(cores), most, 2)), np.zeros((len(cores), most))
    for m, core in enumerate(cores):
        vertices[m, : len(core)] = core
        if len(core) >= 3:  # as abc_traj.motion.obstacles.geometry.polygon_gaps has them
            edges = np.roll(core, -1, axis=0) - core
            unit = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1)[:, None]
            normals[m, : len(core)], offsets[m, : len(core)] = unit, np.sum(unit * core, axis=1)
    sizes = np.array([o.size_m for o in obstacles], float)
    reach = np.array([o.curvature_radius_m for o in obstacles], float) + margin_m
    counts = np.array([len(c) for c in cores], np.int64)
    circles = np.zeros((len(cores), 3))  # each core's bounding circle: centre and radius, m
    for m, core in enumerate(cores):
        centre = (core.min(axis=0) + core.max(axis=0)) / 2
        # grown by a few rounding errors, so that the circle holds every vertex as the kernels compute distances
        circles[m] = (*centre, np.sqrt(np.max(np.sum((core - centre) ** 2, axis=1))) * (1 + 1e-12) + 1e-15)
    return vertices, counts, normals, offsets, reach, sizes + margin_m, sizes, _core_kinds(counts), circles


class FusedEvaluator:
    """f and the violation (or the limit excess) of a problem's candidates in three or four calls
    (see the module)."""

    def __init__(self, problem: PlanningProblem) -> None:
        arm = problem.arm
        self.problem = problem
        self.mp = problem.via_points
        k = problem.samples_per_segment
        self.per_candidate = (self.mp + 1) * (k - 1) + 1
        self.fractions = np.linspace(0.0, 1.0, k)
        self.q_start = np.ascontiguousarray(problem.q_start, float)
        self.arm_table = np.array([arm.axis_signs, arm._link_angles_rad, arm.link_lengths_m,
                                   arm.position_limits_given], float)
        self.limits = np.array([problem.torque_limits_Nm, *problem._kept_limits_rad,
                                arm.position_upper_rad - arm.position_lower_rad], float)
        self.true_limits = np.array([arm.position_lower_rad, arm.position_upper_rad,
                                     arm.position_upper_rad - arm.position_lower_rad], float)
        speeds = [c for c in problem.constraints if isinstance(c, VelocityLimits)]
        self.velocity_limits = np.asarray(speeds[0].limits, float) if speeds else np.full(arm.n, np.nan)
        self.margin = float(problem.margin_m)
        self.shapes = compiled_obstacles(problem.obstacles, self.margin)
        self.vertices = int(self.shapes[1].sum())  # of all the obstacles' cores
        self.link_radii = np.ascontiguousarray(problem.link_radii_m, float)
        self.weights = np.array(problem.weights, float)
        self.gain = float(problem.penetration_gain_per_m)
        self.continuous = bool(arm._is_continuous.any())
        self.fixed_goal = None if problem.num_posture_params else np.array(problem.q_goal(np.zeros((1, 0))), float)
        if problem.num_posture_params:
            self.goal_point = np.asarray(arm.check_reachable(problem.goal_point), float)
            self.annuli = np.array([annulus(arm.link_lengths_m[:k]) for k in range(1, arm.n + 1)], float)

    def __call__(self, X: np.ndarray, violation: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(B, D) decision vectors → f (B,) and the torque/joint-limit excess (B,), or with
        ``violation`` the whole constraint violation (the excess plus the swept obstacle depths,
        as :meth:`PlanningProblem.evaluate_batch` has it); ValueError if X is not finite."""
        problem, arm = self.problem, self.problem.arm
        if type(X) is not np.ndarray or X.dtype != np.float64 or X.ndim != 2 or X.shape[1] != problem.dim:
            X = problem._as_batch(X)
        batch = X.shape[0]
        if problem.num_posture_params:
            q_goal = np.empty((batch, arm.n))
            goal_postures(X, problem.dim - problem.num_posture_params, self.goal_point, arm.link_lengths_m,
                          self.annuli, arm._link_angles_rad, arm.axis_signs, q_goal)
        else:
            q_goal = self.fixed_goal
        q, qd, qdd, coefficients = self._buffers(batch)
        status = sample_motions(X, self.q_start, q_goal, self.mp, self.fractions, q, qd, qdd, coefficients)
        if status == NOT_FINITE:
            problem._as_batch(X)  # raises its error for the non-finite entries
        elif status == NOT_POSITIVE_TIME:
            raise ValueError("segment times must be positive")
        config = arm.configuration(q) if self.continuous else q
        threads = arm.rnea_threads(len(q))
        # Eigen reads the transposes of these C-ordered arrays as column-major (n, rows): no copy.
        torques = partial(pin.rneaInParallel, threads, arm.pool, config.T, qd.T, qdd.T)
        overlap = threads == 1 and len(q) >= OVERLAP_MIN_ROWS and self.vertices >= OVERLAP_MIN_VERTICES and _SPARE_CORE
        if overlap:
            helper = _helper()
            helper.start(torques)  # the RNEA on another thread, while the kinematics below run here
        with_swept = bool(violation and len(problem.obstacles))
        n, terms = arm.n, np.empty((batch, 3 * arm.n))
        parts, obstacle_excess = np.empty((batch, 4)), np.empty(batch)
        motion_terms(X, q, coefficients, self.per_candidate, self.mp, len(self.fractions), self.arm_table,
                     self.limits, self.shapes, self.link_radii, self.margin, with_swept, parts, terms, obstacle_excess)
        joint_excess_between(X, q, qd, self.per_candidate, self.mp, len(self.fractions), self.arm_table,
                             self.true_limits, JOINT_LIMIT_TOLERANCE_RAD, terms, n)
        velocity_excess_terms(qd, self.per_candidate, self.velocity_limits, terms, 2 * n)
        tau = helper.result() if overlap else torques()
        f, excess = np.empty(batch), np.empty(batch)
        finish_terms(tau, self.per_candidate, self.limits, self.weights, self.gain, parts, terms, obstacle_excess,
                     with_swept, f, excess)
        return f, excess

    def _buffers(self, batch: int) -> tuple[np.ndarray, ...]:
        """Fresh sample and coefficient arrays for a batch (fresh, so that threads sharing a
        problem never share them)."""
        n = self.problem.arm.n
        shape = (batch * self.per_candidate, n)
        return np.empty(shape), np.empty(shape), np.empty(shape), np.empty((batch, self.mp + 1, n, 6))

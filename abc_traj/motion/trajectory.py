"""Via-point joint trajectories (paper eqs. 4–17), for a batch of candidates at once.

A motion starts at rest at ``q_start``, passes mp ≥ 1 via points with given angles and velocities,
and ends at rest at ``q_goal``. Segments 0..mp−1 are quartics: they start with the previous
segment's end acceleration (0 for the first) and meet the next via point's angle and velocity.
The last segment is a quintic that ends with zero velocity and acceleration. Position, velocity
and acceleration are therefore continuous everywhere.

Coefficients are solved in closed form; every array carries a leading batch axis B, so a whole
colony of candidates is built and sampled with numpy, with no loop over samples or candidates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ViaPointTrajectory", "Samples", "IntervalBounds", "between_samples_range"]

_DEGREE = 5  # coefficients a0..a5 per segment; quartics have a5 = 0
_POWERS = np.arange(_DEGREE + 1)


@dataclass(frozen=True)
class Samples:
    """Sampled motions: times (B, N) in s; q (rad), qd (rad/s), qdd (rad/s²) of shape (B, N, n)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True)
class IntervalBounds:
    """Bounds over each interval between two consecutive samples (see
    :meth:`ViaPointTrajectory.interval_bounds`): step h (B, N − 1) in s and, each (B, N − 1, n),
    the total variation ∫|θ̇| dt (rad), the largest |θ̇| (rad/s) and the largest |θ̈| (rad/s²)."""

    step_s: np.ndarray
    variation: np.ndarray
    peak_rate: np.ndarray
    peak_acceleration: np.ndarray


@dataclass(frozen=True)
class ViaPointTrajectory:
    """A batch of B via-point trajectories of n joints with S = mp + 1 segments.

    Attributes
    ----------
    coefficients : (B, S, n, 6) array
        Polynomial coefficients a0..a5 of each segment in its local time (rad, rad/s, …).
    segment_times_s : (B, S) array
        Duration of each segment in s.
    """

    coefficients: np.ndarray
    segment_times_s: np.ndarray

    @classmethod
    def from_via_points(
        cls,
        q_start: np.ndarray,
        via_q: np.ndarray,
        via_qd: np.ndarray,
        q_goal: np.ndarray,
        segment_times_s: np.ndarray,
    ) -> ViaPointTrajectory:
        """Solve the segment coefficients for a batch of candidates.

        Parameters
        ----------
        q_start : (n,) or (B, n) start angles in rad (the motion starts at rest).
        via_q : (B, mp, n) via-point angles in rad.
        via_qd : (B, mp, n) via-point velocities in rad/s.
        q_goal : (n,) or (B, n) goal angles in rad (the motion ends at rest).
        segment_times_s : (B, mp + 1) segment durations in s, all > 0.
        """
        via_q = np.asarray(via_q, float)
        via_qd = np.asarray(via_qd, float)
        times = np.asarray(segment_times_s, float)
        batch, mp, n = via_q.shape
        if mp < 1:
            raise ValueError("a via-point trajectory needs at least one via point")
        if via_qd.shape != via_q.shape or times.shape != (batch, mp + 1):
            raise ValueError(
                f"via_qd must have shape {via_q.shape} and segment_times_s shape {(batch, mp + 1)}"
            )
        if not np.all(times > 0):
            raise ValueError("segment times must be positive")
        q_start = np.broadcast_to(np.asarray(q_start, float), (batch, n))
        q_goal = np.broadcast_to(np.asarray(q_goal, float), (batch, n))

        coefficients = np.zeros((batch, mp + 1, n, _DEGREE + 1))
        position, velocity, acceleration = q_start, np.zeros((batch, n)), np.zeros((batch, n))
        for i in range(mp):  # quartic segments: start state given, end angle and velocity given
            h = times[:, i, None]
            a0, a1, a2 = position, velocity, acceleration / 2
            gap = via_q[:, i] - a0 - a1 * h - a2 * h**2
            gap_velocity = via_qd[:, i] - a1 - 2 * a2 * h
            a3 = (4 * gap - h * gap_velocity) / h**3
            a4 = (h * gap_velocity - 3 * gap) / h**4
            coefficients[:, i, :, :5] = np.stack([a0, a1, a2, a3, a4], axis=-1)
            position, velocity = via_q[:, i], via_qd[:, i]
            acceleration = 2 * a2 + 6 * a3 * h + 12 * a4 * h**2
        # Quintic last segment: ends at the goal with zero velocity and acceleration.
        h = times[:, mp, None]
        b0, b1, b2 = position, velocity, acceleration / 2
        gap = q_goal - b0 - b1 * h - b2 * h**2
        gap_velocity = -b1 - 2 * b2 * h
        gap_acceleration = -2 * b2
        b3 = (20 * gap - 8 * h * gap_velocity + h**2 * gap_acceleration) / (2 * h**3)
        b4 = (-30 * gap + 14 * h * gap_velocity - 2 * h**2 * gap_acceleration) / (2 * h**4)
        b5 = (12 * gap - 6 * h * gap_velocity + h**2 * gap_acceleration) / (2 * h**5)
        coefficients[:, mp] = np.stack([b0, b1, b2, b3, b4, b5], axis=-1)
        return cls(coefficients, times)

    # ------------------------------------------------------------------------------ shape
    @property
    def batch_size(self) -> int:
        return self.coefficients.shape[0]

    @property
    def num_segments(self) -> int:
        return self.coefficients.shape[1]

    @property
    def duration_s(self) -> np.ndarray:
        """(B,) total motion time t_T in s."""
        return self.segment_times_s.sum(axis=1)

    @property
    def segment_starts_s(self) -> np.ndarray:
        """(B, S) start time of each segment in s."""
        return np.cumsum(self.segment_times_s, axis=1) - self.segment_times_s

    def __getitem__(self, index) -> ViaPointTrajectory:
        """The sub-batch ``index`` (an int keeps a batch of one)."""
        index = np.atleast_1d(np.arange(self.batch_size)[index])
        return ViaPointTrajectory(self.coefficients[index], self.segment_times_s[index])

    # --------------------------------------------------------------------------- sampling
    def sample(self, samples_per_segment: int) -> Samples:
        """Sample every segment at K uniformly spaced local times, shared end points once.

        Returns :class:`Samples` with N = S·(K − 1) + 1 samples per candidate.
        """
        k = int(samples_per_segment)
        if k < 2:
            raise ValueError("samples_per_segment must be at least 2")
        local = self.segment_times_s[:, :, None] * np.linspace(0.0, 1.0, k)  # (B, S, K)
        q, qd, qdd = _polynomial_values(self.coefficients, local)  # each (B, S, K, n)
        absolute = local + self.segment_starts_s[:, :, None]

        def join(values: np.ndarray) -> np.ndarray:
            # Segment s's first sample is segment s−1's last: keep it once.
            head = values[:, 0, :1]
            tail = values[:, :, 1:].reshape((values.shape[0], -1) + values.shape[3:])
            return np.concatenate([head, tail], axis=1)

        return Samples(join(absolute[..., None])[..., 0], join(q), join(qd), join(qdd))

    def interval_bounds(self, samples_per_segment: int, mixing: np.ndarray | None = None) -> IntervalBounds:
        """Bounds on the motion between consecutive samples of the grid of :meth:`sample`.

        For θ = ``mixing`` @ q (``mixing`` (n, n), default the identity: the joint angles) and
        each of the N − 1 intervals [t_k, t_k + h], the polynomial is expanded about t_k,
        θ(t_k + s) = Σ_m c_m s^m with c_m = θ^(m)(t_k) / m!, and bounded term by term in absolute
        value over s ∈ [0, h]. The bounds are exact arithmetic on the degree-5 segments: no
        motion between two samples can exceed them.
        """
        k = int(samples_per_segment)
        if k < 2:
            raise ValueError("samples_per_segment must be at least 2")
        coefficients = self.coefficients
        if mixing is not None:
            coefficients = np.einsum("ij,bsjp->bsip", np.asarray(mixing, float), coefficients)
        steps = self.segment_times_s / (k - 1)  # (B, S) interval length h per segment
        local = steps[:, :, None] * np.arange(k - 1)  # (B, S, K − 1) interval starts
        derivatives = np.stack(_polynomial_values(coefficients, local, orders=_DEGREE + 1)[1:])
        m = _POWERS[1:, None, None, None, None]  # orders 1..5, broadcast over (B, S, K − 1, n)
        taylor = np.abs(derivatives) / np.cumprod(_POWERS[1:])[:, None, None, None, None]
        h = steps[None, :, :, None, None]
        batch, n = self.batch_size, coefficients.shape[2]

        def flat(a: np.ndarray) -> np.ndarray:
            return a.reshape(batch, -1, n)

        return IntervalBounds(
            step_s=np.repeat(steps, k - 1, axis=1),
            variation=flat((taylor * h**m).sum(axis=0)),
            peak_rate=flat((taylor * m * h ** (m - 1)).sum(axis=0)),
            peak_acceleration=flat((taylor * m * (m - 1) * h ** np.maximum(m - 2, 0))[1:].sum(axis=0)),
        )

    def evaluate(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q̇, q̈ at arbitrary times.

        Parameters
        ----------
        t_s : (M,) or (B, M) times in s; times outside [0, t_T] are clamped to it (the arm is at
            rest before and after the motion).

        Returns
        -------
        q, qd, qdd : (B, M, n) arrays in rad, rad/s, rad/s².
        """
        t = np.broadcast_to(np.asarray(t_s, float), (self.batch_size,) + np.shape(t_s)[-1:])
        t = np.clip(t, 0.0, self.duration_s[:, None])
        starts = self.segment_starts_s
        segment = np.clip((t[:, :, None] >= starts[:, None, 1:]).sum(axis=-1), 0, self.num_segments - 1)
        rows = np.arange(self.batch_size)[:, None]
        local = t - starts[rows, segment]
        coefficients = self.coefficients[rows, segment]  # (B, M, n, 6)
        return _polynomial_values(coefficients, local[..., None], per_point=True)


def _polynomial_values(coefficients: np.ndarray, t: np.ndarray, per_point: bool = False, orders: int = 3):
    """Values and derivatives (orders 0 .. ``orders`` − 1) of degree-5 polynomials.

    With ``per_point=False``: coefficients (B, S, n, 6), t (B, S, K) → (B, S, K, n) arrays.
    With ``per_point=True``: coefficients (B, M, n, 6), t (B, M, 1) → (B, M, n) arrays.
    """
    powers = t[..., None] ** _POWERS  # (..., K, 6); K = 1 when per_point
    values = []
    c = coefficients
    for order in range(orders):
        # A stacked matrix product (…, K, p) @ (…, p, n) is much faster than einsum at these sizes.
        product = powers[..., : _DEGREE + 1 - order] @ np.swapaxes(c, -1, -2)
        values.append(product[..., 0, :] if per_point else product)
        c = c[..., 1:] * _POWERS[1 : _DEGREE + 1 - order]
    return tuple(values)


def between_samples_range(q: np.ndarray, qd: np.ndarray, step_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest angle (B, N − 1, n) over each interval between consecutive samples.

    ``q`` (rad) and ``qd`` (rad/s) are (B, N, n) samples, ``step_s`` (B, N − 1) the intervals.
    Each interval's motion is taken as the cubic through its end angles and velocities (Hermite),
    whose extremes are in closed form. The cubic is within h⁴/384 · max|q⁗| of the motion: at 50
    samples per segment about 1e-9 rad on a 0.1 s segment and up to 1e-4 rad on an 8 s one, where
    the samples alone miss a turn between them entirely.
    """
    h = step_s[..., None]
    q0, q1, v0, v1 = q[:, :-1], q[:, 1:], qd[:, :-1] * h, qd[:, 1:] * h
    c = 3 * (q1 - q0) - 2 * v0 - v1  # H(u) = q0 + v0 u + c u² + d u³ for u ∈ [0, 1]
    d = 2 * (q0 - q1) + v0 + v1
    root = np.sqrt(np.maximum(c * c - 3 * d * v0, 0.0))
    pivot = -(c + np.copysign(root, c))  # roots of H' = v0 + 2 c u + 3 d u², without cancellation
    with np.errstate(divide="ignore", invalid="ignore"):
        turns = [pivot / (3 * d), v0 / pivot]
    low, high = np.minimum(q0, q1), np.maximum(q0, q1)
    for u in turns:
        u = np.where(np.isfinite(u) & (u > 0) & (u < 1), u, 0.0)
        value = q0 + u * (v0 + u * (c + u * d))
        low, high = np.minimum(low, value), np.maximum(high, value)
    return low, high

"""The default planner (docs/METHOD.md §6): a bee colony explores, CMA-ES refines, wait snaps, SLSQP and
Nelder–Mead polish, the timing is repaired at the dense check. Its settings are a :class:`HybridSettings`;
:data:`HYBRID` holds the defaults, measured by ``scripts/study_planner.py`` on random arms and
scenes, and ``scripts/study_planner.py --variant`` compares other settings with them.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeResult

from ..optimize import abc, refine
from ..optimize import rules as abc_rules
from ..optimize.registry import TimeUp
from .problem import PlanningProblem
from .timing_repair import stretch_timing

__all__ = ["HybridSettings", "HYBRID", "Recorder", "LaunchFace", "launched", "waits", "run", "REPAIR_SHARE",
           "REPAIR_MIN_EVALS", "reporter", "evaluations_within", "repair_evaluations"]

REPAIR_SHARE = 0.02  # share of the budget kept for stretching the timing at the dense check
REPAIR_MIN_EVALS = 250  # but at least this (three rounds of 8 dense candidates), small budgets allowing


@dataclass(frozen=True)
class HybridSettings:
    """Settings of the default planner; shares are of the search budget (all but the repair's)."""

    colony: int = 20  # bees in the global phase
    guidance: float = 1.5  # C of the gbest-guided move
    global_share: float = 0.3  # share for the bee colony
    starts: int = 2  # distinct food sources refined one by one
    start_distance: float = 0.25  # how far apart they lie at least, share of the bounds' widths
    start_share: float = 0.06  # share for each of them, and for each launch restart
    launch_velocities: tuple[bool, ...] = (True, False)  # launch restarts: via velocity kept, then zero
    sigma: float = 0.05  # initial CMA-ES step, share of each bound's width
    epsilon_power: float = 3.0  # the colony's tolerance on violations shrinks as (1 − t/T)^3 ...
    epsilon_share: float = 0.8  # ... to 0 at this share of its budget
    face_share: float = 0.6  # share for a second search, on the launch face (0: none)
    face_offset: float = 0.025  # the via's reach there, share of its bounds' widths (:class:`LaunchFace`)
    converged_step: float = 1e-4  # a refinement has converged when its largest step is below this share of widths
    population_growth: float = 2.0  # the last one restarts then with this many times the candidates (2: IPOP)
    penalty: float = 1000.0  # refinements rank by f + penalty·|best f so far|·violation (0: by Deb's rules)
    polish_generations: int = 20  # the finish restarts only while this many generations fit; then a
    # Nelder–Mead polish of its best point takes the rest (0: restarts to the end)
    slsqp_steps: int = 5  # the finish keeps steps·(D + 1) evaluations for SLSQP on the constraints' slacks,
    # first in the polish (0: Nelder–Mead alone)
    wait_snaps: bool = True  # the polish first tries the box search's best with its first segment a wait
    # (:func:`waits`)
    own_finish: float = 0.0  # share of each search's last refinement it runs itself; the rest of both goes to
    # the search with the better plan then (1: each search to its end, 0: all to the better one)
    periodic_posture: bool = True  # refinements and polishes take the goal posture's periodic parameter round
    # its whole circle from their start, wrapped back (false: within the problem's box, cut at ±π)

    def __post_init__(self) -> None:
        shares = ("global_share", "start_share", "sigma", "epsilon_share", "face_offset")
        bad = [name for name in shares if not 0 < getattr(self, name) <= 1]
        bad += [name for name in ("start_distance", "face_share") if not 0 <= getattr(self, name) < 1]
        bad += [name for name in ("own_finish",) if not 0 <= getattr(self, name) <= 1]
        bad += [name for name in ("colony", "starts", "polish_generations", "slsqp_steps")
                if getattr(self, name) < (2 if name == "colony" else 0)]
        bad += [name for name in ("guidance", "epsilon_power", "penalty") if not getattr(self, name) >= 0]
        bad += [name for name in ("converged_step", "population_growth") if not getattr(self, name) > 0]
        if bad:
            raise ValueError(f"hybrid settings out of range: {', '.join(bad)}")

    @classmethod
    def parse(cls, text: str) -> HybridSettings:
        """Settings from ``"name=value, ..."`` over the defaults, e.g. ``"starts=6, sigma=0.1"``;
        a tuple is written with ``+`` between its items (``launch_velocities=true+false``, or empty)."""
        fields = {field.name: field for field in dataclasses.fields(cls)}
        changes: dict[str, object] = {}
        for item in filter(None, (part.strip() for part in text.split(","))):
            name, _, value = (part.strip() for part in item.partition("="))
            if name not in fields or not _:
                raise ValueError(f"not a hybrid setting: {item!r} (settings: {', '.join(fields)})")
            default = getattr(HYBRID, name)
            try:
                if isinstance(default, tuple):
                    changes[name] = tuple(_boolean(v) for v in filter(None, value.split("+")))
                elif isinstance(default, bool):
                    changes[name] = _boolean(value)
                else:
                    changes[name] = type(default)(value)
            except ValueError:
                kind = {bool: "true or false", int: "a whole number", float: "a number",
                        tuple: "true or false, joined by +"}[type(default)]
                raise ValueError(f"hybrid setting {name} takes {kind}, not {value!r}") from None
        return dataclasses.replace(HYBRID, **changes)

    def label(self) -> str:
        """The settings that differ from the defaults, in :meth:`parse`'s form ('' for none)."""
        changed = [(f.name, getattr(self, f.name)) for f in dataclasses.fields(self)
                   if getattr(self, f.name) != getattr(HYBRID, f.name)]
        return ", ".join(f"{name}={_text(value)}" for name, value in changed)


def _text(value: object) -> str:
    """A setting's value as :meth:`HybridSettings.parse` reads it."""
    if isinstance(value, tuple):
        return "+".join(_text(item) for item in value)
    return str(value).lower() if isinstance(value, bool) else str(value)


def _boolean(text: str) -> bool:
    if text.lower() not in ("true", "false"):
        raise ValueError(text)
    return text.lower() == "true"


HYBRID = HybridSettings()


class Recorder:
    """Counts every evaluation of a vectorised (f, violation) function, keeps the best point in
    Deb's order and, with ``history``, every value in order. With ``deadline_s`` (a
    ``time.perf_counter()`` value) it raises :class:`TimeUp` instead of evaluating once that time
    has passed and a best point is known."""

    def __init__(self, func: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], history: bool = True,
                 deadline_s: float | None = None):
        self.func, self.keeps_history, self.deadline_s = func, history, deadline_s
        self.values: list[np.ndarray] = []
        self.violations: list[np.ndarray] = []
        self.nfev = 0
        self.best: tuple[np.ndarray | None, float, float] = (None, np.inf, np.inf)

    def __call__(self, X: np.ndarray, **options: object) -> tuple[np.ndarray, ...]:
        if self.deadline_s is not None and self.best[0] is not None and time.perf_counter() > self.deadline_s:
            raise TimeUp
        out = self.func(X, **options)
        f, v = out[:2]
        if self.keeps_history:
            self.values.append(f)
            self.violations.append(v)
        self.nfev += len(f)
        b = int(refine.deb_order(f, v)[0])
        if self.best[0] is None or abc.deb_better(f[b], v[b], self.best[1], self.best[2]):
            self.best = (np.array(X[b], float), float(f[b]), float(v[b]))
        return out

    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """Best value and its violation after each evaluation, in Deb's order."""
        if not self.keeps_history:
            raise ValueError("this recorder keeps no history (history=False)")
        f, v = np.concatenate(self.values), np.concatenate(self.violations)
        best_f, best_v = np.empty_like(f), np.empty_like(v)
        bf, bv = np.inf, np.inf
        for i, (fi, vi) in enumerate(zip(f.tolist(), v.tolist(), strict=True)):
            if abc_rules.better(fi, vi, bf, bv):
                bf, bv = fi, vi
            best_f[i], best_v[i] = bf, bv
        return best_f, best_v


class EpsilonLevel:
    """Deb's rules with a tolerance: violations up to ε count as none (Takahama and Sakai's
    ε-constrained method). ε starts at the violation of the best fifth of the first batch and
    shrinks as (1 − t/T)^power to 0 after T evaluations, so the colony can cross thin infeasible
    walls between basins early and ends under the plain rules."""

    def __init__(self, func: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], evals: float, power: float):
        self.func, self.evals, self.power = func, evals, power
        self.nfev, self.epsilon0 = 0, None

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, v = self.func(X)
        if self.epsilon0 is None:
            self.epsilon0 = float(np.quantile(v, 0.2, method="higher"))
        epsilon = self.epsilon0 * max(0.0, 1.0 - self.nfev / self.evals) ** self.power
        self.nfev += len(f)
        return f, np.maximum(v - epsilon, 0.0)


def launched(problem: PlanningProblem, x: np.ndarray, keep_velocity: bool, shift_time: bool = True) -> np.ndarray:
    """``x`` with its first via point moved onto the start and the first segment at its shortest,
    the second taking the time of both (or its own, without ``shift_time``); the via velocity kept, or zero.

    The first segment starts at rest with no acceleration (docs/METHOD.md §2), so a shortest one
    that ends near the start hands the next segment a chosen acceleration: a family of motions
    on a face of the bounds that the colony seldom samples and refinements from inside do not reach.
    """
    n, layout = problem.arm.n, problem.layout
    low, high = problem.bounds[:, 0], problem.bounds[:, 1]
    first = layout.segment_times.start  # index of T1
    out = np.array(x, float)
    out[:n] = problem.q_start
    if not keep_velocity:
        out[layout.via_velocities.start : layout.via_velocities.start + n] = 0.0
    if shift_time:
        out[first + 1] += out[first] - low[first]
    out[first] = low[first]
    return np.clip(out, low, high)


def waits(problem: PlanningProblem, x: np.ndarray) -> np.ndarray:
    """Three snaps of ``x`` onto a first segment that waits at the start for its shortest time:
    launched at rest, launched with its via velocity, and at rest with the second segment's time
    unchanged (rows of a (3, D) array).

    Where the best plan waits first (the free 2R case's does), the joint travel has a kink at
    the first via and f is nearly flat around it, so refinements end close to the wait but not
    on it; one evaluation of each snap lands there exactly (docs/METHOD.md §6).
    """
    return np.array([launched(problem, x, False), launched(problem, x, True), launched(problem, x, False, False)])


class LaunchFace:
    """The launch face (first segment at its shortest) in coordinates where it is smooth.

    There the first via's angles set the acceleration a that the first segment, a quartic from
    rest with no acceleration, hands the second: over T with end velocity v and end offset D from
    the start, a = (6 v T − 12 D) / T² (docs/METHOD.md §6), so a small change of D is a large one
    of a and of the rest of the motion. The face's coordinates are the decision vector without T1,
    with a (rad/s²) in place of the first via's angles, boxed to ±12 s w / T² for a reach s of
    each angle's bounds' width w; a point maps back to the decision vector with D = v T / 2 − a T² / 12,
    clipped into its bounds, and the first via's angles the joint margin inside the joint limits
    (a via on a limit, moving out of the range, passes it between two samples).
    """

    def __init__(self, problem: PlanningProblem, reach: float):
        n = problem.arm.n
        self.q_start, self.n, self.via_velocity_index = problem.q_start, n, problem.layout.via_velocities.start
        self.layout, self.full_bounds = problem.layout, problem.bounds
        margin = problem.joint_margin_rad
        inside = np.column_stack([problem.arm.position_lower_rad + margin, problem.arm.position_upper_rad - margin])
        self.via_bounds = np.where(inside[:, :1] < inside[:, 1:], inside, problem.bounds[:n])
        self.t1 = problem.layout.segment_times.start
        self.keep = np.delete(np.arange(len(problem.bounds)), self.t1)
        self.shortest_s = problem.bounds[self.t1, 0]
        widths = np.diff(problem.bounds[:n], axis=1)[:, 0]
        reach_rad_s2 = 12 * reach * widths / self.shortest_s**2
        self.bounds = problem.bounds[self.keep].copy()
        self.bounds[:n] = np.column_stack([-reach_rad_s2, reach_rad_s2])
        self.periods = problem.layout.periods[self.keep]

    def to_x(self, Y: np.ndarray) -> np.ndarray:
        """Face points (B, D − 1) → decision vectors (B, D), periodic entries wrapped onto their circle."""
        n, T, v = self.n, self.shortest_s, self.via_velocity_index
        X = np.empty((len(Y), len(self.full_bounds)))
        X[:, self.keep] = Y
        X[:, self.t1] = T
        X[:, :n] = np.clip(self.q_start + X[:, v : v + n] * T / 2 - Y[:, :n] * T**2 / 12,
                           self.via_bounds[:, 0], self.via_bounds[:, 1])
        return np.clip(self.layout.wrapped(X), self.full_bounds[:, 0], self.full_bounds[:, 1])


def evaluations_within(problem: PlanningProblem, seconds: float, colony_size: int, seed: int | None) -> tuple[int, int]:
    """How many evaluations of ``problem`` fit in ``seconds``, from the time of batches of random
    candidates (after one that loads the compiled kernels) for a twentieth of that time, at most
    0.05 s: (evaluations, evaluations the estimate spent). It keeps a fifth of the time in hand,
    since the refinements' smaller batches cost more per candidate than the colony's."""
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(6)[5])
    low, high = problem.bounds[:, 0], problem.bounds[:, 1]
    problem.evaluate(rng.uniform(low, high, size=(1, problem.dim)))
    started, batches, elapsed = time.perf_counter(), 0, 0.0
    while batches < 4 or (elapsed < min(0.05, seconds / 20) and batches < 64):
        problem.evaluate(rng.uniform(low, high, size=(colony_size, problem.dim)))
        batches, elapsed = batches + 1, time.perf_counter() - started
    return int(0.8 * seconds * batches * colony_size / elapsed), 1 + batches * colony_size


def repair_evaluations(max_evals: int) -> int:
    """The evaluations of a budget kept for the timing repair (:func:`stretch_timing`)."""
    return max(int(REPAIR_SHARE * max_evals), min(REPAIR_MIN_EVALS, max_evals // 4))


def run(problem: PlanningProblem, settings: HybridSettings, colony_size: int, max_evals: int, seed: int | None,
        limit: int | None, progress: Callable[[int, float], object] | None, time_limit_s: float | None = None,
        ) -> tuple[OptimizeResult, np.ndarray, float, int]:
    """Plan ``problem``: returns (result, repaired x, time scale, repair evaluations).

    With ``time_limit_s`` the budget is the smaller of ``max_evals`` and the evaluations that fit
    in that time (:func:`evaluations_within`, whose own evaluations count too), and the search
    stops where the time is up with the best point so far; the timing repair follows.
    """
    started = time.perf_counter()
    pilot_nfev = 0
    if time_limit_s is not None:
        fit, pilot_nfev = evaluations_within(problem, time_limit_s, colony_size, seed)
        max_evals = max(min(max_evals - pilot_nfev, fit), colony_size)
    record = Recorder(problem.evaluate, deadline_s=None if time_limit_s is None else started + time_limit_s)
    repair_evals = repair_evaluations(max_evals)
    search_evals = max_evals - repair_evals
    searches: list[_Search] = []
    polish_counts, stopped_by_time = (0, 0, 0), False
    try:
        polish_counts = _search(problem, settings, record, searches, colony_size, search_evals, seed, limit, progress)
    except TimeUp:
        stopped_by_time = True
    snap_nfev, slsqp_nfev, nelder_mead_nfev = polish_counts
    polish_nfev = snap_nfev + slsqp_nfev + nelder_mead_nfev
    colony_nfev = sum(search.colony.nfev for search in searches)
    best = record.best
    # stopped by the time limit, the repair keeps its own share (the rest of the budget would outlast the time)
    repair_budget = repair_evals if stopped_by_time else max_evals - record.nfev
    x, scale, repair_nfev = stretch_timing(problem, best[0], repair_budget)
    history_f, history_v = record.history()
    stop = f", stopped when the time limit of {time_limit_s:g} s was up" if stopped_by_time else ""
    pilot = f", {pilot_nfev} timing the evaluation for the time limit" if pilot_nfev else ""
    optimizer = OptimizeResult(
        x=x, fun=best[1], violation=best[2], feasible=best[2] <= 0, nfev=record.nfev + repair_nfev + pilot_nfev,
        nit=sum(search.colony.nit for search in searches), nscout=sum(search.colony.nscout for search in searches),
        limit=searches[0].colony.limit if searches else np.nan, polish_nfev=record.nfev - colony_nfev,
        success=best[2] <= 0,
        message=f"bee colony {colony_nfev} evaluations, CMA-ES refinement {record.nfev - colony_nfev - polish_nfev},"
        f" polish by wait snaps {snap_nfev}, SLSQP {slsqp_nfev} and Nelder–Mead {nelder_mead_nfev},"
        f" timing repair {repair_nfev}{pilot}{stop}",
        search_nfev={search.name: search.record.nfev for search in searches}, snap_nfev=snap_nfev,
        slsqp_nfev=slsqp_nfev, nelder_mead_nfev=nelder_mead_nfev, stopped_by_time=stopped_by_time,
        history_nfev=np.arange(1, record.nfev + 1), history_fun=history_f, history_violation=history_v,
    )
    return optimizer, x, scale, repair_nfev


def _search(problem: PlanningProblem, settings: HybridSettings, record: Recorder, searches: list[_Search],
            colony_size: int, search_evals: int, seed: int | None, limit: int | None,
            progress: Callable[[int, float], object] | None) -> tuple[int, int, int]:
    """The box search and the launch-face search, the rest to the better one, then its polish;
    each search is appended to ``searches`` once its colony has run. Returns the polish's
    evaluations (snaps, SLSQP, Nelder–Mead)."""
    face_evals = int(settings.face_share * search_evals)
    if min(face_evals, search_evals - face_evals) < colony_size:  # too small to halve: the box alone
        face_evals = 0
    own_finish = settings.own_finish if face_evals else 0.0  # alone, the box search gets the rest anyway
    seeds = np.random.SeedSequence(seed).spawn(5)
    layout = problem.layout
    # Refinements may take a periodic posture parameter past ±π: the box search's points are wrapped back.
    periodic = settings.periodic_posture and bool(layout.periods.any())
    box_func = (lambda X, **options: record(layout.wrapped(X), **options)) if periodic else record
    snaps = (lambda x: waits(problem, layout.wrapped(x))) if settings.wait_snaps else None
    searches.append(_Search("box", box_func, problem.bounds, search_evals - face_evals, settings, colony_size, limit,
                            seeds[:2], progress, launch=lambda x, keep: launched(problem, layout.wrapped(x), keep),
                            own_finish=own_finish, snaps=snaps, periods=layout.periods if periodic else None))
    overall = progress and (lambda *_: progress(record.nfev, feasible_value(*record.best[1:])))
    if face_evals:
        face = LaunchFace(problem, settings.face_offset)
        searches.append(_Search("launch face", lambda Y, **options: record(face.to_x(Y), **options), face.bounds,
                                face_evals, settings, colony_size, limit, seeds[2:4], overall, launch=None,
                                own_finish=own_finish, snaps=None, periods=face.periods if periodic else None))
    # The rest of the search budget to the search with the better plan, in its coordinates.
    box, last = searches[0], searches[-1]
    winner = last if abc.deb_better(*last.record.best[1:], *box.record.best[1:]) else box
    winner.progress = overall  # the whole run's count, not the winner's own
    slsqp_evals = settings.slsqp_steps * (len(winner.bounds) + 1)  # kept for the polish's first step
    winner.refine_from(winner.record.best[0], search_evals - record.nfev - slsqp_evals, np.random.default_rng(seeds[4]),
                       restarts=True, restart_generations=max(settings.polish_generations, 1))
    unspent = (settings.polish_generations or settings.slsqp_steps) and search_evals > record.nfev
    return winner.polish(search_evals - record.nfev, slsqp_evals) if unspent else (0, 0, 0)


class _Search:
    """Colony, refinements of its distinct best, launches of the best, and the best to the end:
    ``budget`` evaluations of ``func`` in ``bounds``, of which this last refinement runs ``own_finish``.
    A coordinate with a period in ``periods`` (0: none) is measured round its circle when starts are
    chosen, and refinements and polishes take it round the whole circle from their start (``func``
    wraps it back)."""

    def __init__(self, name: str, func: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], bounds: np.ndarray,
                 budget: int, settings: HybridSettings, colony_size: int, limit: int | None,
                 seeds: list[np.random.SeedSequence], progress: Callable[[int, float], object] | None,
                 launch: Callable[[np.ndarray, bool], np.ndarray] | None, own_finish: float,
                 snaps: Callable[[np.ndarray], np.ndarray] | None, periods: np.ndarray | None = None):
        self.name, self.bounds, self.settings, self.progress = name, bounds, settings, progress
        self.periods = periods
        self.snaps = snaps
        self.record = record = Recorder(func, history=False)  # the run's record keeps the values
        colony_evals = max(int(settings.global_share * budget), colony_size // 2)
        self.colony = abc.minimize(
            EpsilonLevel(record, settings.epsilon_share * colony_evals, settings.epsilon_power), bounds,
            colony_size=colony_size, max_evals=colony_evals, limit=limit, rng=seeds[0], vectorized=True,
            guidance=settings.guidance, callback=reporter(progress),
        )
        rng = np.random.default_rng(seeds[1])
        starts = []
        if budget - record.nfev >= len(self.colony.population):  # not in the smallest budgets
            # The colony kept violations less a tolerance that has run out since: rank by the true ones.
            values, violations = record(self.colony.population)
            starts = refine.distinct_best(self.colony.population, values, violations, bounds, settings.starts,
                                          settings.start_distance, periods)
        per_start = int(settings.start_share * budget)
        refined = all(self.refine_from(x0, min(per_start, budget - record.nfev), rng) for x0 in starts)
        for keep_velocity in settings.launch_velocities if refined and launch else ():
            if not self.refine_from(launch(record.best[0], keep_velocity), min(per_start, budget - record.nfev), rng):
                break
        if budget > record.nfev:  # the best point, to the end
            self.refine_from(record.best[0], int(own_finish * (budget - record.nfev)), rng, restarts=True)

    def polish(self, evals: int, slsqp_evals: int) -> tuple[int, int, int]:
        """One batch of the best point's snaps, SLSQP on the slacks from the best point for up to
        ``slsqp_evals`` of ``evals``, then Nelder–Mead from the best point for the rest, ranking
        as the refinements do; returns the evaluations each made."""
        snaps_used = slsqp_used = nelder_mead_used = 0
        if self.snaps is not None:
            snapped = self.snaps(self.record.best[0])
            if len(snapped) <= evals:
                self.record(snapped)
                snaps_used = len(snapped)
        evals -= snaps_used
        slsqp_budget = min(evals, slsqp_evals)
        if slsqp_budget > len(self.bounds):  # one gradient at least
            x0 = self.record.best[0]
            slsqp_used = int(refine.slsqp(self.record, x0, self.around(x0), max_evals=slsqp_budget).nfev)
        if evals > slsqp_used:
            x0 = self.record.best[0]
            nelder_mead_used = int(refine.nelder_mead(self.record, x0, self.around(x0),
                                                      max_evals=evals - slsqp_used, penalty=self._penalty()).nfev)
        if self.progress is not None:
            self.progress(self.record.nfev, feasible_value(*self.record.best[1:]))
        return snaps_used, slsqp_used, nelder_mead_used

    def around(self, x0: np.ndarray) -> np.ndarray:
        """The box of a refinement or polish from ``x0``: the search's, with each periodic coordinate
        on its whole circle centred on ``x0``, so that no wall cuts a basin where the circle is cut."""
        if self.periods is None:
            return self.bounds
        cyclic = self.periods > 0
        bounds = self.bounds.copy()
        bounds[cyclic] = x0[cyclic, None] + np.outer(self.periods[cyclic] / 2, [-1.0, 1.0])
        return bounds

    def _penalty(self) -> float | None:
        """The refinements' penalty weight, scaled by the best f so far so that it does not depend
        on f's units (None: Deb's rules)."""
        if not self.settings.penalty:
            return None
        best_f = self.record.best[1]
        return self.settings.penalty * (abs(best_f) if np.isfinite(best_f) and best_f else 1.0)

    def refine_from(self, x0: np.ndarray, evals: int, rng: np.random.Generator, restarts: bool = False,
                    restart_generations: int = 1) -> bool:
        """CMA-ES from ``x0`` for ``evals``; False where too few are left for one generation."""
        settings, penalty = self.settings, self._penalty()
        try:
            refine.cmaes(self.record, x0, self.around(x0), max_evals=evals, sigma0=settings.sigma,
                         restarts=restarts, tol_step=settings.converged_step,
                         population_growth=settings.population_growth, penalty=penalty,
                         restart_generations=restart_generations, rng=rng)
        except ValueError:
            return False
        if self.progress is not None:
            self.progress(self.record.nfev, feasible_value(*self.record.best[1:]))
        return True


def feasible_value(f: float, violation: float) -> float:
    """What a progress report shows of the best point so far (in Deb's order): its f where it is
    feasible, NaN while no feasible point is known; so the shown value never rises."""
    return float(f) if violation <= 0 else math.nan


def reporter(progress: Callable[[int, float], object] | None) -> Callable[[OptimizeResult], None] | None:
    """The colony's callback that reports (evaluations, best feasible f or NaN) to ``progress``."""
    if progress is None:
        return None
    return lambda intermediate: progress(int(intermediate.nfev), feasible_value(intermediate.fun,
                                                                                 intermediate.violation))

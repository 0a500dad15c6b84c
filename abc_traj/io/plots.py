"""Figures in the manner of the paper's figures 3–5, a picture of the arm's motion, and its
animation as a GIF or MP4.

Every function draws on a fresh :class:`matplotlib.figure.Figure` (no pyplot, no global state,
no display needed) and writes a PNG. Each takes one or more labelled runs so that, as in the
paper, free and obstacle cases can share a figure.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..motion.obstacles import Capsule, Obstacle
from .outputs import atomic_path

__all__ = ["Run", "plot_joint_angles", "plot_torques", "plot_velocities", "plot_convergence",
           "plot_feasible_convergence", "plot_motion", "plot_plan", "write_motion_video", "check_video_writer",
           "VideoWriterMissing", "VIDEO_FORMATS"]

_LINE_STYLES = ("-", "--", ":", "-.")


@dataclass(frozen=True)
class Run:
    """One motion to draw: times (N,) s, q (N, n) rad, tau (N, n) N·m, chain (N, n+1, 2) m and,
    where known, joint velocities qd (N, n) rad/s."""

    label: str
    t_s: np.ndarray
    q_rad: np.ndarray
    tau_Nm: np.ndarray
    chain_m: np.ndarray
    qd_rad_s: np.ndarray | None = None


def _save(fig: Figure, path: Path) -> Path:
    path = Path(path)
    with atomic_path(path) as temporary:  # matplotlib writes the file; outputs puts it in place
        fig.savefig(temporary, dpi=120, bbox_inches="tight")
    return path


def _joint_colours(n: int) -> list:
    return [f"C{j}" for j in range(n)]


def _time_series(runs: Sequence[Run], joint_names: Sequence[str], field: str, ylabel: str):
    """A figure with one line per joint and run: colour by joint, line style by run."""
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    colours = _joint_colours(len(joint_names))
    for r, run in enumerate(runs):
        for j, name in enumerate(joint_names):
            label = f"{name}" if len(runs) == 1 else f"{name}, {run.label}"
            ax.plot(run.t_s, getattr(run, field)[:, j], _LINE_STYLES[r % 4], color=colours[j], label=label)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig, ax, colours


def _titled(what: str, robot: str | None, runs: Sequence[Run]) -> str:
    """``what``, then the robot's name and, for one run, the run's label if it says more."""
    label = runs[0].label if len(runs) == 1 else ""
    if robot and not label.startswith(robot):
        label = f"{robot}, {label}" if label else robot
    return f"{what}: {label}" if label else what


def plot_joint_angles(
    runs: Sequence[Run],
    joint_names: Sequence[str],
    path: Path,
    *,
    limits_rad: tuple[np.ndarray, np.ndarray] | None = None,
    segment_boundaries_s: Sequence[Sequence[float]] = (),
    robot: str | None = None,
) -> Path:
    """Joint angles against time (paper's figure 3).

    ``limits_rad`` (lower (n,), upper (n,)) draws each joint's limits as dotted lines in its
    colour (infinite ones are left out); ``segment_boundaries_s`` holds, per run, the times (s)
    where one trajectory segment ends and the next begins (at the via points), drawn as grey
    vertical lines in the run's line style.
    """
    fig, ax, colours = _time_series(runs, joint_names, "q_rad", "joint angle (rad)")
    if limits_rad is not None:
        labelled = False
        for j, bounds in enumerate(zip(*limits_rad, strict=True)):
            for bound in bounds:
                if np.isfinite(bound):
                    ax.axhline(bound, color=colours[j], lw=0.9, ls=":", alpha=0.8)
                    labelled = True
        if labelled:  # one entry for every joint's limits, in no joint's colour
            ax.plot([], [], color="0.3", lw=0.9, ls=":", label="joint limits (in each joint's colour)")
    labelled = False
    for r, boundaries in enumerate(segment_boundaries_s):
        for boundary in boundaries:
            ax.axvline(boundary, color="0.45", lw=0.8, ls=_LINE_STYLES[r % 4],
                       label=None if labelled else "segment boundaries")
            labelled = True
    if limits_rad is not None or labelled:
        ax.legend(fontsize=8)
    ax.set_title(_titled("Joint angles", robot, runs))
    return _save(fig, path)


def plot_torques(
    runs: Sequence[Run], joint_names: Sequence[str], torque_limits_Nm: np.ndarray, path: Path,
    *, robot: str | None = None,
) -> Path:
    """Joint torques against time with ± the torque limits (paper's figure 4), torque over a limit
    shaded; the axis fits the motion (see :func:`_limited`)."""
    fig, ax, colours = _time_series(runs, joint_names, "tau_Nm", "torque (N·m)")
    shown = _limited(ax, runs, "tau_Nm", joint_names, torque_limits_Nm, "N·m", colours)
    ax.set_title(_titled("Joint torques", robot, runs) + (" (dashed: limits)" if shown else ""))
    return _save(fig, path)


def plot_velocities(
    runs: Sequence[Run], joint_names: Sequence[str], velocity_limits_rad_s: np.ndarray, path: Path,
    *, robot: str | None = None,
) -> Path:
    """Joint velocities against time (every run must carry ``qd_rad_s``) with ± the velocity limits,
    speed over a limit shaded; the axis fits the motion (see :func:`_limited`)."""
    fig, ax, colours = _time_series(runs, joint_names, "qd_rad_s", "joint velocity (rad/s)")
    shown = _limited(ax, runs, "qd_rad_s", joint_names, velocity_limits_rad_s, "rad/s", colours)
    ax.set_title(_titled("Joint velocities", robot, runs) + (" (dashed: limits)" if shown else ""))
    return _save(fig, path)


def _limited(ax, runs: Sequence[Run], field: str, joint_names: Sequence[str], limits: np.ndarray, unit: str,
             colours: list) -> bool:
    """± each joint's limit on ``field`` (infinite: none) as dashed lines in its colour, the part of
    a curve beyond its limit shaded, and the axis fitted to the motion: a limit more than twice
    the largest value drawn is left off it and named in a note with the peak's share of it, so that
    a gentle motion stays readable. True where a limit is drawn."""
    limits = np.asarray(limits, float)
    peaks = np.max([np.abs(getattr(run, field)).max(axis=0) for run in runs], axis=0)  # (n,)
    reach = 1.1 * max(float(peaks.max()), 1e-9)
    shown = np.isfinite(limits) & (limits <= 2 * peaks.max())
    off_axis, shaded = [], False
    for j, limit in enumerate(limits):
        if shown[j]:
            reach = max(reach, 1.1 * limit)
            ax.axhline(limit, color=colours[j], lw=0.8, ls=(0, (6, 4)), alpha=0.7)
            ax.axhline(-limit, color=colours[j], lw=0.8, ls=(0, (6, 4)), alpha=0.7)
            ax.annotate(f"±{limit:g} {unit}", (0.0, limit), xycoords=("axes fraction", "data"),
                        fontsize=7, color=colours[j], va="bottom")
        elif np.isfinite(limit):
            off_axis.append(f"{joint_names[j]} ±{limit:g} {unit} (peak {100 * peaks[j] / limit:.0f} %)")
        for run in runs if np.isfinite(limit) else ():
            values = getattr(run, field)[:, j]
            over = np.abs(values) > limit
            if over.any():
                ax.fill_between(run.t_s, np.clip(values, -limit, limit), values, where=over, color="C3", alpha=0.35,
                                lw=0, label=None if shaded else "over the limit")
                shaded = True
    ax.set_ylim(-reach, reach)
    if off_axis:
        ax.annotate("limits off this axis: " + ", ".join(off_axis), (0.01, 0.02), xycoords="axes fraction",
                    fontsize=7, color="0.3")
    ax.legend(fontsize=8)
    return bool(shown.any())


def plot_convergence(
    histories: Sequence[tuple[str, np.ndarray, np.ndarray]],
    path: Path,
    *,
    band=None,
    ylim: tuple[float, float] | None = None,
    log: bool = True,
    title: str = "Convergence",
) -> Path:
    """Best fitness so far against function evaluations (paper's figure 5).

    ``histories`` holds (label, evaluations, best f). ``band`` optionally holds, per history,
    (lower, upper) arrays on the same evaluations, drawn as a shaded band. ``ylim`` zooms the
    value axis, logarithmic unless ``log=False``. Each history's final value is marked and
    written next to its end, so that it can be read off whatever the ticks.
    """
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    for h, (label, evals, best) in enumerate(histories):
        line = ax.plot(evals, best, label=label)[0]
        _mark_the_end(ax, evals, best, line.get_color(), 5 + 11 * h)
        if band is not None and band[h] is not None:
            ax.fill_between(evals, band[h][0], band[h][1], color=line.get_color(), alpha=0.2)
    ax.set_xlabel("function evaluations")
    ax.set_ylabel("best fitness f so far")
    if log:
        ax.set_yscale("log")
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, path)


def _mark_the_end(ax, evals: np.ndarray, best: np.ndarray, color: str, above_pt: float) -> None:
    """A curve's last value, marked and written beside its end, so that it reads whatever the ticks."""
    ax.plot(evals[-1], best[-1], "o", color=color, ms=4)
    ax.annotate(f"{best[-1]:.6g}", (evals[-1], best[-1]), xytext=(-4, above_pt), textcoords="offset points",
                ha="right", fontsize=8, color=color)


def plot_feasible_convergence(evals: np.ndarray, best_f: np.ndarray, best_violation: np.ndarray, path: Path,
                              title: str = "Convergence") -> Path:
    """One plan's convergence: the best point so far in Deb's order, as the best feasible f once
    one is feasible and, before that, as its violation on an axis of its own; both only fall.

    (The best point's f alone can rise while no point is feasible: a less violating one replaces it.)
    """
    feasible = np.asarray(best_violation) <= 0
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    label = "best f so far" if feasible.all() else "best feasible f so far"
    if feasible.any():
        ax.plot(evals[feasible], best_f[feasible], color="C0", label=label)
        _mark_the_end(ax, evals, best_f, "C0", 5)
        if np.all(best_f[feasible] > 0):
            ax.set_yscale("log")
    ax.set_xlabel("function evaluations")
    ax.set_ylabel(label if feasible.any() else "no feasible point found")
    handles = ax.get_legend_handles_labels()
    if not feasible.all():
        twin = ax.twinx()
        twin.plot(evals[~feasible], best_violation[~feasible], color="C3", ls="--", marker=".", ms=4,
                  label="smallest violation so far (none feasible yet)")
        if np.all(best_violation[~feasible] > 0):
            twin.set_yscale("log")
        twin.set_ylabel("violation (relative)", color="C3")
        if feasible.any():
            first = evals[np.argmax(feasible)]
            ax.axvline(first, color="0.5", ls=":", lw=1)
            ax.annotate(f"first feasible at {int(first)}", (first, 0.02), xycoords=("data", "axes fraction"),
                        xytext=(3, 0), textcoords="offset points", fontsize=8, color="0.4")
        twin_handles = twin.get_legend_handles_labels()
        handles = (handles[0] + twin_handles[0], handles[1] + twin_handles[1])
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(*handles, fontsize=8)
    return _save(fig, path)


def plot_motion(
    run: Run,
    path: Path,
    *,
    obstacles: Sequence[Obstacle] = (),
    margin_m: float = 0.0,
    start: np.ndarray | None = None,
    goal: np.ndarray | None = None,
    snapshots: int = 9,
    robot: str | None = None,
    link_radii_m: np.ndarray | None = None,
) -> Path:
    """The arm in its plane: link snapshots over time (each link as the capsule of its radius in
    ``link_radii_m``, m, where it has one), the tip path, obstacles, start and goal."""
    fig = Figure(figsize=(6, 6))
    ax = fig.subplots()
    chain = run.chain_m
    picks = np.unique(np.linspace(0, len(chain) - 1, snapshots).round().astype(int))
    shades = np.linspace(0.85, 0.15, len(picks))
    radii = np.zeros(chain.shape[1] - 1) if link_radii_m is None else np.asarray(link_radii_m, float)
    for k, shade in zip(picks, shades, strict=True):
        ax.plot(chain[k, :, 0], chain[k, :, 1], "-o", color=str(shade), lw=2, ms=3, zorder=2)
        for start_m, end_m, radius in zip(chain[k, :-1], chain[k, 1:], radii, strict=True):
            if radius > 0:
                link = Capsule(tuple(start_m), tuple(end_m), float(radius))
                ax.add_patch(link.patch(color=str(shade), alpha=0.35, lw=0, zorder=2))
    ax.plot(chain[:, -1, 0], chain[:, -1, 1], color="C3", lw=1.5, label="tip path", zorder=3)
    for k, c in enumerate(obstacles):
        ax.add_patch(c.patch(color="C1", alpha=0.5, zorder=1, label=None if k else "obstacle"))
        if margin_m > 0:
            ax.add_patch(c.patch(margin_m, fill=False, ls="--", color="C1", zorder=1,
                                 label=None if k else f"safety margin (+{margin_m * 1000:g} mm)"))
    if start is not None:
        ax.plot(*start, "s", color="C2", ms=8, label="start", zorder=4)
    if goal is not None:
        ax.plot(*goal, "*", color="C4", ms=12, label="goal", zorder=4)
    ax.plot(0, 0, "k^", ms=8, label="first joint", zorder=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(_titled("Motion in the plane", robot, [run]) + " (light → dark = early → late)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return _save(fig, path)


def plot_plan(
    run: Run,
    out_dir: Path,
    *,
    joint_names: Sequence[str],
    torque_limits_Nm: np.ndarray,
    limits_rad: tuple[np.ndarray, np.ndarray],
    segment_times_s: Sequence[float],
    history: tuple[np.ndarray, ...],
    velocity_limits_rad_s: np.ndarray | None = None,
    obstacles: Sequence[Obstacle] = (),
    margin_m: float = 0.0,
    start: np.ndarray | None = None,
    goal: np.ndarray | None = None,
    robot: str | None = None,
    link_radii_m: np.ndarray | None = None,
    retimed_f: float | None = None,
    stretched: tuple[float, float] | None = None,
) -> list[Path]:
    """The figures of one plan into ``out_dir``: joint_angles.png (with joint limits and segment
    boundaries), velocities.png (where ``run`` has its velocities, with ``velocity_limits_rad_s``,
    none where None), torques.png, convergence.png (``history`` = (evaluations, best f) or
    (evaluations, best f, its violation), see :func:`plot_feasible_convergence`) and motion.png
    (links as capsules of ``link_radii_m``, m).

    ``retimed_f``: ``run`` is the plan's path retimed, whose f this is (NaN where a saved result
    does not give it); the convergence figure, the search's, then says its f is the planned
    timing's and gives the retimed motion's beside it. ``stretched`` = (time scale, f): the plan is the
    search's best point with its timing stretched by that scale for the dense check (the timing
    repair), whose f this is; the convergence figure, which ends on the search's best f, says so.
    """
    out_dir = Path(out_dir)
    boundaries = [np.cumsum(segment_times_s)[:-1]]
    label = robot or run.label
    title = f"Convergence: {label}"
    if retimed_f is not None:
        shown = "" if np.isnan(retimed_f) else f"; the retimed motion shown: f = {retimed_f:.6g}"
        title += f"\n(the search's f, of the planned timing{shown})"
    elif stretched is not None and stretched[0] != 1.0:
        title += (f"\n(the search's f; the plan, its timing stretched x{stretched[0]:.6g} for the dense check:"
                  f" f = {stretched[1]:.6g})")
    written = [plot_joint_angles([run], joint_names, out_dir / "joint_angles.png", limits_rad=limits_rad,
                                 segment_boundaries_s=boundaries, robot=robot)]
    if run.qd_rad_s is not None:
        no_limits = np.full(len(joint_names), np.inf)
        written.append(plot_velocities([run], joint_names, no_limits if velocity_limits_rad_s is None
                                       else velocity_limits_rad_s, out_dir / "velocities.png", robot=robot))
    return [
        *written,
        plot_torques([run], joint_names, torque_limits_Nm, out_dir / "torques.png", robot=robot),
        (plot_feasible_convergence(*history, out_dir / "convergence.png", title=title)
         if len(history) == 3 else
         plot_convergence([(label, *history)], out_dir / "convergence.png", title=title)),
        plot_motion(run, out_dir / "motion.png", obstacles=obstacles, margin_m=margin_m, start=start, goal=goal,
                    robot=robot, link_radii_m=link_radii_m),
    ]


VIDEO_FORMATS = (".gif", ".mp4")


class VideoWriterMissing(RuntimeError):
    """An MP4 was asked for and no ffmpeg is found (the message says what to install)."""


def _ffmpeg() -> str:
    """The ffmpeg that writes MP4: one on PATH, else imageio-ffmpeg's (``pip install 'abc-traj[video]'``)."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        raise VideoWriterMissing("an MP4 needs ffmpeg: install it on PATH (Debian's ffmpeg package) or "
                                 "`pip install 'abc-traj[video]'` (imageio-ffmpeg)") from None
    return imageio_ffmpeg.get_ffmpeg_exe()


def check_video_writer(path: Path) -> None:
    """Raise :class:`VideoWriterMissing` where ``path`` is an MP4 and nothing can write one."""
    if Path(path).suffix.lower() == ".mp4":
        _ffmpeg()


def write_motion_video(
    path: Path,
    frame_times_s: np.ndarray,
    runs: Sequence[Run],
    *,
    fps: float,
    speed: float = 1.0,
    obstacles: Sequence[Obstacle] = (),
    margin_m: float = 0.0,
    start: np.ndarray | None = None,
    goal: np.ndarray | None = None,
    link_radii_m: Sequence[np.ndarray | None] = (),
    robot: str | None = None,
) -> Path:
    """An animation of the arms in their plane, GIF or MP4 by ``path``'s suffix: frame k shows
    each run's chain (``run.chain_m``, (F, n + 1, 2) m, one row per frame) at motion time
    ``frame_times_s[k]``, played at ``fps`` frames a second, ``speed`` × real time; each run in
    its own colour over the obstacles, start and goal, its tip path faint behind it."""
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    suffix = Path(path).suffix.lower()
    if suffix not in VIDEO_FORMATS:
        raise ValueError(f"a video is {' or '.join(VIDEO_FORMATS)}, not {suffix!r}")
    fig = Figure(figsize=(6, 6), dpi=100)
    ax = fig.subplots()
    for k, c in enumerate(obstacles):
        ax.add_patch(c.patch(color="0.55", alpha=0.5, zorder=1, label=None if k else "obstacle"))
        if margin_m > 0:
            ax.add_patch(c.patch(margin_m, fill=False, ls="--", color="0.45", zorder=1))
    if start is not None:
        ax.plot(*start, "s", color="C2", ms=8, label="start", zorder=4)
    if goal is not None:
        ax.plot(*goal, "*", color="C4", ms=12, label="goal", zorder=4)
    ax.plot(0, 0, "k^", ms=8, zorder=4)
    every = np.concatenate([run.chain_m.reshape(-1, 2) for run in runs])
    reach = float(np.max(np.abs(every))) * 1.1 or 1.0
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    points_per_m = (ax.transData.transform((1.0, 0.0)) - ax.transData.transform((0.0, 0.0)))[0] * 72 / fig.dpi
    arms = []
    for i, run in enumerate(runs):
        colour = f"C{(i + 5) % 10}" if len(runs) > 1 else "C0"  # C5..: none of the markers' colours
        ax.plot(run.chain_m[:, -1, 0], run.chain_m[:, -1, 1], color=colour, lw=1, alpha=0.35, zorder=2)
        radii = link_radii_m[i] if i < len(link_radii_m) and link_radii_m[i] is not None else None
        width = max(2.0, 2 * float(np.max(radii)) * points_per_m) if radii is not None else 3.0
        (line,) = ax.plot([], [], "-o", color=colour, lw=width, ms=4, solid_capstyle="round", alpha=0.9,
                          zorder=3, label=run.label)
        arms.append(line)
    ax.legend(fontsize=8, loc="upper right")
    clock = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", family="monospace")
    playback = " (real time)" if speed == 1 else f" (played at {speed:g}×)"
    ax.set_title(_titled("Motion in the plane", robot, runs), fontsize=10)

    def draw(k: int):
        for line, run in zip(arms, runs, strict=True):
            line.set_data(run.chain_m[k, :, 0], run.chain_m[k, :, 1])
        clock.set_text(f"t = {frame_times_s[k]:.3f} s{playback}")
        return (*arms, clock)

    animation = FuncAnimation(fig, draw, frames=len(frame_times_s), blit=False)
    if suffix == ".gif":
        writer = PillowWriter(fps=fps)
    else:
        import matplotlib as mpl

        mpl.rcParams["animation.ffmpeg_path"] = _ffmpeg()
        writer = FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    with atomic_path(path) as temporary:  # matplotlib writes the file; outputs puts it in place
        animation.save(temporary, writer=writer)
    return Path(path)

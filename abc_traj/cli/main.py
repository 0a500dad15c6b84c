"""The command line: ``abc-traj plan|replay|plot|export ...``; ``abc-traj-plan URDF [options]`` (also
``python scripts/plan.py``) is ``abc-traj plan``, ``python scripts/replay.py`` is ``abc-traj replay``.

Bad input ends with exit code 2 and one line on stderr, before anything is written. The arguments
of ``plan`` and the problem they describe are :mod:`abc_traj.cli.args`, its printed report
:mod:`abc_traj.cli.report`; here the commands run: plan, write the outputs, serve the replay.
Every command runs in :func:`~abc_traj.cli.command.run_command`: the same signal guard, a
terminal that may fail without losing the files, the same exit codes.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..io.inputs import EXIT_BAD_INPUT, ArgumentParser, BadInput, output_folder
from ..io.outputs import SignalGuard, check_output_folder, write_folder, write_json, write_samples_csv

# Only the standard library and these modules at import time: the signal guard must be in place
# before the slow imports (numpy, Pinocchio), which happen inside main().
from .args import PROG, build_parser, scene_of
from .command import Done, run_command
from .report import format_joint_angles, format_report, format_time_optimal

if TYPE_CHECKING:
    from ..io.plots import Run
    from ..io.scenes import Scene
    from ..planning.planner import PlanResult
    from ..planning.retime import RetimeError, TimeOptimal

EXIT_INFEASIBLE = 3  # the plan was written, but it is not feasible (its report says where, when, how much)


def _replay_scene(result: PlanResult) -> dict:
    """What the replay shows besides the arm: obstacles, start and goal markers, tip path."""
    from ..planning.planner import endpoints

    start, goal = endpoints(result)
    return {"obstacles": result.problem.obstacles, "start": start, "goal": goal,
            "tip_path": result.solution.dense.chain_m[0, :, -1], "margin_m": result.problem.margin_m}


def _alerts(run, problem):
    """Each link's state at the samples the replay shows (:func:`abc_traj.replay.alerts.link_states`)."""
    from ..replay.alerts import link_states

    return link_states(problem.arm, run.q_rad, run.tau_Nm, problem.torque_limits_Nm, qd_rad_s=run.qd_rad_s,
                       velocity_limits_rad_s=problem.velocity_limits_rad_s, obstacles=problem.obstacles,
                       margin_m=problem.margin_m, link_radii_m=problem.link_radii_m)


def _write_outputs(
    result: PlanResult, staging: Path, check: Callable[[], None], reference: TimeOptimal | RetimeError, retime: bool
) -> tuple[Run, dict]:
    """Write every output file into ``staging``, calling ``check()`` before each and after the
    last (it raises :class:`~abc_traj.io.outputs.Interrupted` after SIGINT or SIGTERM); return the
    motion they show and the result document.

    With ``retime`` the trajectory, figures and replay are those of the time-optimal motion and
    ``result.json`` holds its samples as ``retimed_samples`` beside the plan's ``samples`` and its
    numbers as ``retimed_fitness`` beside the plan's ``fitness``.
    """

    check()
    from .. import replay  # matplotlib and meshcat: a second or more to import
    from ..io import plots
    from ..io.saved import panel_lines
    from ..planning.planner import result_dict, write_trajectory_csv
    from ..planning.retime import TimeOptimal

    problem, solution, arm = result.problem, result.solution, result.problem.arm
    document = result_dict(result)
    if isinstance(reference, TimeOptimal):
        document["time_optimal"] = {**reference.as_dict(), "applied": retime}
    else:
        document["time_optimal"] = {"error": str(reference), "applied": False}
    dense = solution.dense
    run = plots.Run(
        label=Path(arm.urdf_path).stem,
        t_s=dense.samples.t[0],
        q_rad=dense.samples.q[0],
        tau_Nm=dense.tau_Nm[0],
        chain_m=dense.chain_m[0],
        qd_rad_s=dense.samples.qd[0],
    )
    segment_times = solution.segment_times_s
    if retime:
        r = reference
        run = plots.Run(label=f"{run.label}, time-optimal", t_s=r.t_s, q_rad=r.q_rad, tau_Nm=r.tau_Nm,
                        chain_m=r.chain_m, qd_rad_s=r.qd_rad_s)
        document["retimed_samples"] = {"t": r.t_s.tolist(), "q": r.q_rad.tolist(), "qd": r.qd_rad_s.tolist(),
                                       "qdd": r.qdd_rad_s2.tolist(), "tau": r.tau_Nm.tolist(),
                                       "tip": r.chain_m[:, -1].tolist()}
        document["retimed_fitness"] = r.fitness_dict()  # the numbers of the motion shown, as the plan's

        def write_trajectory() -> None:
            write_samples_csv(staging / "trajectory.csv", arm.joint_names, r.t_s, r.q_rad, r.qd_rad_s,
                              r.qdd_rad_s2, r.tau_Nm, r.chain_m[:, -1])

        segment_times = []  # the segments' times are those of the plan's timing, not this one's
    else:
        def write_trajectory() -> None:
            write_trajectory_csv(solution, arm.joint_names, staging / "trajectory.csv")

    scene = {**_replay_scene(result), "tip_path": run.chain_m[:, -1], "alerts": _alerts(run, problem)}
    steps = [
        lambda: write_json(staging / "result.json", document),
        write_trajectory,
        lambda: plots.plot_plan(
            run, staging, joint_names=arm.joint_names, torque_limits_Nm=problem.torque_limits_Nm,
            limits_rad=(arm.position_lower_rad, arm.position_upper_rad), segment_times_s=segment_times,
            history=_history(document), velocity_limits_rad_s=problem.velocity_limits_rad_s,
            obstacles=problem.obstacles, margin_m=problem.margin_m, start=scene["start"], goal=scene["goal"],
            robot=Path(arm.urdf_path).stem, link_radii_m=problem.link_radii_m,
            retimed_f=reference.terms.f if retime else None, stretched=_stretched(document),
        ),
        lambda: replay.write_replay_html(staging / "replay.html", arm, run.t_s, run.q_rad, label=run.label,
                                         panel=panel_lines(document), **scene),
    ]
    for step in steps:
        check()
        step()
    check()
    return run, document


def _plan_and_write(
    args: argparse.Namespace, scene: Scene, guard: SignalGuard
) -> tuple[PlanResult, list[Path], Run, dict]:
    """Everything from the URDF to the files in --out (returned with the motion they show and the
    result document); after SIGINT or SIGTERM the next ``guard.check()`` (between steps, in
    every optimiser cycle) raises Interrupted."""
    guard.check()
    from ..planning.scene_problem import problem_from_scene

    made = problem_from_scene(scene)
    arm, problem, settings = made.arm, made.problem, made.settings
    check_output_folder(args.out)
    from ..planning.methods import runs_colony
    from ..planning.planner import plan

    guard.check()
    print(f"robot: {arm.urdf_path} ({arm.n} joints: {', '.join(arm.joint_names)}; tip '{arm.tip_name}'; "
          f"reach {arm.reach_m[1]:.4g} m)")
    for note in made.notes:
        print(note)
    colony = f", ABC colony {settings.colony_size}" if runs_colony(settings.method) else ""
    budget = f"{settings.evals} evaluations" + (f" or {args.time_limit:g} s" if args.time_limit else "")
    print(f"decision vector: {problem.dim} parameters; method {settings.method}{colony}, {budget}, "
          f"seed {settings.seed}", flush=True)
    for reason in problem.no_feasible_motion:
        print(f"note: no motion can be feasible: {reason}; planning the least infeasible one", flush=True)
    if problem.numpy_reason:
        print(f"evaluation: numpy, several times slower than the compiled one: {problem.numpy_reason}", flush=True)

    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=settings.evals, unit="eval", desc="ABC", file=sys.stderr, dynamic_ncols=True)

    def progress(nfev: int, best: float) -> None:
        guard.check()
        if bar is not None:
            bar.update(nfev - bar.n)
            bar.set_postfix_str("no feasible plan yet" if math.isnan(best) else f"best feasible f {best:.6g}",
                                refresh=False)

    try:
        result = plan(problem, **settings.plan_arguments(), progress=progress, time_limit_s=args.time_limit)
        if bar is not None:
            bar.update(result.optimizer.nfev - bar.n)  # the polish, if any, reports no cycles
            if result.time_scale != 1.0:  # the bar's best is the search's; the plan is that, stretched
                bar.set_postfix_str(f"best feasible f {result.optimizer.fun:.6g}, the plan's"
                                    f" {result.solution.terms.f:.6g} (timing x{result.time_scale:.6g})",
                                    refresh=False)
    finally:
        if bar is not None:
            bar.close()
    from ..planning.retime import RetimeError, TimeOptimal, time_optimal

    guard.check()
    try:
        reference: TimeOptimal | RetimeError = time_optimal(problem, result.solution)
    except RetimeError as exc:
        reference = exc
    retime = args.retime and isinstance(reference, TimeOptimal)
    print(format_report(result, reference if retime else None))  # the numbers of the motion the outputs show
    print(format_joint_angles(result), flush=True)
    print(format_time_optimal(reference, float(result.solution.terms.t_T)))
    if args.retime and isinstance(reference, RetimeError):
        print(f"{PROG}: --retime: {reference}; the outputs keep the plan's timing", file=sys.stderr)
    if retime:
        print(f"retimed: the outputs show the time-optimal motion ({reference.duration_s:.4g} s), "
              f"{'feasible' if reference.feasible else 'NOT feasible'} at its check")
    sys.stdout.flush()
    shown: list[tuple[Run, dict]] = []  # the motion the files show and the result document

    def fill(staging: Path) -> None:
        shown.append(_write_outputs(result, staging, guard.check, reference, retime))

    written = write_folder(args.out, fill)
    (run, document), = shown
    return result, written, run, document


def _stretched(document: dict) -> tuple[float, float] | None:
    """(time scale, the plan's f) where the timing repair stretched the search's best point (files
    of earlier versions have no scale: None)."""
    scale = document.get("optimizer", {}).get("time_scale", 1.0)
    return None if scale == 1.0 else (float(scale), float(document["fitness"]["f"]))


def _history(document: dict) -> tuple:
    """A result's convergence history as arrays: evaluations, best f and, where the file has it
    (not in files of earlier versions), the best point's violation."""
    import numpy as np

    history = document.get("history", {})
    columns = [np.asarray(history.get(key, []), float) for key in ("nfev", "best_f")]
    if "best_violation" in history:
        columns.append(np.asarray(history["best_violation"], float))
    return tuple(columns)


def _list_robots() -> int:
    from ..model.robot import ERD_PREFIX, PlanarArm, example_robot_data_dir, example_robot_data_planar_arms

    root = example_robot_data_dir()
    for name, path in example_robot_data_planar_arms().items():
        arm = PlanarArm(path)
        print(f"{ERD_PREFIX}{name:28s} {arm.n} joints, tip '{arm.tip_name}', reach {arm.reach_m[1]:.3f} m  "
              f"({path.relative_to(root)})")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    A feasible plan written: exit code 0; a plan written that is not feasible: 3. Bad input: one
    line on stderr, exit code 2, nothing written. SIGINT, SIGTERM or SIGHUP before the results
    are in place: one line, exit code 130, 143 or 129, nothing written; an earlier result in
    --out is left as it was. While the live replay is served, any of them stops it (exit 0).
    The rest as :func:`run_command` says.
    """
    return run_command(PROG, lambda guard: _plan_command(argv, guard))


def _plan_command(argv: Sequence[str] | None, guard: SignalGuard) -> Done:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.list_robots:
        return Done(_list_robots())
    scene = scene_of(parser, args, list(sys.argv[1:] if argv is None else argv))
    if scene.robot is None:
        raise BadInput("give the robot: a URDF file, or erd:NAME (see --list-robots)")
    result, written, run, document = _plan_and_write(args, scene, guard)
    print(f"wrote {', '.join(p.name for p in written)} to {args.out}/")
    print(f"replay: open {args.out / 'replay.html'} in a browser (works from disk, no server)", flush=True)
    from ..io.saved import panel_lines, shown_fitness

    # scripts can tell a feasible plan (0) from a written but infeasible one (3): the motion written
    planned = 0 if shown_fitness(document)["feasible"] else EXIT_INFEASIBLE
    if planned:
        print(f"{PROG}: the plan written is not feasible (exit code {EXIT_INFEASIBLE}; see its report)",
              file=sys.stderr)
    if args.no_replay:
        return Done(planned, f"the results are in {args.out}/")
    from .. import replay

    shown = {**_replay_scene(result), "tip_path": run.chain_m[:, -1], "alerts": _alerts(run, result.problem)}
    return Done(planned, f"the results are in {args.out}/", lambda: replay.serve_until_interrupted(
        result.problem.arm, run.t_s, run.q_rad, label=run.label, panel=panel_lines(document), **shown))


# ------------------------------------------------------------------ saved results: replay, plot
def _saved_parser(prog: str, description: str) -> argparse.ArgumentParser:
    p = ArgumentParser(prog=prog, description=description)
    p.add_argument("--urdf", type=Path, metavar="URDF",
                   help="the robot's URDF, when the path recorded in a result does not lead to it")
    p.add_argument("--out", type=output_folder, metavar="DIR", help="output folder")
    return p


def _load_all(paths: Sequence[Path], urdf: Path | None, verb: str = "replay"):
    """The saved results, or BadInput with the reader's sentence, which says what could not be done."""
    from ..io.saved import SavedResultError, load_result

    try:
        return [load_result(path, urdf) for path in paths]
    except SavedResultError as exc:
        raise BadInput(str(exc).replace("cannot replay ", f"cannot {verb} ", 1)) from None


def _write_checked(out: Path, guard: SignalGuard, write: Callable[[Path], object]) -> list[Path]:
    """``write(staging)`` made into ``out`` all or nothing (:func:`~abc_traj.io.outputs.write_folder`),
    stopped by a signal before or after it, never while the files are moved."""
    def fill(staging: Path) -> None:
        guard.check()
        write(staging)
        guard.check()

    return write_folder(out, fill)


REPLAY_PROG = "abc-traj replay"
PLOT_PROG = "abc-traj plot"


def replay_main(argv: Sequence[str] | None = None) -> int:
    """``abc-traj replay RESULT.json [MORE.json ...]``: replay saved results without planning."""
    return run_command(REPLAY_PROG, lambda guard: _replay_command(argv, guard))


def _replay_command(argv: Sequence[str] | None, guard: SignalGuard) -> Done:
    parser = _saved_parser(REPLAY_PROG, "Replay saved results (result.json) in the browser; several play "
                                        "together on one time axis, each arm in its own colour, to compare them.")
    parser.add_argument("results", type=Path, nargs="+", metavar="RESULT.json")
    parser.add_argument("--no-serve", action="store_true", help="write the page and exit (no live server)")
    parser.add_argument("--gif", type=Path, metavar="FILE.gif", help="also write the motion as an animated GIF")
    parser.add_argument("--mp4", type=Path, metavar="FILE.mp4",
                        help="also write the motion as an MP4 video (needs ffmpeg, or pip install 'abc-traj[video]')")
    parser.add_argument("--fps", type=_video_fps, default=25.0, metavar="FPS",
                        help=f"frames a second of --gif and --mp4 (default 25, at most {MAX_VIDEO_FPS:g})")
    args = parser.parse_args(argv)
    out = args.out or Path("replay")
    check_output_folder(out)
    videos = [path for path in (args.gif, args.mp4) if path is not None]
    for option, path in (("--gif", args.gif), ("--mp4", args.mp4)):
        if path is not None:
            _check_video_path(option, path)
    saved = _load_all(args.results, args.urdf)
    guard.check()
    from .. import replay
    from ..io.saved import panel_lines
    from ..replay.alerts import link_states

    motions = []
    for r in saved:
        panel = tuple(panel_lines(r.document, r.arm.joint_names))
        alerts = link_states(r.arm, r.q_rad, r.tau_Nm, r.torque_limits_Nm, qd_rad_s=r.qd_rad_s,
                             velocity_limits_rad_s=r.velocity_limits_rad_s, obstacles=r.obstacles,
                             margin_m=r.margin_m, link_radii_m=r.link_radii_m)
        motions.append(replay.Motion(r.arm, r.t_s, r.q_rad, label=r.label, obstacles=r.obstacles, start=r.start,
                                     goal=r.goal, tip_path=r.chain_m[:, -1], panel=panel, alerts=alerts,
                                     margin_m=r.margin_m))
        print(f"{r.path}: {r.label}, {r.t_s[-1] - r.t_s[0]:.4g} s motion")
        print("\n".join("  " + line for line in panel))
    frames = _video_frames(saved, args.fps) if videos else None
    _write_checked(out, guard, lambda staging: replay.write_motions_html(staging / "replay.html", motions))
    print(f"wrote {out / 'replay.html'} (open it in a browser; works from disk, no server)", flush=True)
    for path in videos:
        guard.check()
        _write_video(path, saved, frames, args.fps)
    written = f"the page is in {out}/"
    if args.no_serve:
        return Done(0, written)
    return Done(0, written, lambda: replay.wait_until_interrupted(replay.serve_motions(motions)))


MAX_VIDEO_FPS = 60.0
MAX_VIDEO_FRAMES = 5000  # about 3 min at 25 frames a second


def _video_fps(text: str) -> float:
    try:
        fps = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of frames a second, not {text!r}") from None
    if not (math.isfinite(fps) and 1 <= fps <= MAX_VIDEO_FPS):
        raise argparse.ArgumentTypeError(f"must be a number of frames a second in [1, {MAX_VIDEO_FPS:g}], not {text!r}")
    return fps


def _check_video_path(option: str, path: Path) -> None:
    """BadInput unless ``path`` can be written as the video ``option`` asks for, before any work."""
    from ..io.plots import VideoWriterMissing, check_video_writer

    suffix = option.removeprefix("--")
    if path.suffix.lower() != f".{suffix}":
        raise BadInput(f"{option} '{path}' must name a .{suffix} file")
    if path.is_dir():
        raise BadInput(f"{option} '{path}' is a folder; name the .{suffix} file to write")
    check_output_folder(path.parent if str(path.parent) else Path("."), option)
    try:
        check_video_writer(path)
    except VideoWriterMissing as exc:
        raise BadInput(f"{option} '{path}': {exc}") from None


def _video_frames(saved: Sequence, fps: float) -> tuple:
    """The videos' frame times (motion time, s), playback speed and each result's chains at them:
    one time axis as long as the longest motion, slowed as the page is (a motion that ends first
    rests on its last pose)."""
    import numpy as np

    from ..replay import default_speed

    duration = max(float(r.t_s[-1] - r.t_s[0]) for r in saved)
    speed = default_speed(duration)
    count = math.ceil(duration / speed * fps) + 1
    if count > MAX_VIDEO_FRAMES:
        raise BadInput(f"the video of this {duration:.4g} s motion would have {count} frames, more than "
                       f"{MAX_VIDEO_FRAMES}; lower --fps")
    times = np.linspace(0.0, duration, count)
    chains = []
    for r in saved:
        q = np.column_stack([np.interp(times, r.t_s - r.t_s[0], r.q_rad[:, j]) for j in range(r.q_rad.shape[1])])
        chains.append(r.arm.chain_points(q))
    return times, speed, chains


def _write_video(path: Path, saved: Sequence, frames: tuple, fps: float) -> None:
    import numpy as np

    from ..io import plots

    times, speed, chains = frames
    first = saved[0]
    obstacles = list({o.describe(): o for r in saved for o in r.obstacles}.values())  # each once, in order
    runs = [plots.Run(r.label, times, np.empty((len(times), 0)), np.empty((len(times), 0)), chain)
            for r, chain in zip(saved, chains, strict=True)]
    plots.write_motion_video(path, times, runs, fps=fps, speed=speed, obstacles=obstacles, margin_m=first.margin_m,
                             start=first.start if len(saved) == 1 else None,
                             goal=first.goal if len(saved) == 1 else None,
                             link_radii_m=[r.link_radii_m for r in saved],
                             robot=first.arm.urdf_path.stem if len(saved) == 1 else None)
    print(f"wrote {path}: {len(times)} frames at {fps:g} frames a second, {speed:g}× real time", flush=True)


def plot_main(argv: Sequence[str] | None = None) -> int:
    """``abc-traj plot RESULT.json``: redraw the figures of a saved result."""
    return run_command(PLOT_PROG, lambda guard: _plot_command(argv, guard))


def _plot_command(argv: Sequence[str] | None, guard: SignalGuard) -> Done:
    parser = _saved_parser(PLOT_PROG, "Redraw the figures of a saved result (joint_angles.png, velocities.png, "
                                      "torques.png, convergence.png, motion.png); by default next to the result.")
    parser.add_argument("result", type=Path, metavar="RESULT.json")
    args = parser.parse_args(argv)
    (r,) = _load_all([args.result], args.urdf, "plot")
    out = args.out or r.path.parent
    check_output_folder(out)
    guard.check()
    from ..io import plots
    from ..io.saved import shown_fitness

    arm = r.arm
    written = _write_checked(out, guard, lambda staging: plots.plot_plan(
        plots.Run(r.label, r.t_s, r.q_rad, r.tau_Nm, r.chain_m, r.qd_rad_s), staging, joint_names=arm.joint_names,
        velocity_limits_rad_s=r.velocity_limits_rad_s,
        torque_limits_Nm=r.torque_limits_Nm, limits_rad=(arm.position_lower_rad, arm.position_upper_rad),
        segment_times_s=[] if r.retimed else r.segment_times_s,
        history=_history(r.document),
        obstacles=r.obstacles, margin_m=r.margin_m, start=r.start, goal=r.goal, robot=arm.urdf_path.stem,
        link_radii_m=r.link_radii_m, retimed_f=shown_fitness(r.document).get("f", math.nan) if r.retimed else None,
        stretched=_stretched(r.document),
    ))
    print(f"wrote {', '.join(p.name for p in written)} to {out}/")
    return Done(0, f"the figures are in {out}/")


EXPORT_PROG = "abc-traj export"


def export_main(argv: Sequence[str] | None = None) -> int:
    """``abc-traj export RESULT.json --format csv|ros [--rate HZ]``: a saved plan for a controller."""
    return run_command(EXPORT_PROG, lambda guard: _export_command(argv, guard))


def _rate(text: str) -> float:
    from ..io.export import MAX_RATE_HZ

    try:
        rate = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of Hz, not {text!r}") from None
    if not (math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise argparse.ArgumentTypeError(f"must be a number of Hz in (0, {MAX_RATE_HZ:g}], not {text!r}")
    return rate


def _export_command(argv: Sequence[str] | None, guard: SignalGuard) -> Done:
    from ..io.export import FORMATS, ExportError, exported_motion, write_export

    parser = _saved_parser(EXPORT_PROG, "Write a saved plan's motion for a controller: CSV (t, q, q̇, q̈, τ, tip) or a "
                                        "ROS 2 trajectory_msgs/JointTrajectory in YAML, at the plan's own samples or "
                                        "resampled at --rate; by default next to the result.")
    parser.add_argument("result", type=Path, metavar="RESULT.json")
    parser.add_argument("--format", choices=sorted(FORMATS), default="ros",
                        help="ros: trajectory.yaml (default); csv: trajectory.csv")
    parser.add_argument("--rate", type=_rate, metavar="HZ",
                        help="resample every 1/HZ s from the start (and at the end), as a controller runs")
    args = parser.parse_args(argv)
    (r,) = _load_all([args.result], args.urdf, "export")
    out = args.out or r.path.parent
    check_output_folder(out)
    try:
        motion = exported_motion(r, args.rate)
    except ExportError as exc:
        raise BadInput(str(exc)) from None
    guard.check()
    (path,) = _write_checked(out, guard, lambda staging: write_export(motion, args.format, staging, r.path.name))
    rate = f" at {args.rate:g} Hz" if args.rate else " at the plan's samples"
    print(f"wrote {out / path.name}: {len(motion.t_s)} points{rate}, {motion.t_s[-1]:.4g} s")
    return Done(0, f"the export is in {out}/")


def _batch_main(argv: Sequence[str]) -> int:
    from .batch import main as batch_main

    return batch_main(argv)


_COMMANDS = {"plan": main, "replay": replay_main, "plot": plot_main, "export": export_main, "batch": _batch_main}
_TOOL_USAGE = """usage: abc-traj {plan,replay,plot,export,batch} ...

  plan URDF [options]            plan a motion (the same as abc-traj-plan)
  replay RESULT.json [MORE ...]  replay saved results in the browser, several on one time axis
  plot RESULT.json               redraw the figures of a saved result
  export RESULT.json [options]   write a saved plan for a controller: ROS 2 JointTrajectory YAML or CSV
  batch TASKS.csv [options]      plan many motions on Dask, one table row and result.json each

abc-traj COMMAND --help describes each."""


def tool_main(argv: Sequence[str] | None = None) -> int:
    """``abc-traj COMMAND ...``: plan, replay, plot, export or batch."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("-h", "--help"):
        print(_TOOL_USAGE)
        return 0
    if not argv or argv[0] not in _COMMANDS:
        given = f"unknown command '{argv[0]}'" if argv else "a command is needed"
        print(f"abc-traj: error: {given}; choose plan, replay, plot, export or batch (see --help)", file=sys.stderr)
        return EXIT_BAD_INPUT
    return _COMMANDS[argv[0]](argv[1:])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

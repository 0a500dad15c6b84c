"""One source of defaults: the problem, the planner, the command line and the batch runner take
theirs from abc_traj.config.DEFAULTS."""

import inspect

from conftest import PLANAR_2R

from abc_traj.batch.runner import PlanTask
from abc_traj.cli.args import build_parser
from abc_traj.cli.batch import build_parser as batch_parser
from abc_traj.config import DEFAULTS
from abc_traj.model.robot import PlanarArm
from abc_traj.optimize import abc
from abc_traj.planning.planner import default_colony_size, plan
from abc_traj.planning.problem import PlanningProblem


def test_the_defaults_are_the_papers_settings_and_the_colonys_own():
    assert (DEFAULTS.samples_per_segment, DEFAULTS.margin_m, DEFAULTS.joint_margin_rad, DEFAULTS.via_points) == (
        50, 0.01, 0.01, 1)
    assert (DEFAULTS.paper_colony_size, DEFAULTS.max_evals) == (abc.DEFAULT_COLONY_SIZE, abc.DEFAULT_MAX_EVALS)
    assert inspect.signature(abc.ABCSolver).parameters["colony_size"].default == DEFAULTS.paper_colony_size
    assert default_colony_size("paper") == DEFAULTS.paper_colony_size


def test_problem_and_planner_take_the_defaults():
    problem = PlanningProblem(PlanarArm(PLANAR_2R), (0.0, -0.6096), (0.6096, 0.0))
    assert (problem.samples_per_segment, problem.margin_m, problem.joint_margin_rad, problem.via_points) == (
        DEFAULTS.samples_per_segment, DEFAULTS.margin_m, DEFAULTS.joint_margin_rad, DEFAULTS.via_points)
    parameters = inspect.signature(plan).parameters
    assert (parameters["method"].default, parameters["max_evals"].default, parameters["seed"].default) == (
        DEFAULTS.method, DEFAULTS.max_evals, DEFAULTS.seed)


def test_the_command_lines_take_the_defaults_and_say_them_in_their_help():
    parser = build_parser()
    args = parser.parse_args(["robot.urdf"])
    assert (args.samples, args.margin, args.joint_margin, args.via_points, args.method, args.evals, args.seed) == (
        DEFAULTS.samples_per_segment, DEFAULTS.margin_m, DEFAULTS.joint_margin_rad, DEFAULTS.via_points,
        DEFAULTS.method, DEFAULTS.max_evals, DEFAULTS.seed)
    text = " ".join(parser.format_help().split())
    for said in (f"(default {DEFAULTS.samples_per_segment})", f"(default {DEFAULTS.margin_m:g})",
                 f"(default {DEFAULTS.max_evals})", f"{default_colony_size('hybrid')} for hybrid, "
                 f"{default_colony_size('paper')} for paper"):
        assert said in text
    batch = batch_parser().parse_args(["tasks.csv"])
    assert (batch.evals, batch.methods) == (DEFAULTS.max_evals, [DEFAULTS.method])
    task = PlanTask(str(PLANAR_2R), start=(0.0, -0.6), goal=(0.6, 0.0))
    assert (task.evals, task.seed, task.method) == (DEFAULTS.max_evals, DEFAULTS.seed, DEFAULTS.method)

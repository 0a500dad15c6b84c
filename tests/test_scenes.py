"""Scenes: one checked value from the command line, TOML scene files and result.json files alike."""

import contextlib
import io
import json
import math
import shutil
from pathlib import Path

import pytest
from conftest import HUMAN_ARM, PLANAR_2R, REPO, SCENES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from abc_traj.cli import main
from abc_traj.cli.args import build_parser, build_problem, scene_of
from abc_traj.io import inputs
from abc_traj.io.scenes import Scene, SceneError, read_scene
from abc_traj.motion.obstacles import Capsule, Circle, Rectangle

FIRST_FORMAT = REPO / "tests" / "data" / "result_format_0_1_0.json"

SCENE = """
robot = "{robot}"
start = [0.0, -0.6096]
goal = [0.6096, 0.0]
margin = 0.02

[optimizer]
seed = 4
evals = 300

[[obstacles]]
shape = "circle"
center = [0.30, -0.30]
radius = 0.05
"""


def _plan(tmp_path, name, *args):
    out = tmp_path / name
    code = main([*map(str, args), "--no-replay", "--quiet", "--out", str(out)])
    return code, (json.loads((out / "result.json").read_text()) if code == 0 else None)


def _run(command, argv: list[str]) -> tuple[int, str]:
    """A command run in this process: its exit code and its stderr (stdout dropped)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = command(argv)
    return code, err.getvalue()


def _scene(tmp_path, argv: list[str]) -> Scene:
    parser = build_parser()
    return scene_of(parser, parser.parse_args(argv), argv)


@pytest.mark.slow
def test_a_scene_file_plans_as_its_command_line_and_the_command_line_overrides_it(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE.format(robot="robot.urdf"))
    (tmp_path / "robot.urdf").write_text(PLANAR_2R.read_text())  # a path relative to the file
    code, from_file = _plan(tmp_path, "file", "--scene", scene)
    assert code == 0
    code, by_hand = _plan(tmp_path, "hand", PLANAR_2R, "--start", 0, -0.6096, "--goal", 0.6096, 0, "--margin", 0.02,
                          "--seed", 4, "--evals", 300, "--obstacle", 0.3, -0.3, 0.05)
    assert code == 0
    assert from_file["solution"]["x"] == by_hand["solution"]["x"]
    assert from_file["scenario"]["margin_m"] == 0.02 and from_file["optimizer"]["seed"] == 4
    code, overridden = _plan(tmp_path, "over", "--scene", scene, "--seed", 5, "--obstacle", 0.2, -0.45, 0.04)
    assert code == 0
    assert overridden["optimizer"]["seed"] == 5
    assert overridden["scenario"]["obstacles"] == [{"shape": "circle", "center": [0.2, -0.45], "radius": 0.04}]


def test_the_command_line_overrides_a_scene_file_field_by_field(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE.format(robot=PLANAR_2R) + "\n[[obstacles]]\nshape = \"capsule\"\nstart = [0.4, 0.4]\n"
                    "end = [0.5, 0.3]\nradius = 0.02\n")
    file_only = _scene(tmp_path, ["--scene", str(path)])
    assert file_only.start == (0.0, -0.6096) and file_only.margin_m == 0.02 and file_only.seed == 4
    assert file_only.evals == 300 and file_only.robot == str(PLANAR_2R)
    assert file_only.obstacles == (Circle((0.3, -0.3), 0.05), Capsule((0.4, 0.4), (0.5, 0.3), 0.02))
    assert file_only.method == "hybrid"  # not in the file: the default
    # an abbreviated option, --opt=value, and --start-q standing for --start
    over = _scene(tmp_path, ["--scene", str(path), "--see", "7", "--margin=0.03", "--start-q", "-1.5", "0.1"])
    assert (over.seed, over.margin_m, over.start, over.start_q) == (7, 0.03, None, (-1.5, 0.1))
    assert over.goal == file_only.goal and over.obstacles == file_only.obstacles and over.evals == 300
    # any obstacle option replaces all of the file's obstacles
    assert _scene(tmp_path, ["--scene", str(path), "--rectangle", "0.1", "0.4", "0.2", "0.1", "0"]).obstacles == (
        Rectangle((0.1, 0.4), 0.2, 0.1, 0.0),)
    # a robot on the command line replaces the file's
    assert _scene(tmp_path, [str(HUMAN_ARM), "--scene", str(path)]).robot == str(HUMAN_ARM)


def test_obstacles_keep_the_order_typed():
    argv = [str(PLANAR_2R), "--capsule", "0.4", "0.4", "0.5", "0.3", "0.02", "--obstacle", "0.3", "-0.3", "0.05",
            "--rectangle", "0.1", "0.4", "0.2", "0.1", "15", "--obstacle", "-0.3", "0.3", "0.05"]
    problem = build_problem(build_parser().parse_args(argv))[1]
    assert [type(o).__name__ for o in problem.obstacles] == ["Capsule", "Circle", "Rectangle", "Circle"]
    assert problem.obstacles[3] == Circle((-0.3, 0.3), 0.05)


def test_a_scene_files_obstacles_keep_their_order(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(f'robot = "{PLANAR_2R}"\n[[obstacles]]\nshape = "capsule"\nstart = [0.4, 0.4]\nend = [0.5, 0.3]\n'
                    'radius = 0.02\n[[obstacles]]\ncenter = [0.3, -0.3]\nradius = 0.05\n')
    assert [o.shape for o in read_scene(path).obstacles] == ["capsule", "circle"]


def test_a_result_fed_back_as_a_scene_plans_the_same_motion(tmp_path):
    # The 3-link arm: its goal posture is free, so the goal is planned to its point again.
    code, first = _plan(tmp_path, "first", HUMAN_ARM, "--evals", 400, "--seed", 2, "--obstacle", 0.3, -0.3, 0.05)
    assert code == 0
    code, again = _plan(tmp_path, "again", "--scene", tmp_path / "first/result.json")
    assert code == 0
    assert again["solution"]["x"] == first["solution"]["x"]
    assert again["fitness"]["f"] == first["fitness"]["f"]
    assert again["scenario"]["obstacles"] == first["scenario"]["obstacles"]


def test_a_result_plans_again_from_any_working_folder(tmp_path, monkeypatch):
    project = tmp_path / "project"
    (project / "robots").mkdir(parents=True)
    shutil.copy(PLANAR_2R, project / "robots" / "my_arm.urdf")  # not one of the shipped robots
    monkeypatch.chdir(project)
    assert main(["robots/my_arm.urdf", "--evals", "100", "--no-replay", "--quiet", "--out", "first"]) == 0
    recorded = json.loads((project / "first" / "result.json").read_text())["robot"]["urdf"]
    assert Path(recorded).is_absolute() and Path(recorded) == project / "robots" / "my_arm.urdf"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    result = project / "first" / "result.json"
    assert read_scene(result).robot == str(project / "robots" / "my_arm.urdf")
    # a file of an earlier version kept the path as typed: it is found next to the result
    document = json.loads(result.read_text())
    document["robot"]["urdf"] = "robots/my_arm.urdf"
    (project / "first" / "older.json").write_text(json.dumps(document))
    assert read_scene(project / "first" / "older.json").robot == str(project / "robots" / "my_arm.urdf")


def test_a_result_is_replanned_with_its_links_and_one_from_before_them_with_lines(tmp_path):
    scene = read_scene(FIRST_FORMAT)
    assert scene.link_radius == "none"
    assert (scene.method, scene.mode, scene.update, scene.colony, scene.evals) == ("paper", "penalty", "batch", 10, 400)
    assert scene.start_q is not None and scene.goal_q is not None and scene.start is None
    document = json.loads(FIRST_FORMAT.read_text())
    document["scenario"]["link_radius"] = "urdf"
    document["scenario"]["torque_limits"] = [None, 20.0]  # a joint without a limit: null
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    scene = read_scene(path)
    assert scene.link_radius == "urdf"
    assert math.isnan(scene.torque_limits_Nm[0]) and scene.torque_limits_Nm[1] == 20.0


def test_a_missing_scene_file_or_a_json_that_is_not_a_result_is_refused(tmp_path):
    with pytest.raises(SceneError, match="cannot read the scene file"):
        read_scene(tmp_path / "none.toml")
    other = tmp_path / "other.json"
    other.write_text('{"robot": {}}')
    with pytest.raises(SceneError, match=r"robot.urdf is missing: robot needs a string there"):
        read_scene(other)


ROBOT_LINE = f'robot = "{PLANAR_2R}"\n'


@pytest.mark.parametrize(
    "text, message",
    [
        (ROBOT_LINE + "speed = 3\n", "it has an unknown key 'speed' (known: robot, start"),
        (ROBOT_LINE + "margin = -1\n", "margin must be a number in [0, 100] m, got -1"),
        (ROBOT_LINE + 'margin = "0.1"\n', "margin must be a number in [0, 100] m, got a string ('0.1')"),
        (ROBOT_LINE + "margin = nan\n", "margin must be a number in [0, 100] m, got nan"),
        (ROBOT_LINE + "joint_margin = inf\n", "joint_margin must be a number in [0, 1] rad, got inf"),
        (ROBOT_LINE + 'start = "left"\n', "start must be an array of 2 numbers in [-1000, 1000] m, got a string"),
        (ROBOT_LINE + "start = [1, 2, 3]\n", "start must be an array of 2 numbers in [-1000, 1000] m, got an array"),
        (ROBOT_LINE + "start = {x = 1}\n", "start must be an array of 2 numbers in [-1000, 1000] m, got a table"),
        ("robot = 5\n", "robot must be a string, got an integer (5)"),
        (ROBOT_LINE + "optimizer = 3\n", "optimizer must be a table, got an integer (3)"),
        (ROBOT_LINE + "obstacles = {a = 1}\n", "obstacles must be an array of at most 100 items"),
        (ROBOT_LINE + "obstacles = [1]\n", "obstacles[1] must be a table with a shape and its fields, got an integer"),
        (ROBOT_LINE + '[[obstacles]]\nshape = "star"\n', "obstacles[1].shape must be one of 'circle'"),
        (ROBOT_LINE + '[[obstacles]]\nshape = "circle"\ncenter = [0, 0]\n', "obstacles[1].radius is missing"),
        (ROBOT_LINE + '[[obstacles]]\ncenter = [0.3, 0.3]\nradius = 0.05\ncolour = "red"\n',
         "obstacles[1] (a circle) has an unknown key 'colour' (known: shape, center, radius)"),
        (ROBOT_LINE + '[[obstacles]]\ncenter = [0.3, 0.3]\nradius = -0.05\n', "obstacles[1] is not a valid circle"),
        (ROBOT_LINE + '[[obstacles]]\nshape = "polygon"\nvertices = [[0, 0], [1, 0], "x"]\n',
         "obstacles[1].vertices[3] must be an array of 2 numbers"),
        (ROBOT_LINE + "[optimizer]\nspeed = 2\n", "optimizer has an unknown key 'speed'"),
        (ROBOT_LINE + '[optimizer]\nseed = "2"\n', "optimizer.seed must be a whole number from 0 to 4294967295, got a"),
        (ROBOT_LINE + "[optimizer]\nevals = 2.5\n", "optimizer.evals must be a whole number from 2 to 10000000, got"),
        (ROBOT_LINE + '[optimizer]\nmethod = "bogus"\n', "optimizer.method must be one of 'hybrid', 'paper'"),
        (ROBOT_LINE + "[optimizer]\npolish = 1\n", "optimizer.polish must be true or false, got an integer (1)"),
        ("robot = \n", "is not valid TOML"),
        (ROBOT_LINE + 'link_radius = "thick"\n', "link_radius must be one of 'urdf', 'none', got a string ('thick')"),
        (ROBOT_LINE + "weights = [1, 2]\n", "weights must be an array of 4 numbers in [0, 1000000], got an array of 2"),
        (ROBOT_LINE + "weights = 3\n", "weights must be an array of 4 numbers in [0, 1000000] or a table, got an int"),
        (ROBOT_LINE + 'weights = {f_q = "2"}\n', "weights.f_q must be a number in [0, 1000000], got a string"),
        (ROBOT_LINE + "torque_limits = [1, 0]\n", "torque_limits[2] must be a number in (0, 1000000] N·m, got 0"),
        (ROBOT_LINE + 'velocity_limits = "fast"\n', "velocity_limits must be one of 'none', got a string ('fast')"),
        (ROBOT_LINE + "velocity_limits = [1, -1]\n", "velocity_limits[2] must be a number in (0, 1000000] rad/s"),
        (ROBOT_LINE + "gravity = [0, 0]\n", "gravity must be an array of 3 numbers"),
        (ROBOT_LINE + "via_points = 2.5\n", "via_points must be a whole number from 1 to 20, got a number (2.5)"),
        (ROBOT_LINE + "samples = true\n", "samples must be a whole number from 2 to 1000, got a boolean (true)"),
        (ROBOT_LINE + 'elbow = "left"\n', "elbow must be one of 'up', 'down'"),
        (ROBOT_LINE + "goal = 1979-05-27\n", "goal must be an array of 2 numbers in [-1000, 1000] m, got a date value"),
        (ROBOT_LINE + "start_q = [0.0, 1.0, 2.0]\n", "scene file '{path}': start_q needs 2 numbers for the 2 joints"),
        (ROBOT_LINE + "start = [0, -0.6]\nstart_q = [0.0, 1.0]\n", "start as a point (start) or as joint angles"),
        (ROBOT_LINE + 'elbow = "up"\nrobot = "x"\n', "is not valid TOML"),  # a key twice
        (ROBOT_LINE + "start = " + "[" * 100 + "]" * 100 + "\n", "nests arrays or tables deeper than 16 levels"),
        (ROBOT_LINE + "start = " + "[" * 20000 + "]" * 20000 + "\n", "nests arrays or tables too deeply to be read"),
        (ROBOT_LINE + "start_q = [" + "0.0, " * 100_000 + "]\n",
         "start_q must be an array of 1 to 64 numbers in [-100, 100] rad, got an array of 100000 items"),
        (ROBOT_LINE + "seed = " + "9" * 5000 + "\n", "too long to read"),
    ],
)
def test_bad_scene_files_are_one_sentence_that_names_the_field_and_exit_2(tmp_path, text, message):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    code, error = _run(main, ["--scene", str(path), "--no-replay", "--out", str(tmp_path / "out")])
    assert code == 2
    assert len(error.strip().splitlines()) == 1 and "Traceback" not in error
    assert error.startswith(f"abc-traj-plan: error: scene file '{path}'")
    assert message.format(path=path) in error
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("weights", ['{"--out" = 7}', '{"--seed" = 3}', '{"f_q=1 --out" = 2}'])
def test_a_key_that_looks_like_an_option_is_an_unknown_weight_name(tmp_path, monkeypatch, weights):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "scene.toml"
    path.write_text(f"{ROBOT_LINE}weights = {weights}\n")
    code, error = _run(main, ["--scene", str(path), "--no-replay", "--quiet", "--evals", "100", "--out", "out"])
    assert code == 2 and "weights (weights by term name) has an unknown name" in error
    assert list(tmp_path.iterdir()) == [path]  # no ./7/, no out/


def test_the_text_choices_of_the_schema_are_the_planners():
    from abc_traj.optimize.abc import _UPDATE_MODES
    from abc_traj.planning.planner import MODES
    from abc_traj.planning.problem import LINK_RADII

    assert (inputs.LINK_RADII, inputs.MODES, inputs.UPDATES) == (LINK_RADII, MODES, _UPDATE_MODES)


def test_a_scene_is_frozen_and_its_weights_too():
    scene = Scene(weights={"f_q": 1.0})
    with pytest.raises(AttributeError):
        scene.seed = 3
    with pytest.raises(TypeError):
        scene.weights["f_q"] = 2.0


@pytest.mark.slow
@pytest.mark.parametrize("scene", SCENES, ids=[p.stem for p in SCENES])
def test_every_shipped_scene_plans_feasible(planned_scene, scene):
    document = planned_scene(scene)
    assert document["fitness"]["feasible"], document["fitness"]["infeasibility"]
    if document["scenario"]["obstacles"]:
        assert document["fitness"]["min_clearance"] > 0


def test_the_shipped_paper_scenes_are_the_papers_cases():
    from abc_traj_studies.experiments import CASES

    for name, case in CASES.items():
        file = f"{name.split()[0].lower()}_{'obstacle' if case.obstacles else 'free'}.toml"
        scene = read_scene(SCENES[0].parent / file)
        assert Path(scene.robot).name == case.urdf
        assert scene.start == tuple(case.start), name
        assert scene.goal == tuple(case.goal), name
        assert scene.link_radius == "urdf", name  # the links as thick as the URDF's geometry
        assert [(o.center, o.radius) for o in scene.obstacles] == [(tuple(o[:2]), o[2]) for o in case.obstacles]


# --------------------------------------------------------------------------- scene files of any shape
# TOML values of every kind, nested a little: what a hostile or careless file may hold.
_SCALARS = st.one_of(
    st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
    st.text(max_size=8), st.sampled_from(["urdf", "none", "up", "paper", "circle", "hybrid", "--out"]),
)
_VALUES = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
    st.sampled_from(["shape", "center", "radius", "seed", "x", "f_q", "--out"]), inner, max_size=3), max_leaves=8)
_KEYS = ["start", "start_q", "goal", "goal_q", "margin", "link_radius", "joint_margin", "weights", "torque_limits",
         "velocity_limits", "gravity", "via_points", "samples", "elbow", "tip", "optimizer", "obstacles", "speed"]


def _toml(value) -> str:
    """A value in TOML's inline form."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(map(_toml, value)) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + "}"


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(document=st.dictionaries(st.sampled_from(_KEYS), _VALUES, max_size=3))
def test_a_scene_file_of_any_shape_plans_or_is_one_sentence_and_exit_2(tmp_path_factory, document):
    folder = tmp_path_factory.mktemp("scene")
    path = folder / "scene.toml"
    path.write_text(ROBOT_LINE + "".join(f"{json.dumps(k)} = {_toml(v)}\n" for k, v in document.items()))
    out = folder / "out"
    code, error = _run(main, ["--scene", str(path), "--no-replay", "--quiet", "--evals", "200", "--samples", "8",
                              "--out", str(out)])
    assert "Traceback" not in error
    if code == 2:
        assert len(error.strip().splitlines()) == 1 and error.startswith("abc-traj-plan: error: ")
        assert not out.exists()
    else:
        assert code in (0, 3) and (out / "result.json").is_file()


def test_a_result_whose_robot_is_lost_names_the_file_unless_the_robot_is_given(tmp_path):
    document = json.loads(FIRST_FORMAT.read_text())
    document["robot"]["urdf"] = "/nowhere/lost_arm.urdf"
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    code, error = _run(main, ["--scene", str(path), "--no-replay", "--out", str(tmp_path / "out")])
    assert code == 2 and f"result file '{path}': its robot '/nowhere/lost_arm.urdf' is not found" in error
    assert _scene(tmp_path, [str(PLANAR_2R), "--scene", str(path)]).robot == str(PLANAR_2R)


def test_velocity_limits_are_the_urdfs_unless_a_scene_gives_them(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(ROBOT_LINE)
    assert read_scene(path).velocity_limits_rad_s is None
    assert build_problem(read_scene(path))[1].velocity_limits_rad_s.tolist() == [10.0, 10.0]  # the URDF's
    path.write_text(ROBOT_LINE + 'velocity_limits = [5, "none"]\n')
    scene = read_scene(path)
    assert scene.velocity_limits_rad_s[0] == 5.0 and math.isnan(scene.velocity_limits_rad_s[1])
    path.write_text(ROBOT_LINE + 'velocity_limits = "none"\n')
    assert read_scene(path).velocity_limits_rad_s == "none"
    assert all(map(math.isnan, build_problem(read_scene(path))[1].velocity_limits_rad_s))
    # on the command line: 'none' for every joint, or per joint
    assert _scene(tmp_path, [str(PLANAR_2R), "--velocity-limits", "none"]).velocity_limits_rad_s == "none"
    assert _scene(tmp_path, ["--scene", str(path), "--velocity-limits", "3", "4"]).velocity_limits_rad_s == (3.0, 4.0)
    # a result of a version before the velocity limits was planned without them
    assert read_scene(FIRST_FORMAT).velocity_limits_rad_s == "none"
    document = json.loads(FIRST_FORMAT.read_text())
    document["scenario"]["velocity_limits"] = [10.0, None]
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    speeds = read_scene(path).velocity_limits_rad_s
    assert speeds[0] == 10.0 and math.isnan(speeds[1])


def test_the_result_of_every_method_fits_the_schema_and_plans_again(tmp_path, arm2):
    from abc_traj.io.outputs import write_json
    from abc_traj.planning import methods
    from abc_traj.planning.planner import plan, result_dict
    from abc_traj.planning.problem import PlanningProblem

    problem = PlanningProblem(arm2, (0.0, -0.6096), (0.6096, 0.0), samples_per_segment=8)
    for method in [m for m in methods.names() if not methods.requirement(m)]:
        path = tmp_path / f"{method.replace(' ', '_')}.json"
        document = result_dict(plan(problem, method=method, max_evals=60, seed=1))
        write_json(path, document)
        scene = read_scene(path, methods=methods.names)
        recorded = document["optimizer"]["method"]  # a preset of the paper's ABC is "paper" and its settings
        assert (scene.method, scene.seed, scene.evals, scene.samples_per_segment) == (recorded, 1, 60, 8), method

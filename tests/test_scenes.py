"""Scene files: TOML scenes and result.json files as command-line arguments."""

import json
from pathlib import Path

import pytest
from conftest import HUMAN_ARM, PLANAR_2R, SCENES

from abc_traj.cli import main
from abc_traj.io.scenes import SceneError, scene_arguments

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


def test_a_result_fed_back_as_a_scene_plans_the_same_motion(tmp_path):
    # The 3-link arm: its goal posture is free, so the goal is planned to its point again.
    code, first = _plan(tmp_path, "first", HUMAN_ARM, "--evals", 400, "--seed", 2, "--obstacle", 0.3, -0.3, 0.05)
    assert code == 0
    code, again = _plan(tmp_path, "again", "--scene", tmp_path / "first/result.json")
    assert code == 0
    assert again["solution"]["x"] == first["solution"]["x"]
    assert again["fitness"]["f"] == first["fitness"]["f"]
    assert again["scenario"]["obstacles"] == first["scenario"]["obstacles"]


@pytest.mark.parametrize(
    "text, message",
    [
        ('robot = "r.urdf"\nspeed = 3\n', "unknown key(s) speed"),
        ('robot = "r.urdf"\nmargin = -1\n', "scene file '{path}': argument --margin"),
        ('robot = "r.urdf"\nstart = "left"\n', "argument --start"),
        ('robot = "r.urdf"\n[[obstacles]]\nshape = "star"\n', "unknown shape 'star'"),
        ('robot = "r.urdf"\n[[obstacles]]\nshape = "circle"\ncenter = [0, 0]\n', "radius missing"),
        ('robot = "r.urdf"\n[optimizer]\nspeed = 2\n', "[optimizer] takes"),
        ("robot = \n", "is not valid TOML"),
        ('robot = "r.urdf"\nlink_radius = "thick"\n', "argument --link-radius: invalid choice"),
    ],
)
def test_bad_scene_files_are_one_sentence_and_exit_2(tmp_path, capsys, text, message):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    (tmp_path / "r.urdf").write_text(PLANAR_2R.read_text())
    assert main(["--scene", str(path), "--no-replay", "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and message.format(path=path) in error
    assert not (tmp_path / "out").exists()


def test_a_result_is_replanned_with_its_links_and_one_from_before_them_with_lines(tmp_path):
    first_format = Path(__file__).parent / "data" / "result_format_0_1_0.json"
    assert dict(scene_arguments(first_format)[1])["--link-radius"] == ["none"]
    document = json.loads(first_format.read_text())
    document["scenario"]["link_radius"] = "urdf"
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    assert dict(scene_arguments(path)[1])["--link-radius"] == ["urdf"]


def test_a_missing_scene_file_or_a_json_that_is_not_a_result_is_refused(tmp_path):
    with pytest.raises(SceneError, match="cannot read the scene file"):
        scene_arguments(tmp_path / "none.toml")
    other = tmp_path / "other.json"
    other.write_text('{"robot": {}}')
    with pytest.raises(SceneError, match="not a scene file nor a result.json"):
        scene_arguments(other)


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
        robot, arguments = scene_arguments(SCENES[0].parent / file)
        assert Path(robot).name == case.urdf
        given = dict(arguments)
        assert [float(v) for v in given["--start"]] == list(case.start), name
        assert [float(v) for v in given["--goal"]] == list(case.goal), name
        assert "--link-radius" not in given, name  # the links as thick as the URDF's geometry
        assert [tuple(float(v) for v in values) for option, values in arguments if option == "--obstacle"] == \
            [tuple(o) for o in case.obstacles]

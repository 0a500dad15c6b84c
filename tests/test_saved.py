"""Reading saved results back, including the first result.json format (tests/data), and the
schema every file is checked against first."""

import copy
import json
import math

import numpy as np
import pytest
from conftest import PLANAR_2R, REPO
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from abc_traj.io.saved import SavedResultError, describe_infeasibility, load_result, panel_lines, shown_fitness

# result.json as version 0.1.0 wrote it (2R, obstacle case, 400 evaluations, 6 samples per segment)
FIRST_FORMAT = REPO / "tests" / "data" / "result_format_0_1_0.json"


def test_the_first_format_is_read_with_its_robot_and_scene(arm2):
    saved = load_result(FIRST_FORMAT)
    assert saved.arm.joint_names == ["shoulder", "elbow"] and saved.arm.urdf_path.name == "planar_2r.urdf"
    document = json.loads(FIRST_FORMAT.read_text())
    assert "infeasibility" not in document["fitness"] and "time_optimal" not in document
    np.testing.assert_array_equal(saved.t_s, document["samples"]["t"])
    assert saved.q_rad.shape == (len(saved.t_s), 2) and saved.tau_Nm.shape == saved.q_rad.shape
    # the recomputed tip is the tip the file recorded
    np.testing.assert_allclose(saved.chain_m[:, -1], document["samples"]["tip"], atol=1e-12)
    assert [(c.center, c.radius) for c in saved.obstacles] == [((0.3, -0.3), 0.05)]
    assert saved.margin_m == 0.01 and not saved.retimed
    np.testing.assert_array_equal(saved.torque_limits_Nm, [45.0, 20.0])
    # its velocities are read for the figure; it planned with no velocity limits (none existed then)
    np.testing.assert_array_equal(saved.qd_rad_s, document["samples"]["qd"])
    np.testing.assert_array_equal(saved.velocity_limits_rad_s, [np.inf, np.inf])
    np.testing.assert_allclose(saved.segment_times_s.sum(), saved.t_s[-1])
    lines = panel_lines(saved.document)
    assert lines[0].startswith("f 9.766")
    assert "feasible NO (dense check)" in lines
    assert "min clearance -47.48 mm" in lines


def test_obstacles_of_every_shape_are_read_back(tmp_path):
    from abc_traj.motion.obstacles import Capsule, Circle, ConvexPolygon, Rectangle

    shapes = (Circle((0.3, -0.3), 0.05), Rectangle((0.1, 0.4), 0.2, 0.1, 15.0),
              ConvexPolygon(((-0.4, 0.1), (-0.3, 0.1), (-0.35, 0.2))), Capsule((0.4, 0.4), (0.5, 0.3), 0.02))
    document = json.loads(FIRST_FORMAT.read_text())
    document["scenario"]["obstacles"] = [o.as_dict() for o in shapes]
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    assert load_result(path).obstacles == shapes


def test_reasons_for_infeasibility_are_shown_when_the_file_has_them():
    document = json.loads(FIRST_FORMAT.read_text())
    document["fitness"]["infeasibility"] = [
        {"constraint": "obstacle", "where": "obstacle 1, link 2", "time_s": 1.2345, "amount": 0.0475, "limit": 0.05,
         "unit": "m"},
        {"constraint": "torque", "where": "joint elbow", "time_s": 0.1, "amount": 1.5, "limit": 20.0, "unit": "N·m"},
    ]
    lines = panel_lines(document)
    at = lines.index("feasible NO (dense check)")
    # a file from before the intervals were kept: the worst instant alone
    assert lines[at + 1] == "  link inside an obstacle: obstacle 1, link 2, by 47.5 mm at t = 1.234 s (limit 50 mm)"
    assert lines[at + 2] == "  torque over its limit: joint elbow, by 1.5 N·m at t = 0.100 s (limit 20 N·m)"
    joint_limit = {"constraint": "joint_limit", "where": "joint shoulder", "amount": 0.1, "unit": "rad"}
    assert describe_infeasibility(joint_limit) == "joint outside its limit: joint shoulder, by 0.1 rad"
    speed = {"constraint": "velocity", "where": "joint elbow", "time_s": 0.2, "amount": 0.5, "limit": 10,
             "unit": "rad/s", "intervals": [{"start_s": 0.1, "end_s": 0.25, "worst_s": 0.2, "amount": 0.5},
                           {"start_s": 0.6, "end_s": 0.6, "worst_s": 0.6, "amount": 0.1}]}
    assert describe_infeasibility(speed) == ("joint speed over its limit: joint elbow, by 0.5 rad/s at t = 0.200 s "
                                             "(limit 10 rad/s); broken over 0.100–0.250, 0.600 s (2 intervals)")


def test_link_radii_and_coals_clearance_are_read_back_and_older_files_have_line_links(tmp_path):
    assert load_result(FIRST_FORMAT).link_radii_m is None
    document = json.loads(FIRST_FORMAT.read_text())
    document["scenario"]["link_radii_m"] = [0.0125, 0.0125]
    document["fitness"]["exact_clearance"] = {"clearance_m": 0.01234, "link": "link2", "obstacle": 0,
                                              "obstacle_shape": "circle", "time_s": 0.5, "checker": "coal"}
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    np.testing.assert_array_equal(load_result(path).link_radii_m, [0.0125, 0.0125])
    assert "  coal 12.34 mm: link2 to obstacle 1 at t = 0.5 s" in panel_lines(document)


def test_a_result_moved_elsewhere_finds_its_robot_among_ours(tmp_path):
    document = json.loads(FIRST_FORMAT.read_text())
    document["robot"]["urdf"] = "/somewhere/else/robots/planar_2r.urdf"
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    assert load_result(path).arm.n == 2
    assert load_result(path, urdf=PLANAR_2R).arm.urdf_path == PLANAR_2R


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d.pop("samples"), "it has no 'samples'"),
        (lambda d: d["samples"].pop("q"), "samples.q is missing: samples needs an array of 1 to 1000000 items"),
        (lambda d: d["samples"].update(t=d["samples"]["t"][:-1]), "disagree in length"),
        (lambda d: d["samples"].update(t=d["samples"]["t"][::-1]), "do not increase"),
        (lambda d: d["robot"].update(urdf="robots/unknown_arm.urdf"),
         "its robot 'robots/unknown_arm.urdf' is not found"),
        (lambda d: d["robot"].update(joints=["a", "b"]), "moves the joints a, b"),
        (lambda d: d["scenario"].update(obstacles=[{"centre": [0, 0]}]),
         "scenario.obstacles[1].center is missing: scenario.obstacles[1] (a circle) needs an array of 2 numbers"),
        # a wrong type anywhere a reader looks: one sentence with the field, the type wanted and found
        (lambda d: d["scenario"].update(margin_m="0.01"),
         "scenario.margin_m must be a number in [0, 100] m, got a string ('0.01')"),
        (lambda d: d["scenario"].update(obstacles=5), "scenario.obstacles must be an array of at most 100 items"),
        (lambda d: d["scenario"]["obstacles"][0].update(colour="red"),
         "scenario.obstacles[1] (a circle) has an unknown key 'colour' (known: shape, center, radius)"),
        (lambda d: d.update(samples=[1, 2]), "samples must be an object, got an array of 2 items"),
        (lambda d: d["samples"].update(q=5), "samples.q must be an array of 1 to 1000000 items, each an array"),
        (lambda d: d["samples"]["q"][3].append(0.0), "the rows of samples.q and samples.tau differ in length"),
        (lambda d: d["samples"]["t"].__setitem__(2, math.nan), "samples.t[3] must be a finite number, got nan"),
        (lambda d: d["robot"].update(urdf=5), "robot.urdf must be a string, got an integer (5)"),
        (lambda d: d.update(robot=[]), "robot must be an object, got an array of 0 items"),
        (lambda d: d["robot"].update(joints="shoulder"), "robot.joints must be an array of 1 to 64 items"),
        (lambda d: d["scenario"].update(gravity=[0, 0, "down"]), "scenario.gravity[3] must be a number in [-1000"),
        (lambda d: d["scenario"].update(torque_limits=["45", 20]), "scenario.torque_limits[1] must be a number in (0,"),
        # limits of another number of joints than the robot's
        (lambda d: d["scenario"].update(torque_limits=[45, 20, 10]),
         "its scenario.torque_limits has 3 values but its robot has 2 joints"),
        (lambda d: d["scenario"].update(velocity_limits=[10]),
         "its scenario.velocity_limits has 1 value but its robot has 2 joints"),
        (lambda d: d["fitness"].update(peak_torque=["a", "b"]), "fitness.peak_torque[1] must be a number, got a str"),
        (lambda d: d["fitness"].update(f={"value": 1}), "fitness.f must be a number, got an object"),
        (lambda d: d["fitness"].update(infeasibility=[{"time_s": "now"}]), "fitness.infeasibility[1].time_s must be"),
        (lambda d: d["fitness"].update(exact_clearance={"obstacle": -1}), "fitness.exact_clearance.obstacle must be"),
        (lambda d: d.update(time_optimal={"duration_s": "long"}), "time_optimal.duration_s must be a number"),
        (lambda d: d["history"].update(best_f=[[1.0]]), "history.best_f[1] must be a number, got an array of 1 item"),
        (lambda d: d["optimizer"].update(seed=-1), "optimizer.seed must be a whole number from 0 to 4294967295"),
        (lambda d: d["scenario"].update(term_weights={"--out": 7}), "has an unknown name '--out' (known: f_ot"),
        (lambda d: d["scenario"].update(start=[[[[[[[[[[[[[[[[[0]]]]]]]]]]]]]]]]]), "deeper than 16 levels"),
        # a motion that no plan makes, whose replay frames would fill the memory
        (lambda d: d["samples"].update(t=[0.0, 1e12], q=[[0, 0], [1, 1]], tau=[[0, 0], [0, 0]]),
         "its motion lasts 1e+12 s, more than the 3600 s a replay shows"),
    ],
)
def test_files_that_cannot_be_replayed_say_why_in_one_sentence(tmp_path, change, message):
    document = json.loads(FIRST_FORMAT.read_text())
    change(document)
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    with pytest.raises(SavedResultError) as info:
        load_result(path)
    assert message in str(info.value) and str(path) in str(info.value)
    assert "\n" not in str(info.value)


def test_a_result_with_keys_that_a_later_version_added_is_read(tmp_path):
    document = json.loads(FIRST_FORMAT.read_text())
    document["a_later_key"] = {"anything": [1, "x"]}
    document["fitness"]["a_later_term"] = "shown elsewhere"
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    assert load_result(path).document["a_later_key"] == {"anything": [1, "x"]}


def test_a_huge_or_deep_document_is_refused_before_its_values_are_checked():
    from abc_traj.io.schema import SchemaError, check_shape

    with pytest.raises(SchemaError, match="deeper than 3 levels"):
        check_shape({"a": [[[1]]]}, max_depth=3)
    with pytest.raises(SchemaError, match="more than 10 values"):
        check_shape({"a": list(range(20))}, max_values=10)
    check_shape({"a": [[1, 2], [3, 4]]}, max_depth=3, max_values=10)


@pytest.mark.parametrize(
    "content, message",
    [(None, "no such file"), ("{not json", "not valid JSON"), ("[1, 2]", "it must be an object, got an array"),
     ("[" * 100_000 + "]" * 100_000, "nests arrays or objects too deeply to be read"),
     ('{"robot": ' + "9" * 5000 + "}", "a whole number too long to read")],
)
def test_unreadable_files_say_why(tmp_path, content, message):
    path = tmp_path / "result.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(SavedResultError, match=message):
        load_result(path)


def _retimed(document: dict, with_its_fitness: bool) -> dict:
    """``document`` retimed as --retime writes it: the motion 10 times as fast, its numbers in
    ``retimed_fitness`` (with_its_fitness) or, as an earlier version wrote it, in ``time_optimal`` only."""
    document = json.loads(json.dumps(document))
    samples = document["samples"]
    document["retimed_samples"] = {**samples, "t": [t / 10 for t in samples["t"]]}
    duration = samples["t"][-1] / 10
    document["time_optimal"] = {"duration_s": duration, "plan_duration_s": samples["t"][-1], "applied": True,
                                "peak_torque": [44.96, 19.96], "min_clearance": 0.00952, "feasible": True}
    if with_its_fitness:
        document["retimed_fitness"] = {
            "f": 8.25, "f_f": 8.25, "f_ot": 0.0, "f_q": 3.2, "f_c": 0.93, "t_T": duration, "f_ob": 1.0,
            "min_clearance": 0.00952, "peak_torque": [44.96, 19.96], "feasible": True, "infeasibility": [],
            "exact_clearance": {"clearance_m": 0.0149, "link": "link2", "obstacle": 0, "time_s": 0.04115},
        }
    return document


def test_a_retimed_result_shows_the_retimed_motions_numbers_and_the_planned_timings_labelled(tmp_path):
    document = _retimed(json.loads(FIRST_FORMAT.read_text()), with_its_fitness=True)
    assert shown_fitness(document) is document["retimed_fitness"]
    lines = panel_lines(document)
    duration = document["retimed_fitness"]["t_T"]
    assert lines[:3] == ["f 8.25  = f_f 8.25 / f_ob 1", "  f_ot 0 N·m  f_q 3.2 rad",
                         f"  f_c 0.93 m  t_T {duration:.4g} s"]
    assert "feasible yes (the retimed motion's check, coal)" in lines
    assert "min clearance 9.52 mm" in lines and "  coal 14.90 mm: link2 to obstacle 1 at t = 0.04115 s" in lines
    assert "peak torque shoulder 45/45, elbow 20/20 N·m" in lines
    planned = document["fitness"]
    at = lines.index(f"planned timing: f {planned['f']:.4g}, t_T {planned['t_T']:.4g} s, feasible NO")
    assert lines[at + 1].startswith("  peak torque shoulder") and lines[at + 2] == "  min clearance -47.48 mm"
    assert lines[at + 3] == f"time-optimal (toppra) {duration:.4g} s (shown, feasible)"
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    saved = load_result(path)
    assert saved.retimed and saved.t_s[-1] == pytest.approx(duration)


def test_a_retimed_result_of_an_earlier_version_shows_what_its_time_optimal_says(tmp_path):
    document = _retimed(json.loads(FIRST_FORMAT.read_text()), with_its_fitness=False)
    duration = document["time_optimal"]["duration_s"]
    lines = panel_lines(document)
    assert lines[0] == "f -  = f_f - / f_ob -" and lines[2] == f"  f_c -  t_T {duration:.4g} s"
    assert "feasible yes (the retimed motion's check)" in lines and "min clearance 9.52 mm" in lines
    assert "peak torque shoulder 45/45, elbow 20/20 N·m" in lines
    assert any(line.startswith("planned timing: f 9.766") for line in lines)
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    assert load_result(path).retimed  # still replayed


def test_a_result_that_was_not_retimed_shows_its_plans_numbers():
    document = json.loads(FIRST_FORMAT.read_text())
    assert shown_fitness(document) is document["fitness"]
    assert not any("planned timing" in line for line in panel_lines(document))


# --------------------------------------------------------------------------- results of any shape
_SCALARS = st.one_of(st.none(), st.integers(-10, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                     st.booleans(), st.text(max_size=6))
_VALUES = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(
    st.sampled_from(["t", "q", "tau", "urdf", "shape", "center", "radius", "x"]), inner, max_size=3), max_leaves=6)


def _places(document, where=()):
    """Every (container, key) of a document, for one value to be replaced, removed or added."""
    items = document.items() if isinstance(document, dict) else enumerate(document)
    for key, value in items:
        yield where + (key,)
        if isinstance(value, dict | list) and len(value) < 50:  # not into the samples' long arrays
            yield from _places(value, where + (key,))


_BASE = json.loads(FIRST_FORMAT.read_text())
_PLACES = list(_places(_BASE))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=st.lists(st.tuples(st.sampled_from(_PLACES), st.sampled_from(["set", "drop", "add"]), _VALUES),
                        min_size=1, max_size=3))
def test_a_result_of_any_shape_is_read_or_refused_in_one_sentence(tmp_path_factory, changes):
    document = copy.deepcopy(_BASE)
    for place, how, value in changes:
        container = document
        try:
            for key in place[:-1]:
                container = container[key]
            if how == "set":
                container[place[-1]] = value
            elif how == "drop":
                del container[place[-1]]
            elif isinstance(container, dict):
                container[f"{place[-1]}_added"] = value
            else:
                container.append(value)
        except (KeyError, IndexError, TypeError):  # an earlier change removed or replaced that place
            continue
    path = tmp_path_factory.mktemp("result") / "result.json"
    path.write_text(json.dumps(document))
    try:
        saved = load_result(path)
    except SavedResultError as exc:
        assert str(path) in str(exc) and "\n" not in str(exc)
    else:  # what was read can be shown
        assert saved.q_rad.shape == (len(saved.t_s), saved.arm.n)
        assert all(isinstance(line, str) for line in panel_lines(saved.document, saved.arm.joint_names))


def test_a_retimed_results_numbers_are_checked_as_the_plans(tmp_path):
    document = _retimed(json.loads(FIRST_FORMAT.read_text()), with_its_fitness=True)
    document["retimed_fitness"]["peak_torque"] = ["high", 19.96]
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    with pytest.raises(SavedResultError, match=r"retimed_fitness\.peak_torque\[1\] must be a number"):
        load_result(path)


def test_the_label_names_the_method_that_planned_not_the_colony_every_file_names(tmp_path):
    assert load_result(FIRST_FORMAT).label.startswith("planar_2r, abc seed 0 (")  # the first format: no method
    document = json.loads(FIRST_FORMAT.read_text())
    document["optimizer"] |= {"method": "scipy DE", "seed": 3}
    path = tmp_path / "de" / "result.json"
    path.parent.mkdir()
    path.write_text(json.dumps(document))
    assert load_result(path, PLANAR_2R).label == "planar_2r, scipy DE seed 3 (de)"

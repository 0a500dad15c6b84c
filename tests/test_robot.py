"""The robot model against closed-form physics and against Pinocchio itself."""

import numpy as np
import pinocchio as pin
import pytest
from conftest import ERD_ROBOTS, HUMAN_ARM, PLANAR_2R, broken_2r
from hypothesis import given, settings
from hypothesis import strategies as st

from abc_traj.model.robot import PlanarArm, RobotModelError, UnreachableError

# The paper's rods, written out here rather than read from the URDF.
MASS_KG = 0.175
LENGTH_M = 0.3048
G = 9.81


def two_link_torques(q, qd, qdd, gravity_along_minus_y: float) -> np.ndarray:
    """Lagrangian dynamics of two uniform rods (Spong, Robot Modeling and Control, §7.4)."""
    m1 = m2 = MASS_KG
    l1 = LENGTH_M
    lc1 = lc2 = LENGTH_M / 2
    i1 = i2 = MASS_KG * LENGTH_M**2 / 12
    q1, q2 = q[:, 0], q[:, 1]
    c2, s2 = np.cos(q2), np.sin(q2)
    m11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + i1 + i2
    m12 = m2 * (lc2**2 + l1 * lc2 * c2) + i2
    m22 = m2 * lc2**2 + i2
    h = -m2 * l1 * lc2 * s2
    coriolis1 = h * qd[:, 1] ** 2 + 2 * h * qd[:, 0] * qd[:, 1]
    coriolis2 = -h * qd[:, 0] ** 2
    g = gravity_along_minus_y
    gravity1 = (m1 * lc1 + m2 * l1) * g * np.cos(q1) + m2 * lc2 * g * np.cos(q1 + q2)
    gravity2 = m2 * lc2 * g * np.cos(q1 + q2)
    tau1 = m11 * qdd[:, 0] + m12 * qdd[:, 1] + coriolis1 + gravity1
    tau2 = m12 * qdd[:, 0] + m22 * qdd[:, 1] + coriolis2 + gravity2
    return np.stack([tau1, tau2], axis=1)


def random_states(rng, rows, n):
    q = rng.uniform(-np.pi, np.pi, (rows, n))
    qd = rng.uniform(-5, 5, (rows, n))
    qdd = rng.uniform(-50, 50, (rows, n))
    return q, qd, qdd


@pytest.fixture
def horizontal_2r(tmp_path) -> PlanarArm:
    """The 2R with its first joint turned so that the plane is horizontal."""
    text = PLANAR_2R.read_text().replace('rpy="1.5707963267948966 0 0"', 'rpy="0 0 0"', 1)
    path = tmp_path / "horizontal_2r.urdf"
    path.write_text(text)
    return PlanarArm(path)


def test_vertical_2r_torques_match_lagrangian_dynamics(arm2):
    q, qd, qdd = random_states(np.random.default_rng(1), 500, 2)
    expected = two_link_torques(q, qd, qdd, gravity_along_minus_y=G)
    np.testing.assert_allclose(arm2.inverse_dynamics(q, qd, qdd), expected, rtol=0, atol=1e-9)


def test_horizontal_2r_has_no_gravity_torque(horizontal_2r):
    np.testing.assert_allclose(horizontal_2r.plane.normal, [0, 0, 1], atol=1e-12)
    q, qd, qdd = random_states(np.random.default_rng(2), 500, 2)
    expected = two_link_torques(q, qd, qdd, gravity_along_minus_y=0.0)
    np.testing.assert_allclose(horizontal_2r.inverse_dynamics(q, qd, qdd), expected, atol=1e-9)
    rest = horizontal_2r.inverse_dynamics(q, 0 * qd, 0 * qdd)
    np.testing.assert_allclose(rest, 0.0, atol=1e-12)


def test_gravity_override_scales_static_torque(tmp_path):
    arm = PlanarArm(PLANAR_2R, gravity=np.array([0.0, 0.0, -2 * G]))
    q = np.zeros((1, 2))
    expected = two_link_torques(q, q, q, gravity_along_minus_y=2 * G)
    np.testing.assert_allclose(arm.inverse_dynamics(q, q, q), expected, atol=1e-9)
    np.testing.assert_allclose(arm.gravity, [0, 0, -2 * G])


@pytest.mark.parametrize(
    "urdf", [PLANAR_2R, HUMAN_ARM, ERD_ROBOTS / "double_pendulum_description/urdf/double_pendulum_continuous.urdf"]
)
def test_batched_dynamics_and_kinematics_equal_pinocchio_row_by_row(urdf):
    arm = PlanarArm(urdf)
    q, qd, qdd = random_states(np.random.default_rng(3), 64, arm.n)
    tau = arm.inverse_dynamics(q.reshape(8, 8, arm.n), qd.reshape(8, 8, arm.n), qdd.reshape(8, 8, arm.n))
    points = arm.chain_points(q)
    model, data = arm.model, arm.model.createData()
    for row in range(len(q)):
        config = arm.configuration(q[row])
        expected_tau = pin.rnea(model, data, config, qd[row], qdd[row])
        np.testing.assert_allclose(tau.reshape(-1, arm.n)[row], expected_tau, rtol=0, atol=1e-10)
        pin.forwardKinematics(model, data, config)
        pin.updateFramePlacements(model, data)
        world = [data.oMi[j].translation for j in range(1, arm.n + 1)]
        world.append(data.oMi[arm.n].act(arm.tip_in_last_joint_m))
        np.testing.assert_allclose(points[row], arm.plane.to_plane(np.array(world)), atol=1e-10)
        if not arm.tip_from_geometry:  # the tip is the tip frame's origin
            np.testing.assert_allclose(world[-1], data.oMf[arm.tip_frame_id].translation, atol=1e-12)


def test_a_batch_gets_one_rnea_thread_per_ten_thousand_samples_and_the_same_torques():
    arm = PlanarArm(PLANAR_2R, num_threads=2)
    assert [arm.rnea_threads(rows) for rows in (1, 9_999, 10_000, 19_999, 20_000, 10**6)] == [1, 1, 1, 1, 2, 2]
    assert PlanarArm(PLANAR_2R, num_threads=1).rnea_threads(10**6) == 1
    rng = np.random.default_rng(5)
    q, qd, qdd = (rng.normal(size=(25_000, 2)) for _ in range(3))
    single = np.vstack([arm.inverse_dynamics(q[i:i + 5_000], qd[i:i + 5_000], qdd[i:i + 5_000])
                        for i in range(0, 25_000, 5_000)])
    np.testing.assert_array_equal(arm.inverse_dynamics(q, qd, qdd), single)  # two threads, the same bits


def test_plane_frame_of_the_2r():
    arm = PlanarArm(PLANAR_2R)
    # At q = 0 the arm points along +x, which is world X; up in the plane is world up.
    np.testing.assert_allclose(arm.plane.x_axis, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(arm.plane.y_axis, [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(np.cross(arm.plane.x_axis, arm.plane.y_axis), arm.plane.normal, atol=1e-12)
    np.testing.assert_allclose(arm.tip_position(np.array([np.pi / 2, 0])), [0, 2 * LENGTH_M], atol=1e-12)
    np.testing.assert_allclose(arm.torque_limits_Nm, [45, 20])
    assert arm.tip_name == "tip"
    assert arm.reach_m == pytest.approx((0.0, 2 * LENGTH_M))


@pytest.mark.parametrize("elbow", [1, -1])
def test_two_link_ik_round_trip_on_both_branches(arm2, elbow):
    rng = np.random.default_rng(4)
    radius = rng.uniform(0.02, 0.6096, 200)
    angle = rng.uniform(-np.pi, np.pi, 200)
    points = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
    for point in points:
        q = arm2.ik_two_link(point, elbow)
        np.testing.assert_allclose(arm2.tip_position(q), point, atol=1e-9)
        bend = q[1]
        assert bend * elbow >= -1e-12  # elbow +1: non-negative bend; −1: non-positive
        if elbow == -1 and abs(bend) > 1e-6:
            # "elbow up": the elbow lies counter-clockwise of the line from shoulder to tip.
            elbow_point = arm2.chain_points(q)[1]
            assert point[0] * elbow_point[1] - point[1] * elbow_point[0] > 0


def test_two_link_ik_at_full_reach_and_the_paper_directions(arm2):
    np.testing.assert_allclose(arm2.ik_two_link([0, -0.6096], 1), [-np.pi / 2, 0], atol=1e-7)
    np.testing.assert_allclose(arm2.ik_two_link([0.6096, 0], -1), [0, 0], atol=1e-7)


def test_unreachable_points_are_refused_with_the_reach(arm2, arm3):
    with pytest.raises(UnreachableError, match=r"0\.76 m from the first joint.*at most 0\.6096 m"):
        arm2.ik_two_link([0.0, -0.76], 1)
    with pytest.raises(UnreachableError, match="at most 0.76 m"):
        arm3.ik_posture([0.5, 0.6], np.zeros(1))


def human_arm_points(rng, count):
    radius = rng.uniform(0.0, 0.76, count)
    angle = rng.uniform(-np.pi, np.pi, count)
    return np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)


def test_human_arm_posture_map_reaches_the_point_for_every_z(arm3):
    z = np.linspace(-np.pi, np.pi, 721)[:, None]
    points = np.vstack([human_arm_points(np.random.default_rng(5), 60), [[0, -0.76], [0.76, 0], [0, 0]]])
    for point in points:
        q = arm3.ik_posture(point, z)
        assert q.shape == (721, 3)
        np.testing.assert_allclose(arm3.tip_position(q), np.broadcast_to(point, (721, 2)), atol=1e-6)


def test_human_arm_at_the_papers_points_is_stretched(arm3):
    z = np.linspace(-np.pi, np.pi, 9)[:, None]
    start = arm3.ik_posture([0, -0.76], z)
    goal = arm3.ik_posture([0.76, 0], z)
    np.testing.assert_allclose(start, np.broadcast_to([-np.pi / 2, 0, 0], start.shape), atol=1e-6)
    np.testing.assert_allclose(goal, np.broadcast_to([0, 0, 0], goal.shape), atol=1e-6)


def test_human_arm_posture_map_covers_every_goal_pose(arm3):
    """Every pose putting the tip on a point is the image of some z (up to the z grid)."""
    rng = np.random.default_rng(6)
    z = np.linspace(-np.pi, np.pi, 20001)[:, None]
    for q_true in rng.uniform(-np.pi, np.pi, (40, 3)):
        point = arm3.tip_position(q_true)
        poses = arm3.ik_posture(point, z)
        gap = np.abs((poses - q_true + np.pi) % (2 * np.pi) - np.pi).max(axis=1)
        assert gap.min() < 2e-3, (q_true, gap.min())


def test_human_arm_z_zero_points_the_hand_along_the_line_to_the_point(arm3):
    point = np.array([0.3, 0.2])
    q = arm3.ik_posture(point, np.zeros(1))
    hand_angle = np.sum(q)
    assert hand_angle == pytest.approx(np.arctan2(point[1], point[0]), abs=1e-9)
    assert q[1] >= 0


@pytest.mark.parametrize(
    "relative",
    [
        "double_pendulum_description/urdf/double_pendulum.urdf",
        "double_pendulum_description/urdf/double_pendulum_simple.urdf",
        "asr_twodof_description/urdf/TwoDofs.urdf",
    ],
)
def test_planar_robots_from_example_robot_data_are_accepted(relative):
    arm = PlanarArm(ERD_ROBOTS / relative)
    assert arm.n == 2
    q, qd, qdd = random_states(np.random.default_rng(7), 10, 2)
    assert np.isfinite(arm.inverse_dynamics(q, qd, qdd)).all()


def test_double_pendulum_limits_are_not_given():
    arm = PlanarArm(ERD_ROBOTS / "double_pendulum_description/urdf/double_pendulum.urdf")
    assert np.isnan(arm.torque_limits_Nm).all()
    assert not arm.position_limits_given.any()
    # Its axis is world X, so the plane is vertical with y = world up.
    np.testing.assert_allclose(arm.plane.y_axis, [0, 0, 1], atol=1e-12)


def test_ur5_is_refused_naming_the_first_non_parallel_joint():
    with pytest.raises(RobotModelError, match="'shoulder_lift_joint' is not parallel"):
        PlanarArm(ERD_ROBOTS / "ur_description/urdf/ur5_robot.urdf")


def test_missing_file_and_broken_xml_are_clear_errors(tmp_path):
    with pytest.raises(RobotModelError, match="no such file"):
        PlanarArm(tmp_path / "absent.urdf")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(RobotModelError, match="not valid XML"):
        PlanarArm(broken)


def test_prismatic_and_branching_robots_are_refused(tmp_path):
    prismatic = PLANAR_2R.read_text().replace('name="elbow" type="revolute"', 'name="elbow" type="prismatic"')
    path = tmp_path / "prismatic.urdf"
    path.write_text(prismatic)
    with pytest.raises(RobotModelError, match="joint 'elbow' is of type"):
        PlanarArm(path)
    branch = PLANAR_2R.read_text().replace(
        '<parent link="link1"/>\n    <child link="link2"/>', '<parent link="base_link"/>\n    <child link="link2"/>'
    )
    path = tmp_path / "branch.urdf"
    path.write_text(branch)
    both_branch = "not a serial chain: joints '(elbow|shoulder)' and '(elbow|shoulder)' both branch off the base"
    with pytest.raises(RobotModelError, match=both_branch):
        PlanarArm(path)


def test_unknown_tip_frame_is_refused():
    with pytest.raises(RobotModelError, match="no frame 'hand'"):
        PlanarArm(PLANAR_2R, tip="hand")


# ------------------------------------------------------------------ URDF physics validation
MASS1 = "link[@name='link1']/inertial/mass"
MASS2 = "link[@name='link2']/inertial/mass"
INERTIA1 = "link[@name='link1']/inertial/inertia"
INERTIA2 = "link[@name='link2']/inertial/inertia"
SHOULDER, ELBOW = "joint[@name='shoulder']", "joint[@name='elbow']"


@pytest.mark.parametrize(
    "changes, message",
    [
        ([(MASS1, "value", "-0.175")], "link 'link1': the mass -0.175 kg is negative"),
        ([(MASS1, "value", "nan")], "link 'link1', mass: value=\"nan\" must be a finite number"),
        ([(MASS1, "value", "abc")], 'value="abc" must be a finite number'),
        ([(MASS2, "value", "inf")], 'value="inf" must be a finite number'),
        ([(INERTIA1, "iyy", "-0.001354836")], "negative principal moment"),
        ([(INERTIA1, "ixx", "0.01")], "triangle inequality"),
        ([(INERTIA2, "ixy", "nan")], "must be a finite number"),
        ([(f"{SHOULDER}/limit", "lower", "1"), (f"{SHOULDER}/limit", "upper", "-1")],
         "joint 'shoulder': the lower position limit 1 rad is above the upper one -1 rad"),
        ([(f"{ELBOW}/limit", "effort", "-20")], "must not be negative"),
        ([(f"{ELBOW}/limit", "effort", "nan")], "must be a finite number"),
        ([(f"{SHOULDER}/axis", "xyz", "0 0 0")], "joint 'shoulder': the axis (0, 0, 0) has no direction"),
        ([(f"{ELBOW}/axis", "xyz", "0 nan 1")], "must be 3 finite numbers"),
        ([(f"{ELBOW}/origin", "xyz", "0 inf 0")], "joint 'elbow', origin: xyz=\"0 inf 0\" must be 3 finite"),
        ([("link[@name='link2']/inertial/origin", "rpy", "0 0")], "must be 3 finite numbers"),
    ],
)
def test_unphysical_urdf_values_are_refused_naming_the_element(tmp_path, changes, message):
    with pytest.raises(RobotModelError) as refused:
        PlanarArm(broken_2r(tmp_path, *changes))
    assert message in str(refused.value) and "\n" not in str(refused.value)


@pytest.mark.parametrize(
    "changes, note",
    [
        ([(MASS1, "value", "0")], "link(s) link1 have no mass"),
        ([("link[@name='link2']/inertial", None, None)], "link(s) link2 have no mass"),
        ([(f"{ELBOW}/limit", "lower", "0"), (f"{ELBOW}/limit", "upper", "0")],
         "joint(s) elbow have no position limits"),
        ([(f"{ELBOW}/axis", "xyz", "0 0 2")], "is not a unit vector; it is used normalised"),
        ([(f"{ELBOW}/origin", "xyz", "0 0 0.1")], "joints 'shoulder' and 'elbow' lie on one axis"),
    ],
)
def test_what_the_urdf_leaves_out_is_noted(tmp_path, changes, note):
    arm = PlanarArm(broken_2r(tmp_path, *changes))
    assert any(note in n for n in arm.notes), arm.notes
    assert PlanarArm(PLANAR_2R).notes == []


@pytest.mark.parametrize(
    "changes",
    [
        [(ELBOW, "name", "shoulder")],  # a duplicate joint name
        [("*", None, None)],  # no links
        [(SHOULDER, None, None)],  # base_link and link1 are both roots
        [(f"{SHOULDER}/origin", "xyz", "nan 0 0"), (MASS1, "value", "1")],
    ],
)
def test_urdf_parser_errors_are_one_sentence_with_nothing_on_the_terminal(tmp_path, capfd, changes):
    path = broken_2r(tmp_path, *changes)
    with pytest.raises(RobotModelError) as refused:
        PlanarArm(path)
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == ""
    assert "\n" not in str(refused.value) and str(path) in str(refused.value)


@settings(max_examples=60, derandomize=True, deadline=None)
@given(
    mass=st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.sampled_from(["abc", "", "1 2"])),
    moments=st.lists(st.floats(min_value=-1e-2, max_value=1e-2), min_size=6, max_size=6),
)
def test_any_mass_and_inertia_are_refused_or_give_a_physical_body(tmp_path_factory, mass, moments):
    """A generated link either refuses the URDF in one sentence or reaches Pinocchio as a physical body."""
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    changes = [(MASS2, "value", mass)] + [(INERTIA2, k, repr(v)) for k, v in zip(keys, moments, strict=True)]
    path = broken_2r(tmp_path_factory.mktemp("urdf"), *changes)
    try:
        arm = PlanarArm(path)
    except RobotModelError as refused:
        assert "\n" not in str(refused) and "link 'link2'" in str(refused)
        return
    body = arm.model.inertias[2]
    assert np.isfinite(body.mass) and body.mass >= 0
    principal = np.linalg.eigvalsh(np.array(body.inertia))  # Pinocchio keeps it about the centre of mass
    scale = max(np.abs(principal).max(), 1e-300)
    assert principal[0] >= -1e-6 * scale
    assert principal[0] + principal[1] >= principal[2] - 1e-6 * scale


def test_robots_of_example_robot_data_by_name():
    from abc_traj.model.robot import RobotModelError, example_robot_data_planar_arms

    arms = example_robot_data_planar_arms()
    assert {"double_pendulum", "double_pendulum_simple"} <= set(arms)
    arm = PlanarArm("erd:double_pendulum_simple")
    assert arm.urdf_path == arms["double_pendulum_simple"] and arm.n == 2
    with pytest.raises(RobotModelError, match="no robot named 'nothing'.*erd:double_pendulum"):
        PlanarArm("erd:nothing")


def test_a_tip_on_the_last_axis_moves_to_the_far_end_of_the_last_links_mesh():
    import trimesh

    arm = PlanarArm("erd:double_pendulum")  # its last frame lies on joint 2's axis
    assert arm.tip_from_geometry
    # The reach measured from the mesh itself: link 2's collision mesh in its own frame, each
    # vertex's distance from joint 2's axis (the URDF's axis, in that frame).
    mesh = trimesh.load(ERD_ROBOTS / "double_pendulum_description/meshes/link2.stl", force="mesh")
    axis = _joint_axis(arm.urdf_path, "joint2")  # the mesh's origin in link 2 is the identity
    vertices = np.asarray(mesh.vertices)
    off_axis = np.linalg.norm(vertices - np.outer(vertices @ axis, axis), axis=1)
    assert arm.link_lengths_m[-1] == pytest.approx(off_axis.max(), rel=1e-9)
    assert arm.link_lengths_m[-1] > 0.1
    assert arm.reach_m[1] == pytest.approx(arm.link_lengths_m.sum())
    q = np.array([0.4, -1.1])  # the tip moves with link 2 as a point fixed in it
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, arm.configuration(q))
    np.testing.assert_allclose(arm.tip_position(q), arm.plane.to_plane(data.oMi[2].act(arm.tip_in_last_joint_m)),
                               atol=1e-10)
    # A frame asked for by name is taken as it is.
    assert not PlanarArm("erd:double_pendulum", tip="link2").tip_from_geometry


def test_the_double_pendulum_by_name_plans_with_its_tip_at_the_meshs_far_end(tmp_path):
    import json

    import trimesh

    from abc_traj.cli import main

    mesh = trimesh.load(ERD_ROBOTS / "double_pendulum_description/meshes/link2.stl", force="mesh")
    axis = _joint_axis(PlanarArm("erd:double_pendulum").urdf_path, "joint2")
    vertices = np.asarray(mesh.vertices)
    reach = np.linalg.norm(vertices - np.outer(vertices @ axis, axis), axis=1).max()
    out = tmp_path / "out"
    assert main(["erd:double_pendulum", "--start", "0.1", "0.2", "--goal", "-0.2", "0.1", "--evals", "300",
                 "--no-replay", "--quiet", "--out", str(out)]) == 0
    document = json.loads((out / "result.json").read_text())
    arm = PlanarArm(document["robot"]["urdf"])
    elbow = arm.chain_points(np.array(document["samples"]["q"]))[:, 1]  # joint 2's axis in the plane
    tip = np.array(document["samples"]["tip"])
    np.testing.assert_allclose(np.linalg.norm(tip - elbow, axis=1), reach, rtol=1e-9)


def _joint_axis(urdf_path, name):
    import xml.etree.ElementTree as ET

    axis = ET.parse(urdf_path).getroot().find(f"joint[@name='{name}']/axis")
    values = np.array([float(v) for v in axis.get("xyz").split()])
    return values / np.linalg.norm(values)


@pytest.mark.parametrize("kind", ["fifo", "folder"])
def test_a_mesh_that_is_not_a_regular_file_is_refused_before_anything_reads_it(tmp_path, kind):
    import os

    mesh = tmp_path / "link.stl"
    os.mkfifo(mesh) if kind == "fifo" else mesh.mkdir()  # a FIFO would block its reader forever
    text = PLANAR_2R.read_text().replace('<geometry><cylinder radius="0.0125" length="0.3048"/></geometry>',
                                         '<geometry><mesh filename="link.stl"/></geometry>', 1)
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(text)
    with pytest.raises(RobotModelError, match=r"the mesh 'link.stl' is not a regular file"):
        PlanarArm(urdf)

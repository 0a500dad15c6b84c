"""The URDF's collision geometry: link radii, coal's exact clearance against closed forms and the
optimiser's capsules, and the shipped scenes checked by coal end to end."""

import numpy as np
import pytest
from conftest import HUMAN_ARM, PLANAR_2R, SCENES, broken_2r

from abc_traj.model.robot import PlanarArm
from abc_traj.motion.collision import exact_clearance, urdf_link_radii_m
from abc_traj.motion.obstacles import Capsule, Circle, ConvexPolygon, Obstacle, Rectangle, clearance
from abc_traj.planning.problem import PlanningProblem

ROD_RADIUS_M = 0.0125  # the shipped arms' links are cylinders of this radius from joint to joint


# ---------------------------------------------------------------------------- link radii
def test_the_shipped_arms_links_are_as_thick_as_their_cylinders(arm2, arm3):
    np.testing.assert_allclose(urdf_link_radii_m(arm2), [ROD_RADIUS_M] * 2, atol=1e-15)
    np.testing.assert_allclose(urdf_link_radii_m(arm3), [ROD_RADIUS_M] * 3, atol=1e-15)


def test_a_box_along_its_link_gives_half_its_width_and_a_longer_one_its_far_corner(tmp_path):
    # link 1 becomes a 0.3048 × 0.04 box along its link; link 2 a box 0.1 m longer than its link
    import xml.etree.ElementTree as ET

    tree = ET.parse(PLANAR_2R)
    for link, length in (("link1", 0.3048), ("link2", 0.4048)):
        shape = tree.getroot().find(f"link[@name='{link}']/collision/geometry/cylinder")
        shape.tag, shape.attrib = "box", {"size": f"0.04 0.04 {length}"}
    box = tmp_path / "boxes.urdf"
    tree.write(box)
    radii = urdf_link_radii_m(PlanarArm(box))
    assert radii[0] == pytest.approx(0.02, abs=1e-12)
    assert radii[1] == pytest.approx(np.hypot(0.05, 0.02), abs=1e-12)


def test_geometry_on_a_link_fixed_to_the_last_counts_for_its_radius(tmp_path):
    # a 0.02 m sphere on the fixed tip link, 0.05 m to the side of link 2's end
    import xml.etree.ElementTree as ET

    tree = ET.parse(PLANAR_2R)
    tip = tree.getroot().find("link[@name='tip']")
    ET.SubElement(ET.SubElement(tip, "collision"), "origin", xyz="0 0.05 0")
    ET.SubElement(ET.SubElement(tip.find("collision"), "geometry"), "sphere", radius="0.02")
    gripper = tmp_path / "gripper.urdf"
    tree.write(gripper)
    # the joints turn about the links' z axes, so the sphere's centre lies in the plane, 0.05 m off
    np.testing.assert_allclose(urdf_link_radii_m(PlanarArm(gripper)), [ROD_RADIUS_M, 0.05 + 0.02], atol=1e-12)


def test_a_link_without_collision_geometry_stays_a_line(tmp_path):
    bare = broken_2r(tmp_path, ("link[@name='link2']/collision", None, None))
    arm = PlanarArm(bare)
    np.testing.assert_allclose(urdf_link_radii_m(arm), [ROD_RADIUS_M, 0.0], atol=1e-15)


def test_capsule_links_move_every_gap_by_their_radius(arm2):
    circle = Circle((0.3, -0.3), 0.05)
    thick = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), obstacles=[circle])
    lines = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), obstacles=[circle], link_radius="none")
    x = np.array([-1.0, 0.5, 0.0, 0.0, 0.6, 0.6])
    np.testing.assert_allclose(thick.evaluate_batch(x).gaps_m, lines.evaluate_batch(x).gaps_m - ROD_RADIUS_M,
                               atol=1e-15)
    assert thick.decode(x).min_clearance_m == pytest.approx(lines.decode(x).min_clearance_m - ROD_RADIUS_M)
    with pytest.raises(ValueError, match="link_radius must be one of urdf, none"):
        PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), link_radius="thin")


# ------------------------------------------------------------------------- exact check
def test_coal_gives_the_closed_form_distances_of_the_straight_arm(arm2):
    # q = 0: the arm lies along +x, its links are cylinders of radius 0.0125 from x = 0 to 0.6096
    above = Circle((0.3, 0.2), 0.05)  # over link 1: 0.2 − 0.05 − 0.0125
    beyond = Rectangle((0.7, 0.0), 0.1, 0.1)  # past the flat end of link 2: 0.65 − 0.6096
    found = exact_clearance(arm2, [above], np.zeros((1, 2)), np.array([0.25]))
    assert found.clearance_m == pytest.approx(0.1375, abs=1e-9)
    assert (found.link, found.obstacle, found.obstacle_shape, found.time_s) == ("link1", 0, "circle", 0.25)
    found = exact_clearance(arm2, [above, beyond], np.zeros((1, 2)), np.zeros(1))
    assert found.clearance_m == pytest.approx(0.0404, abs=1e-9)
    assert (found.link, found.obstacle, found.obstacle_shape) == ("link2", 1, "rectangle")
    # the capsule around link 2 reaches 0.0125 further than its cylinder's flat end
    capsule = clearance(arm2.chain_points(np.zeros((1, 1, 2))), [beyond], urdf_link_radii_m(arm2))[0]
    assert capsule == pytest.approx(0.0404 - ROD_RADIUS_M, abs=1e-12)


def test_coal_finds_the_sample_and_the_depth_of_a_collision(arm2):
    # the elbow turned by π/2 at the second sample: link 2 points up through a circle at (0.3048, 0.2)
    q = np.array([[0.0, 0.0], [0.0, np.pi / 2], [0.0, 0.0]])
    found = exact_clearance(arm2, [Circle((0.3048, 0.2), 0.05)], q, np.array([0.0, 1.0, 2.0]))
    assert found.time_s == 1.0 and found.link == "link2"
    assert found.clearance_m < 0  # coal's penetration depth is a separating distance: its sign is what counts


def test_no_obstacles_or_no_collision_geometry_leave_nothing_to_check(tmp_path, arm2):
    assert exact_clearance(arm2, [], np.zeros((1, 2)), np.zeros(1)) is None
    bare = PlanarArm(broken_2r(tmp_path, ("link/collision", None, None)))
    assert exact_clearance(bare, [Circle((0.3, 0.2), 0.05)], np.zeros((1, 2)), np.zeros(1)) is None
    class NoCoalForm(Circle):  # a user's shape that keeps the interface's default: no coal form
        coal_geometry = Obstacle.coal_geometry

    unknown = NoCoalForm((0.3, -0.3), 0.05)
    assert exact_clearance(arm2, [Circle((0.3, 0.2), 0.05), unknown], np.zeros((1, 2)), np.zeros(1)) is None


def test_coal_measures_the_thinnest_polygon_as_the_planner_does(arm2):
    """coal gets a polygon's prism with its faces (its own hull of a thin prism crashes the process);
    the thinnest polygon taken, 1.5 µm thick, is measured as the planner's own gap measures it."""
    sliver = ConvexPolygon(((0.3, 0.2), (0.5, 0.2), (0.4, 0.2 + 1.5e-6)))
    for q in ([0.0, 0.0], [0.6, -0.4], [1.2, -1.9]):  # apart, and through it
        q = np.array([q])
        exact = exact_clearance(arm2, [sliver], q, np.zeros(1)).clearance_m
        capsules = clearance(arm2.chain_points(q)[:, None], [sliver], urdf_link_radii_m(arm2))[0]
        if capsules > 0:
            assert capsules - 1e-9 <= exact <= capsules + ROD_RADIUS_M + 1e-9
        else:
            assert exact <= ROD_RADIUS_M + 1e-9


@pytest.mark.parametrize("urdf", [PLANAR_2R, HUMAN_ARM], ids=["2R", "3R"])
def test_coal_is_never_nearer_than_the_capsules_and_at_most_a_radius_farther(urdf):
    arm = PlanarArm(urdf)
    obstacles = [Circle((0.35, -0.35), 0.06), Rectangle((-0.3, 0.3), 0.2, 0.08, 30.0),
                 ConvexPolygon(((0.3, 0.2), (0.5, 0.25), (0.35, 0.4))), Capsule((-0.5, -0.2), (-0.2, -0.5), 0.04)]
    q = np.random.default_rng(5).uniform(-np.pi, np.pi, (60, arm.n))
    radii = urdf_link_radii_m(arm)
    capsules = clearance(arm.chain_points(q)[:, None], obstacles, radii)
    exact = np.array([exact_clearance(arm, obstacles, q[i : i + 1], np.zeros(1)).clearance_m for i in range(len(q))])
    apart = capsules > 0
    assert apart.sum() > 20 and (~apart).sum() > 5  # both cases were drawn
    assert np.all(exact[apart] >= capsules[apart] - 1e-9)
    assert np.all(exact[apart] <= capsules[apart] + ROD_RADIUS_M + 1e-9)
    assert np.all(exact[~apart] <= ROD_RADIUS_M + 1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("scene", [s for s in SCENES if "[[obstacles]]" in s.read_text()],
                         ids=lambda s: s.stem)
def test_coal_confirms_the_clearance_of_every_shipped_scene(planned_scene, scene):
    from abc_traj.motion.obstacles import obstacles_from

    document = planned_scene(scene)
    fitness, scenario = document["fitness"], document["scenario"]
    assert fitness["feasible"], fitness["infeasibility"]
    exact = fitness["exact_clearance"]
    assert exact["checker"] == "coal"
    # the capsules of the URDF's radii hold the collision geometry at every dense sample
    arm = PlanarArm(document["robot"]["urdf"])
    chain = arm.chain_points(np.array(document["samples"]["q"]))[None]
    capsules = float(clearance(chain, obstacles_from(scenario["obstacles"]), urdf_link_radii_m(arm))[0])
    assert exact["clearance_m"] >= capsules - 1e-9
    assert scenario["link_radius"] == "urdf"  # planned with those capsules: clear of the real arm too
    assert fitness["min_clearance"] == pytest.approx(capsules, abs=1e-12)
    assert exact["clearance_m"] > 0


def test_a_plan_whose_real_links_enter_an_obstacle_is_not_feasible(arm2):
    # Line links keep the margin of 10 mm from the obstacle, but the rods are 12.5 mm thick: the
    # best plan rides the margin, so coal finds the real link2 inside the circle.
    from abc_traj.cli.report import format_report
    from abc_traj.planning.hybrid import HybridSettings
    from abc_traj.planning.planner import plan, result_dict

    problem = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), obstacles=[Circle((0.3, -0.3), 0.05)],
                              link_radius="none")
    # The search of the box alone reaches the margin in this budget (not the launch face's).
    result = plan(problem, max_evals=3000, seed=0, settings=HybridSettings(face_share=0.0))
    assert result.solution.feasible  # the lines pass the dense check
    exact = result.exact_clearance
    assert -ROD_RADIUS_M < exact.clearance_m < 0 and exact.link == "link2"
    assert not result.feasible
    (broken,) = result.infeasibility
    assert broken["constraint"] == "obstacle" and "link2's collision geometry (coal)" in broken["where"]
    assert broken["amount"] == pytest.approx(-exact.clearance_m) and broken["time_s"] == exact.time_s
    fitness = result_dict(result)["fitness"]
    assert fitness["feasible"] is False and fitness["infeasibility"] == [broken]
    report = format_report(result)
    assert "feasible       NO" in report and "line links leave out the links' thickness" in report


def test_a_flat_mesh_along_a_link_is_a_line_link_and_the_plan_is_drawn(tmp_path):
    from abc_traj.cli.main import main as plan_main

    # one triangle in the link's own plane, 1e-9 m wide: its radius about the link is rounding
    (tmp_path / "flat.stl").write_text("solid flat\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 0.3 0 0\n"
                                       "  vertex 0 0.000000001 0\n endloop\nendfacet\nendsolid flat\n")
    cylinder = '<geometry><cylinder radius="0.0125" length="0.3048"/></geometry>'
    urdf = tmp_path / "flat.urdf"
    urdf.write_text(PLANAR_2R.read_text().replace(cylinder, '<geometry><mesh filename="flat.stl"/></geometry>'))
    np.testing.assert_array_equal(urdf_link_radii_m(PlanarArm(urdf)), [0.0, 0.0])
    code = plan_main([str(urdf), "--obstacle", "0.3", "-0.3", "0.05", "--evals", "300", "--no-replay",
                      "--quiet", "--out", str(tmp_path / "out")])
    assert code in (0, 3) and (tmp_path / "out" / "motion.png").is_file()

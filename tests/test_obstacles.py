"""Obstacle shapes: link gaps against coal and a brute-force check, penetration and clearance,
the JSON form, drawings, and the swept bound between samples for every shape."""

import json
import re

import numpy as np
import pytest

from abc_traj.motion.obstacles import SHAPES as REGISTERED_SHAPES
from abc_traj.motion.obstacles import (
    Capsule,
    Circle,
    ConvexPolygon,
    Rectangle,
    ShapeOption,
    clearance,
    link_gaps,
    obstacle_from_dict,
    obstacles_from,
    penetration_depth,
    segment_distances,
)
from abc_traj.planning.problem import PlanningProblem

SHAPES = {
    "circle": Circle((0.1, 0.0), 0.15),
    "rectangle": Rectangle((0.1, -0.2), 0.3, 0.1, 37.0),
    "polygon": ConvexPolygon(((0.0, 0.0), (0.4, -0.1), (0.5, 0.3), (0.1, 0.4), (-0.1, 0.2))),
    "capsule": Capsule((-0.2, 0.1), (0.3, 0.25), 0.06),
}


def random_links(rng, count, radius_m=0.0):
    """(count, 2, 2) single-link chains in [-0.8, 0.8]² and their radii."""
    return rng.uniform(-0.8, 0.8, (count, 2, 2)), rng.uniform(0.0, radius_m, count)


# --------------------------------------------------------------------------- distances
def test_segment_distances_match_a_dense_brute_force_check():
    rng = np.random.default_rng(0)
    chain = rng.uniform(-1, 1, (30, 4, 2))  # 30 chains of 3 segments
    centers = rng.uniform(-1.5, 1.5, (5, 2))
    distances = segment_distances(chain, centers)
    assert distances.shape == (30, 3, 5)
    s = np.linspace(0, 1, 20001)[:, None]
    for c in range(30):
        for seg in range(3):
            a, b = chain[c, seg], chain[c, seg + 1]
            points = a + s * (b - a)
            brute = np.linalg.norm(points[:, None, :] - centers[None], axis=-1).min(axis=0)
            np.testing.assert_allclose(distances[c, seg], brute, atol=1e-4)
            assert np.all(distances[c, seg] <= brute + 1e-12)


def test_degenerate_segment_is_a_point():
    chain = np.array([[[1.0, 1.0], [1.0, 1.0]]])
    assert segment_distances(chain, np.array([[4.0, 5.0]]))[0, 0, 0] == pytest.approx(5.0)
    for shape in SHAPES.values():  # a zero-length link is a point: its gap is the point's
        point = np.array([[0.7, 0.7], [0.7, 0.7]])
        nudged = np.array([[0.7, 0.7], [0.7, 0.7 + 1e-12]])
        assert shape.link_gaps(point)[0] == pytest.approx(shape.link_gaps(nudged)[0], abs=1e-9)


def _coal(obstacle):
    """coal's shape and pose of an obstacle (a prism 1 m deep)."""
    import coal

    shape, pose = obstacle.coal_geometry(1.0)
    return shape, coal.Transform3s(pose[:3, :3], pose[:3, 3])


@pytest.mark.parametrize("name", SHAPES)
def test_gaps_agree_with_coal_where_apart_and_on_contact(name):
    import coal  # ships with the Pinocchio wheel, so wherever the project runs
    obstacle = SHAPES[name]
    shape, pose = _coal(obstacle)
    request = coal.DistanceRequest()
    request.gjk_tolerance = 1e-13
    request.enable_signed_distance = True
    chains, radii = random_links(np.random.default_rng(1), 400, radius_m=0.03)
    ours = obstacle.link_gaps(chains, radii[:, None])[:, 0]
    apart = inside = 0
    for chain, radius, gap in zip(chains, radii, ours, strict=False):
        link, link_pose = _coal(Capsule(tuple(chain[0]), tuple(chain[1]), radius))
        theirs = coal.distance(shape, pose, link, link_pose, request, coal.DistanceResult())
        if gap > 1e-6:
            assert theirs == pytest.approx(gap, abs=1e-9)
            apart += 1
        else:  # coal's penetration is a separating translation, not our deepest point: the sign
            assert theirs <= 1e-9
            inside += 1
    assert apart > 150 and inside > 40  # both cases were exercised


def _brute_signed_gap(obstacle, chain, points_per_link=401):
    """Smallest signed distance over points along the link: distance to a fine outline, negative
    where the point is inside (``contains``)."""
    boundary = obstacle.outline(arc_points=180)  # arcs within 2.3e-5 m
    ends = np.roll(boundary, -1, axis=0)
    s = np.linspace(0.0, 1.0, points_per_link)[:, None]
    points = chain[0] + s * (chain[1] - chain[0])
    along = ends - boundary
    to_point = points[:, None] - boundary
    fraction = np.clip(np.sum(to_point * along, -1) / np.sum(along**2, -1), 0, 1)
    distance = np.linalg.norm(to_point - fraction[..., None] * along, axis=-1).min(axis=1)
    return np.where(obstacle.contains(points), -distance, distance).min()


@pytest.mark.parametrize("name", SHAPES)
def test_gaps_inside_are_the_deepest_point_of_the_link(name):
    obstacle = SHAPES[name]
    chains, _ = random_links(np.random.default_rng(2), 300)
    ours = obstacle.link_gaps(chains)[:, 0]
    checked = 0
    for chain, gap in zip(chains, ours, strict=False):
        if gap < 0 or checked < 10:
            brute = _brute_signed_gap(obstacle, chain)
            assert gap == pytest.approx(brute, abs=3e-3)  # the link is sampled every ≤ 5.7 mm
            assert gap <= brute + 3e-5  # the exact minimum is never above a sampled one
            checked += 1
    assert (ours < 0).sum() >= 30


def test_links_as_capsules_and_inflation_subtract_their_radii():
    chains, radii = random_links(np.random.default_rng(3), 50)
    radii = np.full(50, 0.02)
    for obstacle in SHAPES.values():
        bare = obstacle.link_gaps(chains)
        np.testing.assert_allclose(obstacle.link_gaps(chains, radii[:, None]), bare - 0.02, atol=1e-15)
        np.testing.assert_allclose(obstacle.inflated_gaps(chains, 0.01), bare - 0.01, atol=1e-15)


def test_rectangle_is_the_polygon_of_its_corners_in_either_order():
    rectangle = SHAPES["rectangle"]
    counter_clockwise = ConvexPolygon(rectangle.vertices)
    clockwise = ConvexPolygon(rectangle.vertices[::-1])
    chains, _ = random_links(np.random.default_rng(4), 200)
    np.testing.assert_array_equal(rectangle.link_gaps(chains), counter_clockwise.link_gaps(chains))
    np.testing.assert_array_equal(clockwise.link_gaps(chains), counter_clockwise.link_gaps(chains))
    # a rectangle turned by 90° is the same rectangle with its sides swapped
    turned = Rectangle(rectangle.center, rectangle.height, rectangle.width, rectangle.angle_deg + 90)
    np.testing.assert_allclose(turned.link_gaps(chains), rectangle.link_gaps(chains), atol=1e-12)


def test_closed_forms_for_a_horizontal_link():
    chain = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert Rectangle((0.5, 0.3), 0.2, 0.2).link_gaps(chain)[0] == pytest.approx(0.2)
    assert Rectangle((0.5, 0.05), 0.2, 0.2).link_gaps(chain)[0] == pytest.approx(-0.05)  # deepest point
    assert Rectangle((1.2, 0.0), 0.2, 0.2, 45).link_gaps(chain)[0] == pytest.approx(0.2 - 0.1 * np.sqrt(2))
    assert Capsule((0.2, 0.5), (0.8, 0.5), 0.1).link_gaps(chain)[0] == pytest.approx(0.4)
    assert Capsule((0.5, -1), (0.5, 1), 0.1).link_gaps(chain)[0] == pytest.approx(-0.1)  # crossing
    triangle = ConvexPolygon(((1.5, -1.0), (2.5, 0.0), (1.5, 1.0)))
    assert triangle.link_gaps(chain)[0] == pytest.approx(0.5)


def test_penetration_and_clearance_of_a_horizontal_link():
    # One link from (0, 0) to (1, 0), one sample; a circle of radius 0.2 centred 0.15 above it.
    chain = np.array([[[[0.0, 0.0], [1.0, 0.0]]]])
    circle = Circle((0.5, 0.15), 0.2)
    assert penetration_depth(chain, [circle])[0] == pytest.approx(0.05)
    assert penetration_depth(chain, [circle], margin_m=0.01)[0] == pytest.approx(0.06)
    assert clearance(chain, [circle])[0] == pytest.approx(-0.05)
    far = Circle((0.5, 1.0), 0.2)
    assert penetration_depth(chain, [far])[0] == 0.0
    assert clearance(chain, [far, circle])[0] == pytest.approx(-0.05)
    assert clearance(chain, [far])[0] == pytest.approx(0.8)
    np.testing.assert_allclose(penetration_depth(chain, [far, circle], per_obstacle=True), [[0.0, 0.05]])
    assert clearance(chain, [])[0] == np.inf
    assert penetration_depth(chain, [])[0] == 0.0
    shelf = Rectangle((0.5, -0.1), 2.0, 0.3)  # the link lies 0.05 m inside its top side
    assert penetration_depth(chain, [shelf, far], margin_m=0.01)[0] == pytest.approx(0.06)
    assert link_gaps(chain, [shelf, far, circle]).shape == (1, 1, 1, 3)


# -------------------------------------------------------------------------- checking
@pytest.mark.parametrize(
    "bad, message",
    [((0, 0, -0.1), "positive"), ((0, 0, 0), "positive"), ((np.nan, 0, 0.1), "finite"), ((0, 0), "three numbers")],
)
def test_bad_circles_raise(bad, message):
    with pytest.raises(ValueError, match=message):
        obstacles_from([bad])


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: ConvexPolygon(((0, 0), (1, 0))), "at least three"),
        (lambda: ConvexPolygon(((0, 0), (1, 0), (0.2, 0.2), (0, 1))), "convex"),  # a dent
        (lambda: ConvexPolygon(((0.3, -0.3), (0.5, -0.3), (0.4, -0.3 + 1e-9))), "at least 1e-06 m thick"),  # a sliver
        (lambda: ConvexPolygon(((0, 0), (1, 0), (1, 1e-7), (0, 1e-7))), "at least 1e-06 m thick"),  # a needle
        (lambda: ConvexPolygon(((0, 0), (1e-7, 0), (0, 1e-7))), "at least 1e-06 m thick"),  # a speck
        (lambda: ConvexPolygon(((0, 0), (1, 0), (2, 0))), "at least 1e-06 m thick"),  # three in line
        (lambda: ConvexPolygon(((0, 0), (1, 0), (0, 1e4))), "must lie in [-1000, 1000] m"),
        (lambda: Rectangle((0, 0), 1e-9, 1.0), "must lie in [1e-06, 1000] m"),
        (lambda: Circle((0, 0), 1e-300), "must lie in [1e-06, 1000] m"),
        (lambda: Circle((0, 1e300), 0.1), "must lie in [-1000, 1000] m"),
        (lambda: Capsule((0, 0), (1, 0), 5e-324), "must lie in [1e-06, 1000] m"),
        (lambda: ConvexPolygon(tuple((np.cos(a), np.sin(a)) for a in np.arange(5) * 4 * np.pi / 5)), "once"),
        (lambda: ConvexPolygon(((0, 0), (1, np.inf), (0, 1))), "finite"),
        (lambda: Rectangle((0, 0), 0.0, 1.0), "positive"),
        (lambda: Rectangle((0, 0), 1.0, 1.0, np.nan), "finite"),
        (lambda: Capsule((0, 0), (1, 0), -0.1), "positive"),
        (lambda: Capsule((0, 0), (1, np.nan), 0.1), "finite"),
    ],
)
def test_bad_shapes_raise(make, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        make()


@pytest.mark.parametrize(
    "given, robust",
    [
        (((0, 0), (1, 0), (2, 0), (1, 1)), ((0, 0), (2, 0), (1, 1))),  # a vertex on an edge
        (((0, 0), (1, 0), (1, 0), (0, 1)), ((0, 0), (1, 0), (0, 1))),  # a repeated vertex
        (((0, 0), (1, 0), (1 + 1e-8, 1e-8), (0, 1)), ((0, 0), (1, 0), (0, 1))),  # a near repeat
        (((0, 0), (1, 0), (1, 1), (0.5, 1 - 1e-7), (0, 1)), ((0, 0), (1, 0), (1, 1), (0, 1))),  # a near dent
    ],
)
def test_polygons_are_made_robust_without_moving_their_boundary(given, robust):
    polygon = ConvexPolygon(given)
    assert polygon.vertices == ConvexPolygon(robust).vertices
    assert obstacle_from_dict(polygon.as_dict()) == polygon


def test_a_capsule_whose_ends_nearly_meet_is_a_disc():
    assert Capsule((0.2, 0.1), (0.2 + 1e-7, 0.1), 0.05).end == (0.2, 0.1)


# ---------------------------------------------------------------------- JSON, drawings
@pytest.mark.parametrize("name", SHAPES)
def test_json_form_round_trips(name):
    obstacle = SHAPES[name]
    document = json.loads(json.dumps(obstacle.as_dict()))
    assert document["shape"] == name
    assert obstacle_from_dict(document) == obstacle


def test_circles_keep_their_old_keys_and_old_dicts_still_read():
    assert Circle((0.3, -0.3), 0.05).as_dict() == {"shape": "circle", "center": [0.3, -0.3], "radius": 0.05}
    assert obstacle_from_dict({"center": [0.3, -0.3], "radius": 0.05}) == Circle((0.3, -0.3), 0.05)
    read = obstacles_from([{"center": [0, 1], "radius": 0.1}, (0, 2, 0.2)])
    assert read == (Circle((0, 1), 0.1), Circle((0, 2), 0.2))


def test_shapes_are_values_whatever_sequences_they_are_given_as():
    # the replay draws an obstacle that several results share once: equal shapes hash alike
    given = [Circle([0.3, -0.3], np.float64(0.05)), Rectangle([0, 0], 1, 2, 3), Capsule([0, 0], [1, 1], 0.1),
             ConvexPolygon([[0, 0], [1, 0], [0, 1]])]
    same = [Circle((0.3, -0.3), 0.05), Rectangle((0.0, 0.0), 1.0, 2.0, 3.0), Capsule((0.0, 0.0), (1.0, 1.0), 0.1),
            ConvexPolygon(((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)))]
    assert given == same and len(set(given + same)) == 4


def test_every_shape_registers_with_its_json_keys_and_a_refinement_comes_before_what_it_refines():
    assert list(REGISTERED_SHAPES) == list(SHAPES)  # Rectangle, a ConvexPolygon, before it
    for name, obstacle in SHAPES.items():
        keys = [spec.name for spec in REGISTERED_SHAPES[name].json_fields]
        assert list(obstacle.as_dict()) == ["shape", *keys]


def test_a_shape_needs_a_name_and_an_option_of_its_own():
    before = dict(REGISTERED_SHAPES)
    with pytest.raises(ValueError, match="takes the name 'circle' or the option --obstacle of Circle"):
        class Again(Circle):
            shape = "circle"
    with pytest.raises(ValueError, match="option --capsule of Capsule"):
        class Disc(Circle):
            shape = "disc"
            cli_option = ShapeOption("--capsule", ("CX", "CY", "R"), "a disc")
    assert REGISTERED_SHAPES == before


@pytest.mark.parametrize(
    "data, message",
    [({"shape": "star"}, "unknown obstacle shape 'star'"), ({"shape": "rectangle", "center": [0, 0]}, "key 'width'"),
     ({"center": [0, 0]}, "key 'radius'"), ({"shape": "polygon", "vertices": 3}, "wrong kind"),
     ([0, 1], "JSON object")],
)
def test_bad_json_forms_say_what_is_wrong(data, message):
    with pytest.raises(ValueError, match=message):
        obstacle_from_dict(data)


@pytest.mark.parametrize("name", SHAPES)
def test_patch_and_outline_follow_the_inflated_shape(name):
    obstacle = SHAPES[name]
    for margin in (0.0, 0.02):
        outline = obstacle.outline(margin, arc_points=720)
        # every outline point lies on the inflated boundary (arcs: on it; polygons: corners and arcs)
        gaps = obstacle.inflated_gaps(np.stack([outline, outline], axis=1), margin)
        np.testing.assert_allclose(gaps, 0.0, atol=1e-12)
        area = 0.5 * np.sum(outline[:, 0] * np.roll(outline[:, 1], -1) - np.roll(outline[:, 0], -1) * outline[:, 1])
        assert area > 0  # counter-clockwise
        patch = obstacle.patch(margin)
        if name == "circle":  # matplotlib's own circle
            assert patch.center == obstacle.center and patch.radius == obstacle.radius + margin
        else:  # a polygon through the outline
            drawn = patch.get_verts()
            gaps = obstacle.inflated_gaps(np.stack([drawn, drawn], axis=1), margin)
            np.testing.assert_allclose(gaps, 0.0, atol=1e-12)
    lower, upper = obstacle.extent()
    assert np.all(obstacle.contains(0.5 * (lower + upper))) or name == "polygon"


@pytest.mark.parametrize("name", SHAPES)
def test_meshcat_geometry_is_a_prism_over_the_shape(name):
    obstacle = SHAPES[name]
    geometry, pose = obstacle.meshcat_geometry(0.2)
    data = geometry.lower(None)
    assert pose.shape == (4, 4) and np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3))
    if name == "circle":
        assert data["type"] == "CylinderGeometry" and data["radiusTop"] == obstacle.radius and data["height"] == 0.2
        np.testing.assert_allclose(pose[:3, :3] @ [0, 1, 0], [0, 0, 1])  # cylinder axis along the normal
    elif name == "rectangle":
        assert data["type"] == "BoxGeometry" and [data["width"], data["height"], data["depth"]] == [0.3, 0.1, 0.2]
        np.testing.assert_allclose(pose[:2, 3], obstacle.center)
    else:
        vertices = np.asarray(geometry.vertices, float)  # meshcat keeps float32
        np.testing.assert_allclose(np.abs(vertices[:, 2]), 0.1, rtol=1e-6)
        np.testing.assert_allclose(obstacle.link_gaps(np.stack([vertices[:, :2]] * 2, axis=1)), 0.0, atol=1e-6)


# ---------------------------------------------------------------------- swept bound
def _scene(arm, obstacle, **kwargs):
    return PlanningProblem(arm, (0, -0.5), (0.4, 0.2), obstacles=[obstacle], via_points=2, **kwargs)


SWEPT_SHAPES = {  # where about half of the random motions below pass through
    "circle": Circle((0.0, 0.6), 0.06),
    "rectangle": Rectangle((0.0, 0.6), 0.12, 0.05, 25.0),
    "polygon": ConvexPolygon(((-0.05, 0.55), (0.08, 0.57), (0.06, 0.66), (-0.03, 0.68))),
    "capsule": Capsule((-0.07, 0.57), (0.07, 0.63), 0.03),
}


@pytest.mark.parametrize("name", SWEPT_SHAPES)
@pytest.mark.parametrize("margin_m", [0.0, 0.01])
def test_swept_gaps_never_exceed_the_gaps_sampled_100_times_denser(arm3, name, margin_m):
    problem = _scene(arm3, SWEPT_SHAPES[name], margin_m=margin_m)
    rng = np.random.default_rng(11)
    X = rng.uniform(*problem.bounds.T, (24, problem.dim))
    for k in (4, 50):
        dense = 100 * (k - 1) + 1
        seen = np.vstack([problem.evaluate_batch(rows, dense).gaps_m.min(axis=(1, 2)) for rows in np.split(X, 8)])
        bound = problem.evaluate_batch(X, k).swept_gaps_m
        assert np.all(bound <= seen + 1e-12)
        assert np.any(seen < 0) and np.any(seen > 0)  # motions through and past the obstacle
    clear = seen > 0.02
    assert np.median((seen - bound)[clear]) < 0.003  # at the default sampling: about 1 mm below


def test_a_link_that_jumps_over_a_rectangle_between_samples_is_caught(arm2):
    # As for the circle in test_problem: five samples per segment, the stretched arm turns about
    # 0.5 rad between two of them; a thin plate half-way between two sampled directions.
    reach = 0.6096
    wait_then_turn = np.array([-np.pi / 2, 0.0, 0.0, 0.0, 0.1, 0.1])
    coarse = PlanningProblem(arm2, (0, -reach), (reach, 0), samples_per_segment=5, velocity_limits_rad_s="none")
    angles = coarse.evaluate_batch(wait_then_turn).samples.q[0, :, 0]
    k = int(np.argmax(np.diff(angles)))
    between = 0.5 * (angles[k] + angles[k + 1])
    plate = Rectangle(tuple(0.45 * np.array([np.cos(between), np.sin(between)])), 0.1, 0.01, np.degrees(between))
    # line links: a capsule link as thick as the plate could not slip past it between the samples
    problem = PlanningProblem(arm2, (0, -reach), (reach, 0), samples_per_segment=5, obstacles=[plate], margin_m=0.0,
                              velocity_limits_rad_s="none",
                              link_radius="none")
    evaluation = problem.evaluate_batch(wait_then_turn)
    assert evaluation.gaps_m.min() > 0.05  # every sample is well clear
    assert evaluation.terms.penetration_m[0] == 0.0
    assert evaluation.swept_gaps_m[0, 0] < 0  # the swept bound sees the crossing
    assert evaluation.violation[0] > 0
    truth = problem.evaluate_batch(wait_then_turn, 4001).gaps_m.min()
    assert truth < 0  # the arm does pass through the plate
    solution = problem.decode(wait_then_turn)
    assert solution.min_clearance_m > 0  # a 1 cm plate slips between even the dense samples,
    assert not solution.feasible  # but not past the swept bound
    (broken,) = solution.infeasibility
    assert broken["constraint"] == "obstacle" and "rectangle" in broken["where"]
    assert broken["amount"] >= -truth


def test_circles_keep_their_violation_exactly(arm2):
    # The violation's scale for a circle is its radius, as before the other shapes came.
    problem = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), obstacles=[(0.3, -0.3, 0.05)],
                              velocity_limits_rad_s="none")
    evaluation = problem.evaluate_batch(np.array([-np.pi / 2, 0.0, 0.0, 0.0, 0.1, 0.1]))
    depth = evaluation.terms.penetration_m[0]
    swept = -evaluation.swept_gaps_m[0, 0]
    assert evaluation.violation[0] == depth / (0.05 + 0.01) + (swept - 0.01) / 0.05


@pytest.mark.parametrize("name", SWEPT_SHAPES)
def test_every_shipped_shape_has_a_compiled_form_and_is_compiled_by_default(arm2, name):
    problem = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), obstacles=[SWEPT_SHAPES[name]])
    assert problem.fused and problem.numpy_reason is None


def test_a_shape_with_its_own_gaps_runs_the_numpy_evaluation_and_says_so(arm2):
    class Inset(Rectangle):  # a user's refinement with gaps of its own: no compiled form
        def link_gaps(self, chain_points, link_radii_m=0.0):
            return super().link_gaps(chain_points, link_radii_m) + 0.01

    shape = Inset((0.0, 0.6), 0.12, 0.05, 25.0)
    problem = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), obstacles=[shape])
    assert not problem.fused and "Inset has no compiled form" in problem.numpy_reason
    compiled = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), obstacles=[SWEPT_SHAPES["rectangle"]])
    X = np.random.default_rng(3).uniform(*problem.bounds.T, (200, problem.dim))
    f, violation = problem.evaluate(X)
    np.testing.assert_array_equal(f, problem.evaluate_batch(X).terms.f)  # exactly the numpy evaluation
    assert np.any(f != compiled.evaluate(X)[0])  # with its own gaps
    with pytest.raises(ValueError, match="Inset has no compiled form"):
        PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), obstacles=[shape], fused=True)

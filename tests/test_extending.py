"""docs/EXTENDING.md's worked examples, run as they stand: each example's module is written as a
file and imported, then the blocks that use it run."""

import importlib
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import PLANAR_2R

from abc_traj.motion import cost
from abc_traj.motion.obstacles import SHAPES, ConvexPolygon, obstacle_from_dict
from abc_traj.optimize import registry as optimisers

EXTENDING = Path(__file__).resolve().parents[1] / "docs" / "EXTENDING.md"


def _blocks(section: str) -> list[str]:
    """The python code blocks of one '## ' section of docs/EXTENDING.md."""
    text = EXTENDING.read_text(encoding="utf-8")
    body = text.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", body, flags=re.S)


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """Write a module of the docs as a file and import it, as a user's own module would be; the
    module is forgotten afterwards."""
    names = []

    def write_and_import(name: str, source: str):
        (tmp_path / f"{name}.py").write_text(source, encoding="utf-8")
        monkeypatch.syspath_prepend(str(tmp_path))
        names.append(name)
        return importlib.import_module(name)

    yield write_and_import
    for name in names:
        sys.modules.pop(name, None)


@pytest.fixture
def shapes_as_they_were():
    saved = dict(SHAPES)
    yield
    SHAPES.clear()
    SHAPES.update(saved)


def test_a_new_obstacle_shape_is_one_module_and_every_reader_takes_it(user_module, shapes_as_they_were, tmp_path):
    module, use = _blocks("A new obstacle shape")
    my_shapes = user_module("my_shapes", module)
    assert list(SHAPES) == ["circle", "rectangle", "regular_polygon", "polygon", "capsule"]
    namespace: dict = {}
    exec(compile(use, "EXTENDING.md", "exec"), namespace)
    hexagon, result = namespace["hexagon"], namespace["result"]
    assert isinstance(hexagon, my_shapes.RegularPolygon) and len(hexagon.vertices) == 6
    assert obstacle_from_dict(hexagon.as_dict()) == hexagon
    # its gaps are those of the same polygon, whose distances tests/test_obstacles.py checks
    chains = np.random.default_rng(0).uniform(-0.5, 0.5, (200, 3, 2))
    np.testing.assert_array_equal(hexagon.link_gaps(chains), ConvexPolygon(hexagon.vertices).link_gaps(chains))
    # the plan goes round it: no point of a densely sampled link is inside (an independent check)
    assert result.solution.feasible and result.solution.min_clearance_m > 0
    chain = result.solution.dense.chain_m[0]
    s = np.linspace(0.0, 1.0, 50)[:, None, None, None]
    assert not hexagon.contains(chain[None, :, :-1] + s * (chain[None, :, 1:] - chain[None, :, :-1])).any()

    # the command line and scene files take it without a change of theirs
    from abc_traj.cli.args import build_parser, build_problem
    from abc_traj.io.scenes import read_scene

    parser = build_parser()
    assert "--regular-polygon CX CY R N ANGLE" in parser.format_help()
    args = parser.parse_args([str(PLANAR_2R), "--regular-polygon", "0.3", "-0.3", "0.05", "6", "0"])
    assert build_problem(args)[1].obstacles == (hexagon,)
    toml = EXTENDING.read_text(encoding="utf-8").split("```toml\n", 1)[1].split("```", 1)[0]
    (tmp_path / "hexagon.toml").write_text(f'robot = "{PLANAR_2R}"\n{toml}', encoding="utf-8")
    assert read_scene(tmp_path / "hexagon.toml").obstacles == (hexagon,)


def test_a_new_optimiser_is_one_module_and_plans_at_once(monkeypatch, user_module):
    monkeypatch.setattr(optimisers, "_REGISTRY", dict(optimisers._REGISTRY))  # leave the registry as it was
    module, use = _blocks("A new optimiser")
    user_module("my_optimisers", module)
    namespace: dict = {}
    assert "Nelder-Mead restarts" in optimisers.names()
    exec(compile(use, "EXTENDING.md", "exec"), namespace)
    result = namespace["result"]
    assert result.method == "Nelder-Mead restarts"
    assert 0 < result.optimizer.nfev <= 2000
    assert np.all(np.diff(result.optimizer.history_fun) <= 0)
    # From random starts in the 6-dimensional box it comes within 1 % of the free case's optimum, 5.25652.
    assert result.solution.terms.f < 1.01 * 5.25652


def test_a_new_cost_term_is_one_module_and_is_weighed_like_the_papers(monkeypatch, user_module):
    monkeypatch.setattr(cost, "TERMS", dict(cost.TERMS))
    module, use = _blocks("A new cost term")
    user_module("my_costs", module)
    namespace: dict = {}
    exec(compile(use, "EXTENDING.md", "exec"), namespace)
    result, calm = namespace["result"], namespace["calm"]
    terms = result.solution.terms
    assert list(terms.values) == ["f_ot", "f_q", "f_c", "t_T", "peak_speed"]
    expected = terms.f_ot + 2 * terms.f_q + 2 * terms.f_c + terms.t_T + 0.5 * terms.peak_speed
    assert terms.f_f == pytest.approx(expected, rel=1e-12)
    # Against the same budget without the term, the plan moves more calmly.
    from abc_traj.planning.planner import plan

    hasty = plan(namespace["case"].problem(calm.arm), max_evals=3000, seed=0).solution
    assert "peak_speed" not in hasty.terms.values
    hasty_speed = np.abs(hasty.dense.samples.qd[0]).max()
    assert np.abs(result.solution.dense.samples.qd[0]).max() < 0.5 * hasty_speed


@pytest.mark.slow
def test_a_shape_with_its_own_distance_plans_on_numpy_and_says_so(user_module, shapes_as_they_were):
    module, use = _blocks("A shape with a distance of its own: an ellipse")
    my_ellipse = user_module("my_ellipse", module)
    ellipse = my_ellipse.Ellipse((0.3, -0.3), 0.08, 0.03, angle_deg=30.0)
    assert obstacle_from_dict(ellipse.as_dict()) == ellipse and "ellipse" in SHAPES
    # Its signed distance against the nearest of 200 001 points of its boundary, sampled independently.
    rng = np.random.default_rng(0)
    points = rng.uniform((-0.1, -0.7), (0.7, 0.1), (400, 2))
    t = np.linspace(0.0, 2 * np.pi, 200_001)
    turn = np.radians(30.0)
    boundary = np.column_stack([0.08 * np.cos(t), 0.03 * np.sin(t)]) @ np.array(
        [[np.cos(turn), np.sin(turn)], [-np.sin(turn), np.cos(turn)]]) + (0.3, -0.3)
    nearest = np.linalg.norm(points[:, None] - boundary[None], axis=-1).min(axis=1)
    np.testing.assert_allclose(ellipse.signed_distance(points), np.where(ellipse.contains(points), -nearest, nearest),
                               atol=2e-9)
    # A link's gap is the least signed distance of its points: never above 4 001 of them, and close.
    links = rng.uniform(-0.15, 0.15, (300, 2, 2)) + (0.3, -0.3)
    gaps = ellipse.link_gaps(links)[:, 0]
    along = links[:, :1] + np.linspace(0.0, 1.0, 4001)[None, :, None] * (links[:, 1:] - links[:, :1])
    sampled = ellipse.signed_distance(along).min(axis=1)
    assert np.all(gaps <= sampled + 1e-12) and np.all(sampled - gaps < 1e-4) and 0.1 < np.mean(gaps < 0) < 0.9
    namespace: dict = {}
    exec(compile(use, "EXTENDING.md", "exec"), namespace)
    problem, result = namespace["problem"], namespace["result"]
    assert not problem.fused and problem.numpy_reason == "the obstacle shape Ellipse has no compiled form"
    assert result.solution.feasible and result.solution.min_clearance_m > 0
    chain = result.solution.dense.chain_m[0]  # no point of a densely sampled link is inside it
    s = np.linspace(0.0, 1.0, 50)[:, None, None, None]
    assert not ellipse.contains(chain[None, :, :-1] + s * (chain[None, :, 1:] - chain[None, :, :-1])).any()

"""Every method by name, in one place: the planner, the command line and the batch offer the same."""

import importlib.util

import pytest
from conftest import PLANAR_2R

from abc_traj.batch.runner import BadBatchInput, PlanTask
from abc_traj.cli import batch as batch_cli
from abc_traj.cli.args import build_parser
from abc_traj.optimize import registry as optimisers
from abc_traj.planning import methods


@pytest.fixture
def own_registry(monkeypatch):
    """The registry with one more optimiser, whose module is not installed; as it was afterwards."""
    monkeypatch.setattr(optimisers, "_REGISTRY", dict(optimisers._REGISTRY))
    optimisers.register("pattern search", requires="no_module_of_this_name")(optimisers.get("random search"))


def test_the_names_are_the_presets_then_every_registered_optimiser(own_registry):
    assert methods.names()[:5] == ["hybrid", "paper", "feasibility", "polish", "sequential"]
    assert methods.names()[5:] == optimisers.names() and "pattern search" in methods.names()


def test_each_name_stands_for_plan_arguments_of_the_paper_hybrid_or_an_optimiser():
    assert methods.plan_arguments("paper") == {"method": "paper"}
    assert methods.plan_arguments("polish") == {"method": "paper", "polish": True}
    assert methods.plan_arguments("feasibility") == {"method": "paper", "mode": "feasibility"}
    assert methods.plan_arguments("sequential") == {"method": "paper", "update": "sequential"}
    assert methods.plan_arguments("scipy DE") == {"method": "scipy DE"}
    methods.plan_arguments("polish")["polish"] = False  # a copy: the preset stays as it is
    assert methods.PRESETS["polish"]["polish"] is True
    with pytest.raises(ValueError, match="unknown method 'greedy'; choose from hybrid, paper, feasibility"):
        methods.plan_arguments("greedy")


def test_only_the_bee_colonies_run_a_colony_and_only_optimisers_need_modules(own_registry):
    assert [m for m in methods.names() if methods.runs_colony(m)] == list(methods.PRESETS)
    assert methods.requirement("pattern search") == "no_module_of_this_name"
    assert methods.requirement("scipy DE") is None and methods.requirement("polish") is None


def test_the_command_line_and_the_batch_offer_every_method(own_registry):
    (method,) = [action for action in build_parser()._actions if action.dest == "method"]
    assert list(method.choices) == methods.names()
    assert batch_cli._methods("polish, scipy DE,hybrid") == ["polish", "scipy DE", "hybrid"]
    tasks = [PlanTask(str(PLANAR_2R), (0, -0.6), (0.6, 0), method=m) for m in methods.names()
             if not methods.requirement(m)]
    missing = {m for m in optimisers.names()  # cma and niapy come with the bench extra only
               if optimisers.requirement(m) and importlib.util.find_spec(optimisers.requirement(m)) is None}
    assert "pattern search" in missing and "scipy DE" not in missing
    assert [t.method for t in tasks] == [m for m in methods.names() if m not in missing]
    with pytest.raises(BadBatchInput, match="'pattern search' needs the Python module no_module_of_this_name"):
        PlanTask(str(PLANAR_2R), (0, -0.6), (0.6, 0), method="pattern search")
    with pytest.raises(BadBatchInput, match="unknown method 'greedy'; choose from hybrid"):
        PlanTask(str(PLANAR_2R), (0, -0.6), (0.6, 0), method="greedy")

"""docs/EXTENDING.md's worked examples, run as they stand."""

import re
from pathlib import Path

import numpy as np
import pytest

from abc_traj import cost, optimisers

EXTENDING = Path(__file__).resolve().parents[1] / "docs" / "EXTENDING.md"


def _blocks(section: str) -> list[str]:
    """The python code blocks of one '## ' section of docs/EXTENDING.md."""
    text = EXTENDING.read_text(encoding="utf-8")
    body = text.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", body, flags=re.S)


def test_a_new_optimiser_is_one_module_and_plans_at_once(monkeypatch):
    monkeypatch.setattr(optimisers, "_REGISTRY", dict(optimisers._REGISTRY))  # leave the registry as it was
    module, use = _blocks("A new optimiser")
    namespace: dict = {}
    exec(compile(module, "my_optimisers.py", "exec"), namespace)
    assert "Nelder-Mead restarts" in optimisers.names()
    exec(compile(use, "EXTENDING.md", "exec"), namespace)
    result = namespace["result"]
    assert result.method == "Nelder-Mead restarts"
    assert 0 < result.optimizer.nfev <= 2000
    assert np.all(np.diff(result.optimizer.history_fun) <= 0)
    # From random starts in the 6-dimensional box it comes within 1 % of the free case's optimum, 5.25652.
    assert result.solution.terms.f < 1.01 * 5.25652


def test_a_new_cost_term_is_one_module_and_is_weighed_like_the_papers(monkeypatch):
    monkeypatch.setattr(cost, "TERMS", dict(cost.TERMS))
    module, use = _blocks("A new cost term")
    namespace: dict = {}
    exec(compile(module, "my_costs.py", "exec"), namespace)
    exec(compile(use, "EXTENDING.md", "exec"), namespace)
    result, calm = namespace["result"], namespace["calm"]
    terms = result.solution.terms
    assert list(terms.values) == ["f_ot", "f_q", "f_c", "t_T", "peak_speed"]
    expected = terms.f_ot + 2 * terms.f_q + 2 * terms.f_c + terms.t_T + 0.5 * terms.peak_speed
    assert terms.f_f == pytest.approx(expected, rel=1e-12)
    # Against the same budget without the term, the plan moves more calmly.
    from abc_traj.planner import plan

    hasty = plan(namespace["case"].problem(calm.arm), max_evals=3000, seed=0).solution
    assert "peak_speed" not in hasty.terms.values
    hasty_speed = np.abs(hasty.dense.samples.qd[0]).max()
    assert np.abs(result.solution.dense.samples.qd[0]).max() < 0.5 * hasty_speed

"""docs/EXTENDING.md's worked examples, run as they stand."""

import re
from pathlib import Path

import numpy as np

from abc_traj import optimisers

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

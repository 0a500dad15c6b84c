"""The module paths of the flat layout, kept working for one release.

Importing an old name (``abc_traj.problem``) imports its new module (``abc_traj.planning.problem``),
registers that same module object under the old name and warns with a DeprecationWarning that
names the new path. A moved package takes its submodules with it (``abc_traj.obstacles.shapes``).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType

#: Old module name → new module name.
MOVED = {
    "abc_traj.abc": "abc_traj.optimize.abc",
    "abc_traj.abc_colony": "abc_traj.optimize.colony",
    "abc_traj.abc_rules": "abc_traj.optimize.rules",
    "abc_traj.abc_variants": "abc_traj.optimize.variants",
    "abc_traj.abc_objective": "abc_traj.optimize.objective",
    "abc_traj.abc_polish": "abc_traj.optimize.polish",
    "abc_traj.refine": "abc_traj.optimize.refine",
    "abc_traj.optimisers": "abc_traj.optimize.registry",
    "abc_traj.urdf": "abc_traj.model.urdf",
    "abc_traj.robot": "abc_traj.model.robot",
    "abc_traj.plane_geometry": "abc_traj.model.plane_geometry",
    "abc_traj.trajectory": "abc_traj.motion.trajectory",
    "abc_traj.obstacles": "abc_traj.motion.obstacles",
    "abc_traj.cost": "abc_traj.motion.cost",
    "abc_traj.constraints": "abc_traj.motion.constraints",
    "abc_traj.infeasibility": "abc_traj.motion.constraints",
    "abc_traj.fused": "abc_traj.motion.fused",
    "abc_traj.collision": "abc_traj.motion.collision",
    "abc_traj.inputs": "abc_traj.io.inputs",
    "abc_traj.outputs": "abc_traj.io.outputs",
    "abc_traj.scenes": "abc_traj.io.scenes",
    "abc_traj.saved": "abc_traj.io.saved",
    "abc_traj.plots": "abc_traj.io.plots",
    "abc_traj.problem": "abc_traj.planning.problem",
    "abc_traj.planner": "abc_traj.planning.planner",
    "abc_traj.hybrid": "abc_traj.planning.hybrid",
    "abc_traj.timing_repair": "abc_traj.planning.timing_repair",
    "abc_traj.retime": "abc_traj.planning.retime",
    "abc_traj.methods": "abc_traj.planning.methods",
    "abc_traj.dask_engine": "abc_traj.batch.dask_engine",
    "abc_traj.cli_args": "abc_traj.cli.args",
    "abc_traj.report": "abc_traj.cli.report",
    "abc_traj.batch_cli": "abc_traj.cli.batch",
    "abc_traj.experiments": "abc_traj_studies.experiments",
    "abc_traj.results": "abc_traj_studies.results",
    "abc_traj.study_page": "abc_traj_studies.study_page",
    "abc_traj.random_scenes": "abc_traj_studies.random_scenes",
    "abc_traj.benchmark_functions": "abc_traj_studies.benchmark_functions",
}
# abc_traj.batch and abc_traj.cli keep their names: packages now, exporting the public names.


def new_name(old: str) -> str | None:
    """The new module name of an old one (a submodule of a moved package too), None if not moved."""
    if old in MOVED:
        return MOVED[old]
    package, _, rest = old.rpartition(".")
    while package:
        if package in MOVED:
            return f"{MOVED[package]}.{old[len(package) + 1:]}"
        package, _, _ = package.rpartition(".")
    return None


class _MovedModuleLoader(importlib.abc.Loader):
    """Gives the already imported new module for the old name, unchanged."""

    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(f"{spec.name} has moved to {self.new}: import it from there",
                      DeprecationWarning, stacklevel=2)  # the importer: warnings skips the import system's frames
        module = importlib.import_module(self.new)
        self._own_spec = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        # the import system set the old name's spec on the module: give it back its own
        module.__spec__ = self._own_spec


class _MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Finds the old names (first in sys.meta_path, so that a moved package's submodules are not
    found a second time under the old name)."""

    def find_spec(self, fullname: str, path, target=None) -> importlib.machinery.ModuleSpec | None:
        new = new_name(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _MovedModuleLoader(new))


def install() -> None:
    """Put the finder of the old names first in sys.meta_path (once)."""
    if not any(isinstance(finder, _MovedModuleFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, _MovedModuleFinder())

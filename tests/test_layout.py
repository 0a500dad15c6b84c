"""The package's layout rules: layers that import only downward, no import circle, a generic
optimiser, a library that does not use its studies, and one module that writes files.

The imports of every module are read from its syntax tree (``ast``): absolute ``abc_traj...``
ones and relative ones, at module level and inside functions, each marked when it is inside
``if TYPE_CHECKING:`` (an annotation only, never run).
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import REPO

PACKAGE = REPO / "abc_traj"
STUDIES = REPO / "abc_traj_studies"
MODULES = sorted(PACKAGE.rglob("*.py")) + sorted(STUDIES.rglob("*.py"))
SCRIPTS = sorted((REPO / "scripts").glob("*.py"))

#: The layers, lowest first: a module may import from its own layer or lower ones. A module
#: belongs to the layer of the longest name here that contains it. optimize and model share a
#: layer (neither needs the other); test_the_optimisers_import_nothing_from_the_robot_side keeps
#: optimize apart.
LAYERS = {
    "abc_traj": (0, "package root"),  # __init__ and the table of moved names, which import nothing else
    "abc_traj.config": (0, "config"),
    "abc_traj.optimize": (1, "optimize"),
    "abc_traj.model": (1, "model"),
    "abc_traj.motion": (2, "motion"),
    "abc_traj.io": (3, "io"),
    "abc_traj.planning": (4, "planning"),
    "abc_traj.replay": (5, "replay"),
    "abc_traj.batch": (6, "batch"),
    "abc_traj.cli": (7, "cli"),
}

#: Upward imports allowed because they are inside ``if TYPE_CHECKING:``: names for annotations
#: only, never imported when the module runs.
ANNOTATION_ONLY = {
    ("abc_traj.model.robot", "abc_traj.motion.trajectory"),  # IntervalBounds, the argument of link_motion_bounds
    ("abc_traj.motion.fused", "abc_traj.planning.problem"),  # the problem it compiles
}

#: What the generic optimisers must not import.
ROBOT_SIDE = ("model", "motion", "planning", "io", "replay", "batch", "cli")

# Calls that create, replace or rename files; only abc_traj/io/outputs.py makes them.
WRITING_FUNCTIONS = {"write_text", "write_bytes", "mkstemp", "NamedTemporaryFile", "fdopen", "savefig"}
WRITING_OS_CALLS = {"open", "replace", "rename", "renames"}
# os.open with flags made of these alone (joined by |) only reads: the input files are opened so
READING_OS_FLAGS = {"O_RDONLY", "O_NONBLOCK", "O_NOCTTY", "O_CLOEXEC", "O_NOFOLLOW"}


def _relative(path: Path) -> str:
    return str(path.relative_to(REPO))


# --------------------------------------------------------------------------- reading imports
@dataclass(frozen=True)
class Import:
    """One imported module: who imports it, at which line, as it is written, and where."""

    importer: str
    target: str
    line: int
    text: str
    annotation_only: bool  # inside ``if TYPE_CHECKING:``
    in_function: bool  # run when the function is called, not when the module is imported


def _module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _sources() -> dict[str, tuple[str, bool]]:
    """Every module of the library and the studies: name → (source, is a package)."""
    return {_module_name(p): (p.read_text(encoding="utf-8"), p.name == "__init__.py") for p in MODULES}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imports_of(module: str, source: str, is_package: bool, known: set[str]) -> list[Import]:
    """The abc_traj and abc_traj_studies modules that a module imports. ``from P import name``
    imports the module P.name when that is a module (in ``known``), else P."""
    package = module if is_package else module.rpartition(".")[0]
    found: list[Import] = []

    def add(node: ast.stmt, target: str, annotation_only: bool, in_function: bool) -> None:
        if target.split(".")[0] in ("abc_traj", "abc_traj_studies"):
            found.append(Import(module, target, node.lineno, ast.unparse(node), annotation_only, in_function))

    def visit(node: ast.AST, annotation_only: bool, in_function: bool) -> None:
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(node, alias.name, annotation_only, in_function)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                base_name = ".".join(base + ([node.module] if node.module else []))
            else:
                base_name = node.module or ""
            for alias in node.names:
                submodule = f"{base_name}.{alias.name}"
                add(node, submodule if submodule in known else base_name, annotation_only, in_function)
        for child in ast.iter_child_nodes(node):
            if isinstance(node, ast.If) and _is_type_checking(node.test) and child in node.body:
                visit(child, True, in_function)
            else:
                visit(child, annotation_only,
                      in_function or isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda))

    visit(ast.parse(source), False, False)
    return found


def all_imports(sources: dict[str, tuple[str, bool]]) -> list[Import]:
    known = set(sources)
    return [i for name, (source, is_package) in sources.items() for i in imports_of(name, source, is_package, known)]


# --------------------------------------------------------------------------- the rules
def layer_of(module: str) -> tuple[int, str] | None:
    """The layer of an abc_traj module (None outside abc_traj): that of its longest prefix in LAYERS."""
    parts = module.split(".")
    for end in range(len(parts), 0, -1):
        if ".".join(parts[:end]) in LAYERS:
            return LAYERS[".".join(parts[:end])]
    return None


def layer_violations(imports: list[Import], annotation_only: set[tuple[str, str]]) -> list[str]:
    """Every import of a higher layer, except the listed annotation-only ones."""
    found = []
    for i in imports:
        own, theirs = layer_of(i.importer), layer_of(i.target)
        if own is None or theirs is None or theirs[0] <= own[0]:
            continue
        if i.annotation_only and (i.importer, i.target) in annotation_only:
            continue
        found.append(f"{i.importer} (layer {own[0]} {own[1]}) imports {i.target} (layer {theirs[0]} {theirs[1]}) "
                     f"at line {i.line}: {i.text}")
    return found


def import_graph(imports: list[Import]) -> dict[str, set[str]]:
    """Module → the modules it runs: every runtime import, those inside functions too (a circle
    that a deferred import only hides is still a tangle), not those under TYPE_CHECKING (never
    run); each with the packages it is in that its importer is not in (their __init__ runs first)."""
    graph: dict[str, set[str]] = {}
    for i in imports:
        if i.annotation_only:
            continue
        parts = i.target.split(".")
        for end in range(1, len(parts) + 1):
            target = ".".join(parts[:end])
            if target != i.importer and not i.importer.startswith(target + "."):
                graph.setdefault(i.importer, set()).add(target)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """An import circle (its modules, the first again at the end), or None."""
    done: set[str] = set()
    path: list[str] = []
    on_path: set[str] = set()

    def visit(module: str) -> list[str] | None:
        path.append(module)
        on_path.add(module)
        for target in sorted(graph.get(module, ())):
            if target in on_path:
                return path[path.index(target):] + [target]
            if target not in done and (cycle := visit(target)):
                return cycle
        path.pop()
        on_path.discard(module)
        done.add(module)
        return None

    for module in sorted(graph):
        if module not in done and (cycle := visit(module)):
            return cycle
    return None


def optimiser_imports_of_the_robot_side(imports: list[Import]) -> list[str]:
    side = tuple(f"abc_traj.{name}" for name in ROBOT_SIDE)
    return [f"{i.importer} imports {i.target} at line {i.line}: {i.text}" for i in imports
            if i.importer.startswith("abc_traj.optimize")
            and any(i.target == s or i.target.startswith(s + ".") for s in side)]


def library_imports_of_the_studies(imports: list[Import]) -> list[str]:
    return [f"{i.importer} imports {i.target} at line {i.line}: {i.text}" for i in imports
            if i.importer.split(".")[0] == "abc_traj" and i.target.split(".")[0] == "abc_traj_studies"]


# --------------------------------------------------------------------------- the package obeys them
def test_the_package_has_its_modules():
    names = set(_sources())
    assert {"abc_traj.io.outputs", "abc_traj.planning.methods", "abc_traj.planning.planner",
            "abc_traj.optimize.abc", "abc_traj.model.robot", "abc_traj.motion.fused", "abc_traj.cli.main",
            "abc_traj_studies.experiments"} <= names
    assert all(layer_of(name) for name in names if name.startswith("abc_traj."))
    edges = {(i.importer, i.target, i.annotation_only) for i in all_imports(_sources())}
    assert {("abc_traj.planning.problem", "abc_traj.motion.fused", False),
            ("abc_traj.motion.fused", "abc_traj.planning.problem", True)} <= edges


def test_every_module_imports_only_its_own_layer_or_lower_ones():
    violations = layer_violations(all_imports(_sources()), ANNOTATION_ONLY)
    assert violations == [], "\n".join(violations)


def test_the_annotation_only_exemptions_are_all_used():
    """Each exemption is an upward import under TYPE_CHECKING that is still there."""
    used = {(i.importer, i.target) for i in all_imports(_sources()) if i.annotation_only}
    assert ANNOTATION_ONLY <= used


def test_no_import_circle():
    cycle = find_cycle(import_graph(all_imports(_sources())))
    assert cycle is None, " -> ".join(cycle)


def test_the_optimisers_import_nothing_from_the_robot_side():
    found = optimiser_imports_of_the_robot_side(all_imports(_sources()))
    assert found == [], "\n".join(found)


def test_the_library_does_not_import_its_studies():
    found = library_imports_of_the_studies(all_imports(_sources()))
    assert found == [], "\n".join(found)


# --------------------------------------------------------------------------- the rules can fail
SYNTHETIC = {
    "abc_traj.model.fake": ("from typing import TYPE_CHECKING\n"
                            "from ..motion.trajectory import Samples\n"  # upward, at module level
                            "if TYPE_CHECKING:\n    from ..planning.problem import PlanningProblem\n"
                            "def f():\n    import abc_traj.cli.main\n", False),  # upward, in a function
    "abc_traj.optimize.fake": ("def f():\n    from ..model.robot import PlanarArm\n", False),
    "abc_traj.motion.fake": ("import abc_traj_studies.results\n", False),
    "abc_traj.io.first": ("from . import second\n", False),
    "abc_traj.io.second": ("from .first import x\n", False),
    "abc_traj.io.deferred": ("def f():\n    from . import deferring\n", False),
    "abc_traj.io.deferring": ("from . import deferred\n", False),
    "abc_traj.io.annotating": ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import annotated\n",
                               False),
    "abc_traj.io.annotated": ("from . import annotating\n", False),
}


def test_the_import_reader_resolves_every_form():
    imports = all_imports(SYNTHETIC)
    assert [(i.importer, i.target, i.annotation_only, i.in_function) for i in imports[:3]] == [
        ("abc_traj.model.fake", "abc_traj.motion.trajectory", False, False),
        ("abc_traj.model.fake", "abc_traj.planning.problem", True, False),
        ("abc_traj.model.fake", "abc_traj.cli.main", False, True),
    ]
    assert ("abc_traj.io.first", "abc_traj.io.second") in {(i.importer, i.target) for i in imports}


def test_the_layer_check_finds_upward_imports_and_exempts_only_listed_annotations():
    imports = all_imports(SYNTHETIC)
    found = layer_violations(imports, set())
    assert [line.split(" at line")[0] for line in found] == [
        "abc_traj.model.fake (layer 1 model) imports abc_traj.motion.trajectory (layer 2 motion)",
        "abc_traj.model.fake (layer 1 model) imports abc_traj.planning.problem (layer 4 planning)",
        "abc_traj.model.fake (layer 1 model) imports abc_traj.cli.main (layer 7 cli)",
    ]
    assert len(layer_violations(imports, {("abc_traj.model.fake", "abc_traj.planning.problem")})) == 2
    # an exemption covers annotations only, not the same import at run time
    assert len(layer_violations(imports, {("abc_traj.model.fake", "abc_traj.motion.trajectory")})) == 3


def test_the_circle_check_finds_a_circle_of_runtime_imports_only():
    graph = import_graph(all_imports(SYNTHETIC))
    assert find_cycle(graph) == ["abc_traj.io.deferred", "abc_traj.io.deferring", "abc_traj.io.deferred"]
    del graph["abc_traj.io.deferred"]
    assert find_cycle(graph) == ["abc_traj.io.first", "abc_traj.io.second", "abc_traj.io.first"]
    del graph["abc_traj.io.second"]
    assert find_cycle(graph) is None  # annotating's import of annotated never runs


def test_the_optimiser_and_studies_checks_find_their_imports():
    imports = all_imports(SYNTHETIC)
    assert [line.split(" at")[0] for line in optimiser_imports_of_the_robot_side(imports)] == [
        "abc_traj.optimize.fake imports abc_traj.model.robot"]
    assert [line.split(" at")[0] for line in library_imports_of_the_studies(imports)] == [
        "abc_traj.motion.fake imports abc_traj_studies.results"]


# --------------------------------------------------------------------------- the old names
def _old_names() -> list[str]:
    from abc_traj._moved import MOVED

    return sorted(MOVED) + ["abc_traj.obstacles.shapes", "abc_traj.obstacles.geometry"]


@pytest.mark.parametrize("old", _old_names())
def test_an_old_module_path_imports_the_new_module_and_warns(old):
    import importlib

    from abc_traj._moved import new_name

    new = importlib.import_module(new_name(old))
    saved = sys.modules.pop(old, None)  # an earlier import of the old name would not warn again
    try:
        with pytest.warns(DeprecationWarning, match=f"{old} has moved to {new.__name__}"):
            module = importlib.import_module(old)
        assert module is new and sys.modules[old] is new
        assert module.__spec__.name == new.__name__  # the module keeps its own spec
    finally:
        if saved is not None:
            sys.modules[old] = saved


def test_the_old_names_import_in_every_form():
    """``from abc_traj import fused`` and ``from abc_traj.obstacles import Circle`` as users wrote them."""
    import abc_traj
    import abc_traj.motion.fused
    import abc_traj.motion.obstacles

    saved = {name: sys.modules.pop(name) for name in ("abc_traj.fused", "abc_traj.obstacles") if name in sys.modules}
    attribute = abc_traj.__dict__.pop("fused", None)
    try:
        with pytest.warns(DeprecationWarning, match="abc_traj.fused has moved to abc_traj.motion.fused"):
            from abc_traj import fused
        with pytest.warns(DeprecationWarning, match="abc_traj.obstacles has moved to abc_traj.motion.obstacles"):
            from abc_traj.obstacles import Circle
        assert fused is abc_traj.motion.fused and Circle is abc_traj.motion.obstacles.Circle
    finally:
        sys.modules.update(saved)
        if attribute is not None:
            abc_traj.fused = attribute


def test_every_moved_module_has_its_old_name():
    from abc_traj._moved import new_name

    modules = {name for name, (_, is_package) in _sources().items() if not is_package}
    # batch.runner and cli.main: their old names are the packages abc_traj.batch and abc_traj.cli now
    stayed = {"abc_traj._moved", "abc_traj.config", "abc_traj.batch.runner", "abc_traj.cli.main"}
    stayed |= {name for name in modules if name.startswith("abc_traj.replay.")}
    # new since the move, so without an old name
    stayed |= {"abc_traj.motion.evaluation", "abc_traj.cli.command", "abc_traj.io.schema",
               "abc_traj.planning.scene_problem", "abc_traj.planning.end_poses", "abc_traj.motion.decision",
               "abc_traj.io.export"}
    stayed |= {name for name in modules if name.startswith("abc_traj.motion.constraints.")}
    assert modules - stayed <= {new_name(old) for old in _old_names()}
    assert new_name("abc_traj.obstacles.shapes") == "abc_traj.motion.obstacles.shapes"
    assert new_name("abc_traj.planning.problem") is None and new_name("abc_traj.config") is None


# --------------------------------------------------------------------------- files are written in one place
def _reading_flags(flags: ast.expr) -> bool:
    """True for flags such as ``os.O_RDONLY | os.O_NONBLOCK``: only names of READING_OS_FLAGS."""
    if isinstance(flags, ast.BinOp) and isinstance(flags.op, ast.BitOr):
        return _reading_flags(flags.left) and _reading_flags(flags.right)
    return (isinstance(flags, ast.Attribute) and isinstance(flags.value, ast.Name) and flags.value.id == "os"
            and flags.attr in READING_OS_FLAGS)


def _writes(tree: ast.AST) -> list[str]:
    """The file-writing calls in a module's syntax tree, as 'name at line N'."""
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        function = node.func
        if isinstance(function, ast.Attribute):
            name = function.attr
            on_os = isinstance(function.value, ast.Name) and function.value.id == "os"
            reads = on_os and name == "open" and len(node.args) > 1 and _reading_flags(node.args[1])
            if name in WRITING_FUNCTIONS or (on_os and name in WRITING_OS_CALLS and not reads):
                found.append(f"{name} at line {node.lineno}")
        elif isinstance(function, ast.Name) and function.id == "open":
            mode = node.args[1] if len(node.args) > 1 else next((k.value for k in node.keywords if k.arg == "mode"),
                                                                 None)
            if mode is not None and not (isinstance(mode, ast.Constant) and set(mode.value) <= set("rbt")):
                found.append(f"open(..., {ast.unparse(mode)}) at line {node.lineno}")
    return found


def test_the_check_finds_every_kind_of_write():
    source = ("open(p, 'w'); open(p, mode='ab'); open(p, m); os.replace(a, b); os.open(p, flags); p.write_text(t); "
              "fig.savefig(p); open(p); open(p, 'rb'); text.replace('a', 'b'); os.open(p, os.O_RDONLY | os.O_CREAT); "
              "os.open(p, os.O_RDONLY | os.O_NONBLOCK)")
    assert len(_writes(ast.parse(source))) == 8  # the last only reads


@pytest.mark.parametrize("module", [m for m in MODULES + SCRIPTS if m.name != "outputs.py"], ids=_relative)
def test_only_the_outputs_module_writes_files(module):
    """Every other module writes through abc_traj.io.outputs (atomic: whole files or none); plots
    let matplotlib's savefig write into the temporary path that outputs.atomic_path gives."""
    writes = _writes(ast.parse(module.read_text(encoding="utf-8")))
    if _relative(module) == "abc_traj/io/plots.py":
        assert [w.split(" at")[0] for w in writes] == ["savefig"]
        assert "with atomic_path(path) as temporary" in module.read_text(encoding="utf-8")
    else:
        assert writes == [], f"{_relative(module)} writes files itself: {', '.join(writes)}"


def test_the_outputs_module_imports_only_the_standard_library():
    tree = ast.parse((PACKAGE / "io" / "outputs.py").read_text(encoding="utf-8"))
    absolute = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import)
                for alias in node.names}
    absolute |= {node.module.split(".")[0] for node in ast.walk(tree)
                 if isinstance(node, ast.ImportFrom) and node.level == 0}
    relative = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.level}
    assert absolute - {"__future__"} <= sys.stdlib_module_names
    assert relative == {"inputs"}  # itself standard library only

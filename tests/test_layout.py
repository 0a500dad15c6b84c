"""The package's layout rules: modules of a readable size, and one module that writes files."""

import ast
import sys
from pathlib import Path

import pytest
from conftest import REPO

PACKAGE = REPO / "abc_traj"
MAX_MODULE_LINES = 500
MODULES = sorted(PACKAGE.rglob("*.py")) + sorted((REPO / "abc_traj_studies").glob("*.py"))
SCRIPTS = sorted((REPO / "scripts").glob("*.py"))

# Calls that create, replace or rename files; only abc_traj/io/outputs.py makes them.
WRITING_FUNCTIONS = {"write_text", "write_bytes", "mkstemp", "NamedTemporaryFile", "fdopen", "savefig"}
WRITING_OS_CALLS = {"open", "replace", "rename", "renames"}


def _relative(path: Path) -> str:
    return str(path.relative_to(REPO))


def test_the_package_has_its_modules():
    assert {"outputs.py", "methods.py", "planner.py"} <= {p.name for p in MODULES}


@pytest.mark.parametrize("module", MODULES, ids=_relative)
def test_no_module_is_over_500_lines(module):
    lines = len(module.read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_MODULE_LINES, f"{_relative(module)} has {lines} lines: split it"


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
            if name in WRITING_FUNCTIONS or (on_os and name in WRITING_OS_CALLS):
                found.append(f"{name} at line {node.lineno}")
        elif isinstance(function, ast.Name) and function.id == "open":
            mode = node.args[1] if len(node.args) > 1 else next((k.value for k in node.keywords if k.arg == "mode"),
                                                                 None)
            if mode is not None and not (isinstance(mode, ast.Constant) and set(mode.value) <= set("rbt")):
                found.append(f"open(..., {ast.unparse(mode)}) at line {node.lineno}")
    return found


def test_the_check_finds_every_kind_of_write():
    source = ("open(p, 'w'); open(p, mode='ab'); open(p, m); os.replace(a, b); os.open(p, flags); p.write_text(t); "
              "fig.savefig(p); open(p); open(p, 'rb'); text.replace('a', 'b')")
    assert len(_writes(ast.parse(source))) == 7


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

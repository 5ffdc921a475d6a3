"""Layers point one way (docs/ARCHITECTURE.md): no import cycle, imports at the top of modules, and
each layer importing only the layers below it. perception/ and navigation/ import neither mujoco nor
watermaze_mj; the leaf watermaze_common (the one artifact format, the one choice check) imports
nothing of the project."""

import ast
import importlib
import pkgutil
import subprocess
import sys
import types
from pathlib import Path

import networkx as nx
import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("watermaze_mj", "perception", "navigation", "watermaze_common")
MAX_FUNCTION_LEVEL = 10

LAYERS = [
    ("watermaze_common",),
    ("perception", "navigation"),
    ("watermaze_mj._gl", "watermaze_mj.errors", "watermaze_mj.config", "watermaze_mj.io", "watermaze_mj.seeds",
     "watermaze_mj.fingerprint", "watermaze_mj.resources", "watermaze_mj.methods", "watermaze_mj.registration"),
    ("watermaze_mj.infra",),
    ("watermaze_mj.analysis",),
    ("watermaze_mj.world",),
    ("watermaze_mj.robot", "watermaze_mj.analytic", "watermaze_mj.cameras"),
    ("watermaze_mj.task", "watermaze_mj.maze", "watermaze_mj.steps"),
    ("watermaze_mj.frames", "watermaze_mj.gym_env"),
    ("watermaze_mj.experiments",),
    ("watermaze_mj.reports",),
    ("watermaze_mj.pipelines",),
    ("watermaze_mj.commands", "watermaze_mj.cli"),
]
"""Bottom to top: a module may import its own layer and the layers below (the package root
``watermaze_mj/__init__.py`` sits above them all)."""


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _targets(module: str, node: ast.AST, is_package: bool) -> list[str]:
    """The project modules an import statement names (``from P import sub`` names ``P.sub``)."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        base = module.split(".") if is_package else module.split(".")[:-1]
        if node.level:
            base = base[: len(base) - node.level + 1]
            source = ".".join(base + ([node.module] if node.module else []))
        else:
            source = node.module
        subs = [f"{source}.{a.name}" for a in node.names if f"{source}.{a.name}" in MODULES]
        names = subs if len(subs) == len(node.names) else [source, *subs]
    return [n for n in names if n.split(".")[0] in PACKAGES and n in MODULES]


def _imports() -> list[tuple[str, str, int, bool]]:
    """(importer, imported, line, at the module's top level) for every import of a project module."""
    edges = []
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text())
        top = {id(n) for n in tree.body}
        top |= {id(n) for stmt in tree.body if isinstance(stmt, (ast.If, ast.Try)) for n in ast.walk(stmt)}
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for target in _targets(module, node, path.name == "__init__.py"):
                    edges.append((module, target, node.lineno, id(node) in top))
    return edges


def _layer(module: str) -> int:
    for k, layer in enumerate(LAYERS):
        if any(module == m or module.startswith(m + ".") for m in layer):
            return k
    return len(LAYERS)  # the package root


@pytest.mark.slow
def test_no_import_cycles_counting_imports_inside_functions():
    graph = nx.DiGraph((a, b) for a, b, _, _ in _imports() if a != b)
    cycles = [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1]
    assert cycles == []


@pytest.mark.slow
def test_few_function_level_imports_each_with_its_reason():
    inner = [(a, b, line) for a, b, line, top in _imports() if not top]
    assert len(inner) <= MAX_FUNCTION_LEVEL, inner
    for module, target, line in inner:
        text = MODULES[module].read_text().splitlines()
        assert "#" in text[line - 1] or text[line - 2].strip().startswith("#"), \
            f"{module}:{line} imports {target} inside a function without a comment saying why"


@pytest.mark.slow
def test_each_layer_imports_only_itself_and_the_layers_below():
    upward = [(a, b) for a, b, _, _ in _imports() if _layer(b) > _layer(a)]
    assert upward == []


def test_every_module_has_a_layer():
    assert [m for m in MODULES if _layer(m) == len(LAYERS) and m != "watermaze_mj"] == []


@pytest.mark.slow
@pytest.mark.parametrize("package", ["perception", "navigation", "watermaze_common"])
def test_package_does_not_import_the_simulator(package):
    modules = [f"{package}.{m.name}" for m in pkgutil.iter_modules([str(ROOT / package)])]
    code = (
        "import importlib, sys\n"
        f"for name in {[package] + modules!r}: importlib.import_module(name)\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'watermaze_mj'))\n"
        "print(','.join(bad))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == ""



SIMULATOR = ("mujoco", "watermaze_mj.world", "watermaze_mj.robot", "watermaze_mj.cameras", "watermaze_mj.analytic",
             "watermaze_mj.maze", "watermaze_mj.task", "watermaze_mj.steps", "watermaze_mj.frames",
             "watermaze_mj.gym_env", "watermaze_mj.experiments")
"""What the layers from ``world`` up bring in: the simulator and everything that runs episodes."""


@pytest.mark.slow
@pytest.mark.parametrize("package", ["watermaze_mj.infra", "watermaze_mj.analysis"])
def test_infra_and_analysis_never_import_the_maze(package):
    """Every module of infra/ and analysis/ and every project module they reach, at any depth and
    counting the imports inside functions, imported in a fresh process, leaves no module of the
    simulator or of the episode layers in ``sys.modules``."""
    graph = nx.DiGraph((a, b) for a, b, _, _ in _imports() if a != b)
    modules = {m for m in MODULES if m == package or m.startswith(package + ".")}
    reached = sorted(modules.union(*(nx.descendants(graph, m) for m in modules if m in graph)))
    code = (
        "import importlib, sys\n"
        f"for name in {reached!r}: importlib.import_module(name)\n"
        f"bad = sorted(m for m in sys.modules if any(m == s or m.startswith(s + '.') for s in {SIMULATOR!r}))\n"
        "print(','.join(bad))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == ""


COMMAND_MAY_NOT_IMPORT = ("watermaze_mj.experiments", "watermaze_mj.analysis", "watermaze_mj.reports")
"""A command parses arguments, chooses the backends and calls a pipeline: the work is the pipelines'."""


def test_commands_call_pipelines_and_import_no_experiment_analysis_or_report():
    bad = [(a, b, line) for a, b, line, _ in _imports() if a.startswith("watermaze_mj.commands")
           and any(b == m or b.startswith(m + ".") for m in COMMAND_MAY_NOT_IMPORT)]
    assert bad == []


def test_no_command_module_imports_another_command_modules_private_names():
    private = []
    for module, path in MODULES.items():
        if not module.startswith("watermaze_mj.commands"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                source = _targets(module, node, path.name == "__init__.py")
                private += [(module, node.lineno, a.name) for a in node.names if a.name.startswith("_")
                            and any(s.startswith("watermaze_mj.commands") and s != module for s in source)]
    assert private == []

def test_the_leaf_imports_no_module_of_the_project_and_only_numpy_outside_the_standard_library():
    """watermaze_common is the floor: the artifact format and the choice check, for every layer."""
    imported = set()
    for path in (ROOT / "watermaze_common").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                imported |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and not node.level:
                imported.add(node.module.split(".")[0])
    outside = imported - set(sys.stdlib_module_names) - {"__future__", "watermaze_common"}
    assert outside == {"numpy"}


def test_no_package_attribute_hides_a_module():
    """``perception.blobs`` is the module: no name a package imports shadows one of its submodules."""
    hidden = []
    for module in MODULES:
        parent, _, name = module.rpartition(".")
        if parent in MODULES:
            importlib.import_module(module)
            if not isinstance(getattr(importlib.import_module(parent), name), types.ModuleType):
                hidden.append(module)
    assert hidden == []

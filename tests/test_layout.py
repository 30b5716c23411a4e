"""The layout shows the architecture: no import circle anywhere in the package (imports inside functions
included), the subpackages import one way, and the engine names no model class."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "wmrdyn"
MODEL_CLASSES = {"RigidBody", "SpatialRigidBody", "WheeledRobot", "DifferentialDrive", "Mecanum", "Omni3", "CarLike",
                 "FixedWheel", "SteerableWheel", "CastorWheel", "SwedishWheel"}  # fmt: skip
# which subpackage may import which: io on top, then identification and control, wheeled, model, and the engine at
# the bottom (a top-level module named here is a layer of its own)
ALLOWED = {
    "envs": {"envs", "engine", "wheeled", "model", ""},
    "io": {"io", "identification", "control", "engine", "wheeled", "model", "symbolic", ""},
    "identification": {"identification", "engine", "wheeled", "model", ""},
    "control": {"control", "engine", "wheeled", "model", "symbolic", ""},
    "wheeled": {"wheeled", "model", "engine.protocol", ""},
    "model": {"model", "engine.protocol", ""},
    "engine": {"engine", ""},
    "symbolic": {"symbolic"},
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(SRC).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The package's modules that module ``name`` imports, anywhere in its body."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            submodules = {f"{target}.{a.name}" for a in node.names} & set(MODULES)  # `from . import kernel`
            found |= submodules
            if len(submodules) < len(node.names):  # names defined in the module (or package) itself
                found.add(target)
    return {m for m in found if m in MODULES and m != name}


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def test_there_is_no_import_circle():
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(GRAPH[node]):
            if nxt == "wmrdyn":  # the package's __init__ gathers the public names; nothing below imports it back
                continue
            if state.get(nxt) == "open":
                raise AssertionError("import circle: " + " -> ".join(stack[stack.index(nxt) :] + [nxt]))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = "done"

    for node in sorted(GRAPH):
        if node not in state:
            visit(node)


def test_only_the_cli_imports_the_package_root_and_the_root_imports_no_cli():
    importers = sorted(name for name, deps in GRAPH.items() if "wmrdyn" in deps)
    assert importers == ["wmrdyn.io.cli"]  # for __version__
    assert "wmrdyn.io.cli" not in GRAPH["wmrdyn"]


def _layer(name: str) -> str:
    parts = name.split(".")
    if len(parts) < 3 and not (len(parts) == 2 and parts[1] in ALLOWED):
        return ""  # the package root and its private top-level modules
    return parts[1]


@pytest.mark.parametrize("name", sorted(n for n in MODULES if _layer(n)))
def test_subpackages_import_one_way(name):
    layer = _layer(name)
    for dep in GRAPH[name]:
        target = _layer(dep)
        allowed = ALLOWED[layer]
        ok = target in allowed or ".".join(dep.split(".")[1:3]) in allowed
        assert ok, f"{name} imports {dep}: the {layer} layer may import only {sorted(allowed)}"


@pytest.mark.parametrize("name", sorted(n for n in MODULES if n.startswith("wmrdyn.engine")))
def test_the_engine_names_no_model_class(name):
    tree = ast.parse(MODULES[name].read_text())
    named = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} | {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    assert not named & MODEL_CLASSES, f"{name} names {sorted(named & MODEL_CLASSES)}"


def test_the_reference_models_are_not_installed():
    assert not (PACKAGE / "peers.py").exists()
    assert (Path(__file__).parent / "peers.py").exists()


@pytest.mark.parametrize("name", sorted(n for n in MODULES if _layer(n) in ("control", "identification", "io", "envs")))
def test_the_layers_above_ask_a_models_description_not_its_class(name):
    """control, identification, io and envs take what they need from the model's description
    (``Dynamics.chassis``, ``.mobility``, ``.state_kinds``, the inputs' names): no isinstance on a model class,
    so that a model of the user's passes where it states what is needed."""
    asked = set()
    for node in ast.walk(ast.parse(MODULES[name].read_text())):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("isinstance", "issubclass")
            and len(node.args) == 2
        ):
            asked |= {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)} | {
                n.attr for n in ast.walk(node.args[1]) if isinstance(n, ast.Attribute)
            }
    assert not asked & MODEL_CLASSES, f"{name} asks isinstance(..., {sorted(asked & MODEL_CLASSES)})"


def test_the_subpackages_load_on_first_access_and_import_wmrdyn_stays_light():
    import subprocess
    import sys

    code = """
import importlib.util, sys, wmrdyn
heavy = ('numpy', 'sympy', 'numba', 'gymnasium', 'wmrdyn.control', 'wmrdyn.io', 'wmrdyn.identification', 'wmrdyn.symbolic')
assert not [m for m in heavy if m in sys.modules], [m for m in heavy if m in sys.modules]
names = set(dir(wmrdyn))
assert {'control', 'engine', 'envs', 'identification', 'io', 'model', 'symbolic', 'wheeled', 'simulate'} <= names, names
assert 'numpy' not in sys.modules  # dir() imports nothing
assert wmrdyn.control.Tracking.__module__ == 'wmrdyn.control.controllers'
assert wmrdyn.identification.identify is wmrdyn.identify
assert callable(wmrdyn.symbolic.newton_euler) and 'sympy' in sys.modules
assert wmrdyn.io.scenario.parse_scenario.__module__ == 'wmrdyn.io.scenario'  # a subpackage's modules load likewise
assert 'scenario' in dir(wmrdyn.io) and 'protocol' in dir(wmrdyn.engine)
assert wmrdyn.engine.protocol.Dynamics is wmrdyn.engine.simulate.Dynamics
if importlib.util.find_spec('gymnasium') is not None:
    assert 'wmrdyn/GoToPose-v0' in wmrdyn.envs.ENV_IDS
for missing in ('contrl', 'io.scenari'):
    owner, _, name = ('wmrdyn.' + missing).rpartition('.')
    try:
        getattr(sys.modules[owner], name)
    except AttributeError as exc:
        assert repr(name) in str(exc), exc
    else:
        raise AssertionError(missing)
print('ok')
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stderr

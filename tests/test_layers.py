"""The layers point one way: model < tasks < (envs, controllers) < agents.

The task constants (defaults, bands, observation layouts) live in ``flexarm_env.tasks``,
which needs neither Gymnasium nor torch nor the env layer; the controllers read them there
and never import ``flexarm_env.envs``; each constant is defined once.
"""

import ast
import importlib
import pathlib
import subprocess
import sys

import pytest

from tests.test_imports import BLOCK

ROOT = pathlib.Path(__file__).resolve().parents[1]
TASK_MODULES = ("flexarm_env.tasks", "flexarm_env.tasks.slew", "flexarm_env.tasks.reach",
                "flexarm_env.tasks.observation", "flexarm_env.tasks.limits")
#: What the tasks layer may import besides the standard library.
TASKS_MAY_IMPORT = ("numpy", "flexarm_env.model", "flexarm_env.validation", "flexarm_env.tasks")

#: Each task constant -> the one module (per task) that assigns it, relative to the repository.
DEFINED_IN = {
    "DEFAULT_MAX_TORQUE": {"flexarm_env/tasks/slew.py"},
    "DEFAULT_CONTROL_DT": {"flexarm_env/tasks/slew.py", "flexarm_env/tasks/reach.py"},  # one per task
    "DEFAULT_HORIZON": {"flexarm_env/tasks/slew.py", "flexarm_env/tasks/reach.py"},
    "MAX_EPISODE_STEPS": {"flexarm_env/tasks/slew.py", "flexarm_env/tasks/reach.py"},
    "TIP_BAND": {"flexarm_env/tasks/slew.py"},
    "ANGLE_BAND_FRACTION": {"flexarm_env/tasks/slew.py"},
    "MIN_ANGLE_BAND": {"flexarm_env/tasks/slew.py"},
    "angle_band": {"flexarm_env/tasks/slew.py"},
    "ObservationSpec": {"flexarm_env/tasks/observation.py"},
    "ObservationSpec2": {"flexarm_env/tasks/observation.py"},
    "check_bounds": {"flexarm_env/tasks/observation.py"},
    "DEFAULT_MAX_TORQUES": {"flexarm_env/tasks/reach.py"},
    "DEFAULT_PARAMETERS": {"flexarm_env/tasks/reach.py"},
    "JOINT_ANGLE_BOUND": {"flexarm_env/tasks/reach.py"},
    "REACH_ARMS": {"flexarm_env/tasks/reach.py"},
    "TORQUE_RANGE": {"flexarm_env/tasks/limits.py"},
}


def _sources(*folders):
    for folder in folders:
        yield from sorted((ROOT / folder).rglob("*.py"))


def _imported_modules(tree, package: str):
    """(line, absolute module name) of every import in ``tree`` (a module of ``package``), at any depth,
    with ``from a import b`` also giving ``a.b`` (b may be a module) and ``importlib.import_module("a")``."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module
            yield node.lineno, module
            for alias in node.names:
                yield node.lineno, f"{module}.{alias.name}"
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module":
            if node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
                yield node.lineno, node.args[0].value


def _package_of(path: pathlib.Path) -> str:
    """The package a module's relative imports start from (a package's own ``__init__``: the package)."""
    return ".".join(path.relative_to(ROOT).parts[:-1])


def _within(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def test_the_tasks_layer_imports_without_gymnasium_torch_or_the_envs():
    """In a fresh process with Gymnasium, torch and SB3 unimportable, every module of the tasks layer imports,
    and neither they nor the env layer end up in sys.modules."""
    code = BLOCK + (
        f"import importlib\nfor m in {TASK_MODULES!r}: importlib.import_module(m)\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('gymnasium', 'torch', 'stable_baselines3')"
        " or m.startswith('flexarm_env.envs')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_importing_the_tasks_layer_does_not_import_torch():
    """With everything installed: the package registers its envs (Gymnasium), the tasks layer adds no torch."""
    code = (f"import importlib, sys\nfor m in {TASK_MODULES!r}: importlib.import_module(m)\n"
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_the_tasks_layer_imports_only_numpy_the_model_and_validation():
    allowed = set(sys.stdlib_module_names)
    for path in _sources("flexarm_env/tasks"):
        for line, module in _imported_modules(ast.parse(path.read_text()), _package_of(path)):
            top = module.split(".")[0]
            if top in allowed or top == "__future__":
                continue
            where = f"{path.relative_to(ROOT)}:{line}"
            assert any(_within(module, ok) for ok in TASKS_MAY_IMPORT), f"{where} imports {module}"


def test_no_controller_imports_the_env_layer():
    """controllers/ reads the task constants from flexarm_env.tasks, never from flexarm_env.envs (any import
    form, at any depth: module level or inside a function)."""
    offending = []
    for path in _sources("controllers"):
        for line, module in _imported_modules(ast.parse(path.read_text()), _package_of(path)):
            if _within(module, "flexarm_env.envs"):
                offending.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    assert not offending, "\n".join(offending)


def test_the_controllers_import_without_the_env_layer():
    code = BLOCK + (
        "import controllers, controllers.metrics, controllers.chain, controllers.compare\n"
        "print(sorted(m for m in sys.modules if m.startswith('flexarm_env.envs')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def _module_level_definitions(tree):
    """Names bound at module level by an assignment, a def or a class (also under if / try / with)."""
    body = list(tree.body)
    while body:
        node = body.pop()
        if isinstance(node, (ast.If, ast.Try, ast.With)):
            body += node.body + getattr(node, "orelse", []) + getattr(node, "finalbody", [])
            body += [s for h in getattr(node, "handlers", []) for s in h.body]
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            yield node.name
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            for target in node.targets if isinstance(node, ast.Assign) else [node.target]:
                for n in ast.walk(target):
                    if isinstance(n, ast.Name):
                        yield n.id


def test_each_task_constant_is_defined_once():
    found = {name: set() for name in DEFINED_IN}
    for path in _sources("flexarm_env", "controllers", "agents"):
        for name in set(_module_level_definitions(ast.parse(path.read_text()))) & found.keys():
            found[name].add(path.relative_to(ROOT).as_posix())
    assert found == DEFINED_IN


@pytest.mark.parametrize("old, new, names", [
    ("flexarm_env.envs.task", "flexarm_env.tasks.slew",
     ["DEFAULT_MAX_TORQUE", "DEFAULT_CONTROL_DT", "DEFAULT_HORIZON", "MAX_EPISODE_STEPS", "TIP_BAND",
      "ANGLE_BAND_FRACTION", "MIN_ANGLE_BAND", "ANGLE_SCALE", "RATE_SCALE", "TIP_SCALE", "ANGLE_ERROR_BOUND",
      "RATE_BOUND", "TIP_BOUND", "angle_band"]),
    ("flexarm_env.envs.task", "flexarm_env.tasks.observation", ["ObservationSpec", "check_bounds"]),
    ("flexarm_env.envs.reach_task", "flexarm_env.tasks.observation", ["ObservationSpec2"]),
    ("flexarm_env.envs.config", "flexarm_env.tasks.limits", ["TORQUE_RANGE"]),
])
def test_the_env_modules_still_export_the_task_constants(old, new, names):
    """The old import paths keep working, and name the very objects of the tasks layer."""
    old_module, new_module = importlib.import_module(old), importlib.import_module(new)
    for name in names:
        assert getattr(old_module, name) is getattr(new_module, name), name


# -- no import circle --------------------------------------------------------------------------------------------
def _import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports, at any depth (imports inside functions count: a
    circle held together by them is still a circle)."""
    modules = {}
    for package in ("flexarm_env", "controllers", "agents"):
        for path in (ROOT / package).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path

    def resolve(name: str):
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph = {}
    for module, path in modules.items():
        base = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                edges |= {resolve(a.name) for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                parent = node.module
                if node.level:
                    parent = ".".join(base[: len(base) - node.level + 1] + [node.module or ""]).rstrip(".")
                edges |= {resolve(f"{parent}.{a.name}") if f"{parent}.{a.name}" in modules else resolve(parent)
                          for a in node.names}
        graph[module] = {e for e in edges if e and e != module}
    return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
                on_stack.discard(component[-1])
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_no_import_circle_in_the_packages():
    graph = _import_graph()
    assert "agents.evaluate" in graph["agents.select"]  # the scan sees imports
    assert not _circles(graph), _circles(graph)
    # the scan finds a circle where there is one
    assert "agents.extras" in graph["agents.cli"]
    graph["agents.extras"] = graph["agents.extras"] | {"agents.cli"}
    assert ["agents.cli", "agents.extras"] in _circles(graph)


def test_every_package_says_it_is_typed():
    """PEP 561: py.typed in each package, and shipped with it (pyproject's package data)."""
    text = (ROOT / "pyproject.toml").read_text()
    for package in ("flexarm_env", "controllers", "agents"):
        assert (ROOT / package / "py.typed").is_file()
        assert any(line.startswith(f"{package} = [") and '"py.typed"' in line for line in text.splitlines())

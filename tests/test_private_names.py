"""No module of flexarm reads another module's private names.

A name with one leading underscore is its module's own: an attribute ``obj._name`` of another
object is read only in a module that itself defines ``_name`` (a method or attribute of its own
classes), and no module imports a private module or name of another of flexarm's packages. A
class's own ``self._name`` may come from its base class (the protected API of a base, such as
the batched envs' or the renderers'), and ``_fields`` is a named tuple's public API. Numba's own
private attributes (the cache hook of flexarm_env._jit) are the one exception, listed here.
"""

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("flexarm_env", "controllers", "agents", "benchmarks")
#: (file, attribute): private names of third-party objects that flexarm has to touch.
ALLOWED = {("flexarm_env/_jit.py", "_cache")}
#: Private-looking names that are public APIs (a named tuple's fields).
PUBLIC = {"_fields", "_replace", "_asdict"}


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _defined(tree) -> set[str]:
    """The private names a module defines: functions, classes, attributes assigned on anything."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return {n for n in names if _private(n)}


def _offences(path: pathlib.Path, root: pathlib.Path = ROOT) -> list[str]:
    rel = path.relative_to(root).as_posix()
    package = rel.split("/")[0]
    tree = ast.parse(path.read_text())
    own = _defined(tree)
    found = []
    for node in ast.walk(tree):
        on_self = isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
            and node.value.id in ("self", "cls")
        if isinstance(node, ast.Attribute) and _private(node.attr) and node.attr not in own | PUBLIC \
                and not on_self and (rel, node.attr) not in ALLOWED:
            found.append(f"{rel}:{node.lineno} reads .{node.attr}")
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            parts = node.module.split(".")
            if parts[0] in PACKAGES and parts[0] != package:
                if any(_private(p) for p in parts) or any(_private(a.name) for a in node.names):
                    found.append(f"{rel}:{node.lineno} imports a private name of {node.module}")
    return found


def test_no_module_reads_another_modules_private_names():
    offences = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            offences += _offences(path)
    assert not offences, "\n".join(offences)


def test_the_check_sees_a_private_read_and_a_private_import(tmp_path):
    module = tmp_path / "agents" / "example.py"
    module.parent.mkdir()
    module.write_text("from flexarm_env._jit import cached_njit\n\n\ndef f(sim):\n    return sim._x + sim._own\n\n\n"
                      "class A:\n    def _own(self):\n        return self._base()\n")
    assert sorted(_offences(module, tmp_path)) == ["agents/example.py:1 imports a private name of flexarm_env._jit",
                                                   "agents/example.py:5 reads ._x"]

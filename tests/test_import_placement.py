"""Imports sit at the top of the modules of ``agents/``, but for a reason written next to them.

An import of flexarm's own modules (``agents``, ``controllers``, ``flexarm_env``, or relative) inside
a function is lazy on purpose: the module it imports pulls in an optional dependency (torch and
Stable-Baselines3 for the ``agents.callbacks`` and ``flexarm_env.envs.sb3`` imports) which the
importing module must not need, or it would close an import circle. Each one says why, in a
``# lazy: <reason>`` comment on its line, and there are few of them.
"""

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
OWN_PACKAGES = ("agents", "controllers", "flexarm_env")
#: The imports of flexarm's modules that stay inside functions (all of them: callbacks / the SB3 vec env).
MAX_LAZY = 5


def _imports_in_functions(tree):
    """Each ast.Import / ast.ImportFrom inside a function (a method, a nested function) of ``tree``, once."""
    seen = {}
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    seen.setdefault(id(node), node)
    return sorted(seen.values(), key=lambda n: n.lineno)


def _is_own(node) -> bool:
    if isinstance(node, ast.ImportFrom):
        return node.level > 0 or (node.module or "").split(".")[0] in OWN_PACKAGES
    return any(alias.name.split(".")[0] in OWN_PACKAGES for alias in node.names)


def _lazy_own_imports():
    """(where, source line, reason or None) of every import of a flexarm module inside a function in agents/."""
    found = []
    for path in sorted((ROOT / "agents").rglob("*.py")):
        lines = path.read_text().splitlines()
        for node in _imports_in_functions(ast.parse("\n".join(lines))):
            if not _is_own(node):
                continue
            text = " ".join(lines[node.lineno - 1:node.end_lineno])
            _, marker, reason = text.partition("# lazy:")
            reason = reason.split("#")[0].strip()
            found.append((f"{path.relative_to(ROOT)}:{node.lineno}", lines[node.lineno - 1].strip(),
                          reason if marker and reason else None))
    return found


def test_the_scan_finds_the_imports_inside_functions():
    tree = ast.parse("import os\n\ndef f():\n    from . import a\n    class C:\n        def g(self):\n"
                     "            import flexarm_env.envs\n            import numpy\n    return C\n")
    nodes = _imports_in_functions(tree)
    assert [n.lineno for n in nodes] == [4, 7, 8]
    assert [_is_own(n) for n in nodes] == [True, True, False]
    assert any("agents/train.py" in where for where, _, _ in _lazy_own_imports())


def test_every_import_of_a_flexarm_module_inside_a_function_says_why():
    unexplained = [f"{where}: {line}" for where, line, reason in _lazy_own_imports() if reason is None]
    assert not unexplained, ("imports of flexarm modules inside functions without a '# lazy: <reason>' comment "
                             "(move them to the top of the module, or say why they cannot be there):\n"
                             + "\n".join(unexplained))


def test_few_imports_of_flexarm_modules_stay_inside_functions():
    lazy = _lazy_own_imports()
    assert len(lazy) <= MAX_LAZY, "\n".join(f"{where}: {line}" for where, line, _ in lazy)

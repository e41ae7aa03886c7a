"""No function longer than 80 lines, its docstring left out (the design issue's rule).

A function's length is ``node.end_lineno - node.lineno + 1`` (from ``def`` to its last line,
decorators excluded) less the lines of its docstring: numpydoc docstrings are long by design,
the code is what must stay short. Every function and method of the packages below counts,
nested ones included (as ``outer.inner``, ``Class.method``).
"""

from __future__ import annotations

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
FOLDERS = ("flexarm_env", "controllers", "agents", "benchmarks")
MAX_LINES = 80
#: ``path:function`` allowed to exceed MAX_LINES while it is being split; never add to it, split the
#: function. (agents/sweep/config.py:parse_sweep_config and agents/sweep/ship.py:ship were here until
#: their split landed.)
ALLOWED: set[str] = set()


def code_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """The function's lines without its docstring."""
    lines = node.end_lineno - node.lineno + 1
    first = node.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
        lines -= first.end_lineno - first.lineno + 1
    return lines


def function_lengths(source: str) -> dict[str, int]:
    """{qualified name: code lines} of every function in ``source``."""
    lengths = {}

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lengths[prefix + child.name] = code_lines(child)
                visit(child, prefix + child.name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return lengths


def sources() -> list[pathlib.Path]:
    return sorted(p for folder in FOLDERS for p in (ROOT / folder).rglob("*.py") if "__pycache__" not in p.parts)


def test_the_scan_sees_every_package():
    for folder in FOLDERS:
        assert any(p.relative_to(ROOT).parts[0] == folder for p in sources()), f"no Python file in {folder}/"


def test_code_lines_leave_out_the_docstring():
    source = 'def f(x):\n    """One\n\n    two.\n    """\n    y = x\n    return y\n\n\nclass A:\n    def g(self):\n' \
             '        def h():\n            return 1\n\n        return h\n'
    assert function_lengths(source) == {"f": 3, "A.g": 5, "A.g.h": 2}


def all_lengths() -> dict[str, int]:
    """{``path:function``: code lines} of every function in FOLDERS."""
    lengths = {}
    for path in sources():
        rel = path.relative_to(ROOT).as_posix()
        for name, lines in function_lengths(path.read_text(encoding="utf-8")).items():
            lengths[f"{rel}:{name}"] = lines
    return lengths


def test_no_function_is_longer_than_80_lines():
    long = {k: v for k, v in all_lengths().items() if v > MAX_LINES and k not in ALLOWED}
    assert not long, f"functions longer than {MAX_LINES} lines without their docstring (split them): " + ", ".join(
        f"{k} ({v})" for k, v in sorted(long.items()))


def test_the_allow_list_is_not_stale():
    lengths = all_lengths()
    stale = sorted(k for k in ALLOWED if lengths.get(k, 0) <= MAX_LINES)
    assert not stale, f"split (or gone), remove from ALLOWED: {', '.join(stale)}"

"""Every Python example of the documentation pages runs as written, on its own, and prints what its text claims.

Each ```python block of the top-level pages of ``docs/`` (not ``docs/optimal_control.md``, which
``benchmarks/optimal_control.py`` writes, nor ``docs/sweeps/**``, a sweep's output) runs in a fresh
interpreter (``sys.executable -c``) in a temporary folder, so that a block can use nothing another
block or the test defined, and the files it writes (``flexarm.gif``) land there. Where a block's
comment claims a number, the block prints it and :data:`CLAIMS` checks the printed value to the
digits of the claim; the claim's text must still be in the block, so that the test and the page
cannot drift apart. The fast guard tests say that every block is collected and that none uses a
placeholder (an undefined name such as ``my_system``, or ``...``).
"""

from __future__ import annotations

import ast
import builtins
import importlib.util
import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: Top-level pages whose blocks are generated, not written: not run here.
GENERATED = {"optimal_control.md"}
#: A fenced Python block (unindented ```python ... ```), its source in group 1.
BLOCK = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
#: Any line that opens a Python fence, however written (indented, ```py, ``` python, ```python3).
ANY_PYTHON_FENCE = re.compile(r"^\s*(`{3,}|~{3,})\s*\{?\.?(python3?|py)\b", re.M | re.I)
#: Longest a block may run [s]; the first run of a cold cache compiles numba kernels and solves plans.
TIMEOUT = 900
#: (page, index): modules a block needs beyond the core dependencies (it is skipped without them).
REQUIRES = {
    ("env.md", 0): ("PIL",),  # Pillow writes the GIF
    ("optimal-control.md", 0): ("casadi",),  # the optimal extra: the NLPs of the minimum-time slews
    ("sweeps.md", 0): ("stable_baselines3", "torch"),  # the rl extra: a shipped agent
}


def pages() -> list[pathlib.Path]:
    """The documentation pages whose examples are tested."""
    return [p for p in sorted(DOCS.glob("*.md")) if p.name not in GENERATED]


def blocks(page: pathlib.Path) -> list[str]:
    """The sources of the page's ```python blocks, in order."""
    return BLOCK.findall(page.read_text())


def collected() -> list[tuple[str, int, str]]:
    """(page name, block index, source) of every tested block."""
    return [(page.name, i, source) for page in pages() for i, source in enumerate(blocks(page))]


def numbers(line: str) -> list[float]:
    """The numbers of a printed line, in order (numpy arrays and tuples included)."""
    return [float(x) for x in re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?", line)]


def close(values, expected, tolerance) -> bool:
    return len(values) == len(expected) and all(abs(v - e) <= tolerance for v, e in zip(values, expected))


# -- the claims: (page, index) -> (the claim's text in the block, check of the printed lines) --------
def _random_episode(lines):
    time, tip = map(float, lines[0].split())  # unseeded random actions: at most the 3 s horizon
    assert 0.0 < time <= 3.0 and abs(tip) < 0.25, lines


def _paper_arm(lines):
    assert abs(float(lines[0]) - 5.5e-05) <= 0.05e-05, lines  # two digits
    tip, lam_rows, lam_cols, residual = numbers(lines[1])
    assert 0.0 < tip < 0.25 and (lam_rows, lam_cols) == (2001, 2) and residual < 1e-10, lines


def _custom_system(lines):
    assert close(numbers(lines[0]), [0.7595, -2.2578, 0.3988, -0.1544, 1001, 4], 5e-5), lines


def _chain_controllers(lines):
    assert lines == ["FlexArm-v0 CompositeControl True", "FlexArm2-v0 ChainComposite True"], lines


def _random_target_task(lines):
    single, *batched = numbers(lines[0])
    assert close([single, *batched], [1.4554, 1.4554, 1.2677, 0.8924, 0.6285], 5e-5), lines
    assert single == batched[0] and all(0.5 <= t <= 2.0 for t in batched), lines


def _task_family(lines):
    assert close(numbers(lines[0]), [15, 180, -180, 180, 0.0, 0.3], 1e-9) and "either" in lines[0], lines
    assert close(numbers(lines[1]), [5.1, 32.7, 85.5, 156.5, 2], 1e-9), lines  # rounded to 0.1 Hz
    assert lines[2] == "(8,) (8,)", lines


def _time_optimal(lines):
    assert lines == ["0.49146 s, 5 switches, 97.0 mm", "residual 0.7 um", "0.5447 s"], lines


CLAIMS = {
    ("getting-started.md", 0): ("# [s], [m]", _random_episode),
    ("getting-started.md", 1): ("# 5.5e-05 rad", _paper_arm),
    ("getting-started.md", 2): ("# 0.7595 -2.2578 [ 0.3988 -0.1544] (1001, 4)", _custom_system),
    ("controllers.md", 0): ("# CompositeControl / ChainComposite, True", _chain_controllers),
    ("developer.md", 0): ("# 1.4554 [1.4554 1.2677 0.8924 0.6285], all in [0.5, 2]", _random_target_task),
    ("env.md", 1): ("(5.1, 32.7, 85.5, 156.5 Hz), 2 observed", _task_family),
    ("optimal-control.md", 0): ("# 0.49146 s, 5 switches, 97.0 mm", _time_optimal),
}


@pytest.mark.slow  # about 45 s together from warm caches (numba, the optimal plans), minutes from cold ones
@pytest.mark.parametrize(("page", "index", "source"), collected(), ids=[f"{p}[{i}]" for p, i, _ in collected()])
def test_the_example_runs_on_its_own_and_prints_what_it_claims(page, index, source, tmp_path):
    for module in REQUIRES.get((page, index), ()):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"{page}[{index}] needs {module}, which is not installed (an optional extra)")
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    run = subprocess.run([sys.executable, "-c", source], cwd=tmp_path, capture_output=True, text=True,
                         timeout=TIMEOUT, env=env)
    assert run.returncode == 0, f"{page}[{index}] failed:\n{run.stderr}"
    if (page, index) in CLAIMS:
        _, check = CLAIMS[(page, index)]
        check(run.stdout.splitlines())


# -- fast guards ----------------------------------------------------------------------------------
def test_every_python_block_of_the_pages_is_collected():
    expected = sum(len(ANY_PYTHON_FENCE.findall(page.read_text())) for page in pages())
    assert len(collected()) == expected, "a Python block is fenced in a way BLOCK does not read"
    assert expected >= 12
    assert set(CLAIMS) | set(REQUIRES) <= {(p, i) for p, i, _ in collected()}


def test_every_claim_checked_is_still_written_in_its_block():
    sources = {(p, i): s for p, i, s in collected()}
    for key, (claim, _) in CLAIMS.items():
        assert claim in sources[key], f"{key[0]}[{key[1]}] no longer claims {claim!r}: update CLAIMS"


def undefined_names(source: str) -> set[str]:
    """Names the block reads but neither defines (assignment, import, def, class, argument, loop
    or comprehension target, ``as``) nor gets from builtins: a static check, not scope-exact."""
    tree = ast.parse(source)
    defined, used = set(dir(builtins)), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            (used if isinstance(node.ctx, ast.Load) else defined).add(node.id)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            defined |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defined.add(node.name)
        elif isinstance(node, ast.arg):
            defined.add(node.arg)
        elif isinstance(node, ast.ExceptHandler) and node.name:
            defined.add(node.name)
    return used - defined


def test_no_block_uses_a_placeholder():
    for page, index, source in collected():
        where = f"{page}[{index}]"
        tree = ast.parse(source, filename=where)  # a block that is not Python is not fenced ```python
        assert not undefined_names(source), f"{where} uses undefined {sorted(undefined_names(source))}"
        ellipses = [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Constant) and n.value is Ellipsis]
        assert not ellipses, f"{where} line {ellipses[0]}: '...' stands for code the block does not have"


def test_the_placeholder_check_finds_what_the_old_examples_had():
    assert undefined_names('res = simulate(1.0, system=my_system)') == {"simulate", "my_system"}
    assert undefined_names('import gymnasium as gym\nenv = gym.make("FlexArm-v0")\nf = lambda t: t') == set()

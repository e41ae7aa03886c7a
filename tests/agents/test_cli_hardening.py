"""The flexarm command never shows a traceback for a bad input or a missing optional extra:
one line, naming the argument or the extra to install, and exit status 2; what can run without
the extra runs (figures skipped without matplotlib, time_optimal / nmpc without CasADi)."""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys

import pytest

from agents.cli import main as flexarm
from tests.agents.test_issue9_inputs import one_trial_config

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def error_line(capsys, status: int, command: str) -> str:
    """The one line a refused command printed (on stderr, nothing on stdout)."""
    out, err = capsys.readouterr()
    assert status == 2, (out, err)
    assert "Traceback" not in err and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"flexarm {command}: error: "), err
    return lines[0]


#: A progress line of agents.progress ("flexarm compare:  40 % (fl on mbd-hht), 3 s, ..."): not a message.
PROGRESS = re.compile(r"^flexarm \w+: +\d+ % ")


def said(err: str) -> list[str]:
    """The lines of stderr but the compile notice (printed when the numba cache is cold) and progress lines."""
    return [line for line in err.strip().splitlines()
            if not line.startswith("flexarm: compiling") and not PROGRESS.match(line)]


def block(monkeypatch, *modules):
    """Make ``import module`` fail, as if the extra were not installed (restored after the test)."""
    for module in modules:
        monkeypatch.setitem(sys.modules, module, None)


# -- flexarm evaluate: a policy on the cases of the other arm --------------------------------------------------------


def test_evaluate_a_two_link_controller_on_a_one_link_case_exits_2(tmp_path, capsys):
    status = flexarm(["evaluate", "--controllers", "two_link_pd", "--cases", "nominal", "--out", str(tmp_path / "o")])
    line = error_line(capsys, status, "evaluate")
    assert line == ("flexarm evaluate: error: --cases nominal: no policy given runs these cases; two_link_pd acts on "
                    "the two-link arm, whose cases are two_link, two_link_goals")
    assert not (tmp_path / "o").exists()


def test_evaluate_a_one_link_controller_on_a_two_link_case_exits_2(tmp_path, capsys):
    status = flexarm(["evaluate", "--controllers", "pd", "zvd", "--cases", "two_link", "--out", str(tmp_path / "o")])
    line = error_line(capsys, status, "evaluate")
    assert "pd, zvd act on the one-link arm" in line and "nominal" in line


def test_evaluate_with_no_cases_exits_2(tmp_path, capsys):
    status = flexarm(["evaluate", "--controllers", "pd", "--cases", "--out", str(tmp_path / "o")])
    assert "--cases is empty" in error_line(capsys, status, "evaluate")


def test_evaluate_plans_what_applies_and_says_what_it_skips():
    from agents.evaluate import CASES, plan_cases
    from agents.policies import controller_spec

    one, two = controller_spec("pd"), controller_spec("two_link_pd")
    assert plan_cases([one, two], ["nominal"]) == (
        ["nominal"], ["skipped two_link_pd: it acts on the two-link arm, and --cases has none of its cases "
                      "(two_link, two_link_goals)"])
    assert plan_cases([one, controller_spec("zvd")], ["two_link", "nominal"])[1] == [
        "skipped case two_link: no policy given acts on the two-link arm"]
    run, notes = plan_cases([one], ["nominal", "two_link"])
    assert run == ["nominal"] and notes == ["skipped case two_link: no policy given acts on the two-link arm"]
    # the default cases (all): each policy on its arm's, silently, as before
    run, notes = plan_cases([one, two], list(CASES), explicit=False)
    assert run == [c for c in CASES if not c.startswith("three_link")] and notes == []
    run, notes = plan_cases([one], list(CASES), explicit=False)
    assert "two_link" not in run and "three_link" not in run and notes == []
    three = controller_spec("three_link_pd")
    run, notes = plan_cases([one, three], list(CASES), explicit=False)
    assert run == [c for c in CASES if not c.startswith("two_link")] and notes == []
    assert plan_cases([three], ["nominal", "three_link"]) == (
        ["three_link"], ["skipped case nominal: no policy given acts on the one-link arm"])


def test_evaluate_refuses_address_without_ray(tmp_path, capsys, monkeypatch):
    block(monkeypatch, "ray")
    status = flexarm(["evaluate", "--controllers", "pd", "--cases", "nominal", "--address", "local",
                      "--out", str(tmp_path / "o")])
    assert "pip install 'flexarm[sweep]'" in error_line(capsys, status, "evaluate")


def test_evaluate_only_optimal_controllers_without_casadi_exits_2(tmp_path, capsys, monkeypatch):
    block(monkeypatch, "casadi")
    status = flexarm(["evaluate", "--controllers", "nmpc", "time_optimal", "--cases", "nominal",
                      "--out", str(tmp_path / "o")])
    line = error_line(capsys, status, "evaluate")
    assert line == ("flexarm evaluate: error: --controllers nmpc time_optimal: CasADi is not installed: "
                    "pip install 'flexarm[optimal]'")


@pytest.mark.slow
def test_evaluate_composite_runs_without_matplotlib_and_casadi(tmp_path, capsys, monkeypatch):
    block(monkeypatch, "matplotlib", "casadi")
    out_dir = tmp_path / "o"
    status = flexarm(["evaluate", "--controllers", "composite", "time_optimal", "--cases", "nominal",
                      "--out", str(out_dir)])
    out, err = capsys.readouterr()
    assert status == 0 and "Traceback" not in err, err
    notes = said(err)
    assert [n for n in notes if "optimal" in n] == [
        "flexarm evaluate: skipped time_optimal: CasADi is not installed: pip install 'flexarm[optimal]'"]
    assert [n for n in notes if "plot" in n] == [
        "flexarm evaluate: skipped the figures: matplotlib is not installed: pip install 'flexarm[plot]'"]
    rows = list(csv.DictReader(open(out_dir / "metrics.csv")))
    assert [r["policy"] for r in rows] == ["composite"]
    assert sorted(p.name for p in out_dir.iterdir()) == ["metrics.csv", "summary.md"]
    assert "wrote metrics.csv and summary.md to" in out


# -- flexarm compare: without the optional extras ------------------------------------------------------------------


@pytest.mark.slow
def test_compare_runs_without_matplotlib_and_casadi(tmp_path, capsys, monkeypatch):
    block(monkeypatch, "matplotlib", "casadi")
    out_dir = tmp_path / "o"
    status = flexarm(["compare", "--t-final", "0.5", "--out", str(out_dir)])
    out, err = capsys.readouterr()
    assert status == 0 and "Traceback" not in err, err
    assert said(err) == [
        "flexarm compare: skipped time_optimal, nmpc: CasADi is not installed: pip install 'flexarm[optimal]'",
        "flexarm compare: skipped the figures: matplotlib is not installed: pip install 'flexarm[plot]'"]
    rows = list(csv.DictReader(open(out_dir / "metrics.csv")))
    assert {r["controller"] for r in rows} == {"fl", "composite", "pd", "zv", "zvd"}
    assert len(rows) == 9  # fl and composite on 3 formulations, the other three on MBD-HHT
    assert sorted(p.name for p in out_dir.iterdir()) == ["metrics.csv", "timeseries.csv"]
    assert "wrote metrics.csv and timeseries.csv to" in out


def test_compare_runs_the_same_plan_as_run_comparison_without_the_skipped(monkeypatch):
    """The runs without the optimal baselines: run_comparison's, in its order, less those two;
    an unknown name to skip is refused."""
    from agents import compare
    from controllers import compare as library

    monkeypatch.setattr(library, "make_controller", lambda name, **kw: name)
    monkeypatch.setattr(library, "simulate", lambda controller, *a, **k: f"run of {controller}")
    full, _, _ = library.run_comparison(1.0, 1e-3, 5e-3, 20.0)
    runs, walls, controllers = library.run_comparison(1.0, 1e-3, 5e-3, 20.0, skip=compare.OPTIMAL_CONTROLLERS)
    expected = {k: v for k, v in full.items() if k[0] not in ("time_optimal", "nmpc")}
    assert list(runs.items()) == list(expected.items()) and len(runs) == 9
    assert list(walls) == list(runs) and set(controllers) == {"fl", "composite", "pd", "zv", "zvd"}
    with pytest.raises(ValueError, match="skip names unknown controllers"):
        library.run_comparison(1.0, 1e-3, 5e-3, 20.0, skip=("nmcp",))


def test_compare_two_link_says_it_skips_the_figure(tmp_path, capsys, monkeypatch):
    from agents import compare_chain

    monkeypatch.setattr(compare_chain, "run_chain", lambda env_id: {"x": ("series", "metrics", "name")})
    monkeypatch.setattr(compare_chain, "write_chain_outputs", lambda out, results, arm: [f"{arm}_metrics.csv"])
    monkeypatch.setattr(compare_chain, "format_table", lambda results: "table")
    assert compare_chain.main_chain(tmp_path, "two-link") == 0
    err = capsys.readouterr().err
    assert err.strip() == ("flexarm compare: skipped the figure: matplotlib is not installed: "
                           "pip install 'flexarm[plot]'")


# -- a missing extra anywhere: one line from the dispatcher --------------------------------------------------------


def test_a_missing_extra_mid_command_is_one_line(capsys, monkeypatch):
    import agents.select

    def needs_casadi(argv):
        from controllers.optimal.casadi_import import casadi

        casadi()

    block(monkeypatch, "casadi")
    monkeypatch.setattr(agents.select, "main", needs_casadi)
    line = error_line(capsys, flexarm(["select"]), "select")
    assert line == "flexarm select: error: CasADi is not installed: pip install 'flexarm[optimal]'"


def test_another_import_error_is_not_hidden(monkeypatch):
    import agents.select

    def broken(argv):
        import flexarm_env.no_such_module  # noqa: F401

    monkeypatch.setattr(agents.select, "main", broken)
    with pytest.raises(ImportError):
        flexarm(["select"])


#: A fresh interpreter in which the modules named in argv[1] are not installed: importing one (or a
#: submodule) raises ModuleNotFoundError, and sys.modules never holds them (scipy looks there for torch).
CHILD = """
import sys

class NotInstalled:
    blocked = set(sys.argv[1].split(","))

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in self.blocked:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None

sys.meta_path.insert(0, NotInstalled())
from agents.cli import main
raise SystemExit(main(sys.argv[2:]))
"""


def run_without(modules, *args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CHILD, ",".join(modules), *args], capture_output=True, text=True,
                          cwd=REPO, timeout=300)


def test_evaluate_without_the_rl_extra_names_it(tmp_path):
    """A fresh interpreter without PyYAML (the ``rl`` extra): the import of the command fails, in one line."""
    out = run_without(["yaml"], "evaluate", "--controllers", "composite", "--out", str(tmp_path / "o"))
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert out.stderr.strip() == "flexarm evaluate: error: PyYAML is not installed: pip install 'flexarm[rl]'"


@pytest.mark.slow
def test_compare_needs_no_extra_at_all(tmp_path):
    """``flexarm compare`` on the base install: none of the rl, plot, optimal, sweep packages."""
    blocked = ["yaml", "torch", "stable_baselines3", "tqdm", "rich", "matplotlib", "casadi", "ray", "pandas"]
    out = run_without(blocked, "compare", "--t-final", "0.2", "--out", str(tmp_path / "o"))
    assert out.returncode == 0 and "Traceback" not in out.stderr, out.stderr
    assert "pip install 'flexarm[optimal]'" in out.stderr and "pip install 'flexarm[plot]'" in out.stderr
    assert len(said(out.stderr)) == 2, out.stderr


# -- flexarm sweep --runtime-env ---------------------------------------------------------------------------------


@pytest.fixture
def sweep_config(tmp_path):
    return one_trial_config(tmp_path)


@pytest.mark.parametrize("content, says", [
    (bytes(range(256)) * 4, "is not UTF-8 text"),
    (b"\x00\x01\x02binary", "malformed YAML in --runtime-env"),
    (b"pip: [a, b\nenv_vars: {", "(line"),
    (b'{"pip": ["x"], ', "malformed YAML in --runtime-env"),
    (b"- pip\n- conda\n", "must hold a mapping (a Ray runtime_env), got a list"),
    (b"just some words", "must hold a mapping (a Ray runtime_env), got a str"),
    (b"", "got an empty file"),
    (b"env_vars: {A: 1}", "env_vars must map names to strings"),
    (b"env_vars: [A]", "env_vars must map names to strings"),
    (b"1: x", "its keys must be names"),
    (b"!!python/object:os.system {}", "malformed YAML in --runtime-env"),
    (b"a: &a [x, x]\nb: &b [*a, *a]\nc: &c [*b, *b]\nd: &d [*c, *c]\ne: &e [*d, *d]\nf: &f [*e, *e]\ng: &g [*f, *f]\n"
     b"h: &h [*g, *g]\ni: &i [*h, *h]\nj: &j [*i, *i]\nk: &k [*j, *j]\nl: &l [*k, *k]\nm: &m [*l, *l]\n"
     b"n: &n [*m, *m]\no: &o [*n, *n]\np: &p [*o, *o]\nq: [*p, *p]\n", "an alias bomb"),
], ids=["binary", "control-characters", "bad-yaml", "bad-json", "list", "string", "empty", "env-var-int",
        "env-vars-list", "int-key", "python-tag", "alias-bomb"])
def test_sweep_refuses_a_bad_runtime_env_in_one_line(tmp_path, sweep_config, capsys, content, says):
    bad = tmp_path / "runtime_env.yml"
    bad.write_bytes(content)
    status = flexarm(["sweep", str(sweep_config), "--runtime-env", str(bad), "--dry-run"])
    line = error_line(capsys, status, "sweep")
    assert f"--runtime-env {str(bad)!r}" in line and says in line, line


def test_sweep_refuses_a_runtime_env_that_is_a_folder_or_missing(tmp_path, sweep_config, capsys):
    for path in (tmp_path, tmp_path / "missing.yml"):
        status = flexarm(["sweep", str(sweep_config), "--runtime-env", str(path), "--dry-run"])
        assert f"--runtime-env {str(path)!r}" in error_line(capsys, status, "sweep")


def test_sweep_reads_a_yaml_or_json_runtime_env(tmp_path):
    from agents.sweep.cli import load_runtime_env

    (tmp_path / "env.json").write_text('{"pip": ["rich"], "env_vars": {"A": "1"}}')
    (tmp_path / "env.yml").write_text("pip: [rich]\nenv_vars: {A: '1'}\n")
    for name in ("env.json", "env.yml"):
        assert load_runtime_env(str(tmp_path / name)) == {"pip": ["rich"], "env_vars": {"A": "1"}}

"""The result tables of README.md and docs/*.md are generated: each names a command that
benchmarks/regenerate_docs.py knows (``make numbers``), and its formatter turns that command's
output into a table of the page's form. No command runs here: the outputs are canned samples."""

import importlib.util
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("regenerate_docs", ROOT / "benchmarks" / "regenerate_docs.py")
regenerate_docs = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = regenerate_docs  # its dataclasses look their module up
_spec.loader.exec_module(regenerate_docs)

COMPARE = """\
Step from 0 to 90 degrees, paper's arm, 2 modes, control period 5 ms, |T| <= 20 N m

|   controller |    model | integrator | settle [s] | rise [s] | overshoot [%] | ss error [deg] | peak tip [mm] | \
residual [mm] | peak T [N m] | saturated [s] | int T^2 |   ITAE | dtheta vs Lag [rad] | dq1 vs Lag [%] |
|-------------:|---------:|-----------:|-----------:|---------:|--------------:|---------------:|--------------:|\
--------------:|-------------:|--------------:|--------:|-------:|--------------------:|---------------:|
""" + "".join(
    f"| {name} | mbd | hht | {settle} | 0.6 | 0.00 | 0.0 | {tip} | 0.2 | 20.00 | 0.0 | 45.6 | 0.17 | - | - |\n"
    for name, settle, tip in [("fl", "1.800", "88.216"), ("composite", "1.163", "55.055"), ("pd", "1.800", "88.235"),
                              ("zv", "1.416", "58.901"), ("zvd", "0.735", "49.618"),
                              ("time_optimal", "0.560", "49.918"), ("nmpc", "0.560", "49.895")]) + """
wrote 8 figures, metrics.csv and timeseries.csv to out/compare in 46.3 s
"""

TWO_LINK = """\
FlexArm2-v0: from rest at (0, 0) to (90, 45) degrees, |tau| <= (0.3, 0.1) N m, 8 s

| controller | arm settles [s] | shoulder / elbow settle [s] | overshoot [%] | peak tip link 1 / 2 [mm] | \
peak torque [N m] | return |
|---|---|---|---|---|---|---|
| composite control | 6.92 | 6.92 / 6.40 | 0.0 / 0.0 | 39.6 / 4.4 | 0.300 / 0.100 | -329.8 |

wrote 3 files to out/compare
"""

THREE_LINK = """\
| controller | arm settles [s] | shoulder / elbow / wrist settle [s] | overshoot [%] | \
peak tip link 1 / 2 / 3 [mm] | peak torque [N m] | return |
|---|---|---|---|---|---|---|
| composite control | 8.97 | 8.97 / 6.29 / 7.79 | 0.0 / 1.0 / 0.0 | 26.4 / 11.7 / 1.9 | 0.300 / 0.135 / 0.043 | -622.2 |
"""

ACCURACY = """\
Open-loop comparison of the formulations on the bang-bang slew: ``python benchmarks/bench_accuracy.py``.

|    model | integrator | final angle [deg] | peak tip [mm] | max dtheta [rad] | max dtip / peak [%] | \
max residual phi | wall [s] |
|---------:|-----------:|------------------:|--------------:|-----------------:|--------------------:|\
-----------------:|---------:|
|      mbd |    newmark |           89.6934 |       44.8617 |         4.86e-05 |              0.4484 | \
        6.16e-33 |   0.3470 |
"""

BENCH_ENV = """\
env                                         steps/s  vs Acrobot-v1
FlexArm-v0                                    38364           1.32
FlexArm-v0 {'observation': 'sensors'}         34752           1.20
Pendulum-v1                                   87461           3.01
Acrobot-v1                                    29081           1.00
"""

BENCH_SIMULATOR = """\
case                                             us/step     steps/s  x real time  vs Acrobot
MBD-HHT step, compiled loop (dt = 1 ms)             2.44      409073          409        24.4
MBD-HHT step, one Python call per step              8.97      111473          111         6.6
simulate(), constant torque, per step               2.87      347876          348        20.7
simulate(), torque law every 5 ms, per step         5.49      182064          182        10.8
simulate(), torque(t) every step, per step          5.26      190283          190        11.3
Lagrange-RK45, 2 s bang-bang run / 2000           854.77        1170            1         0.1
Acrobot-v1 step via gym.make (RK4 in Python)       59.54       16794           17         1.0

simulate() / compiled step: constant 1.18x, law every 5 ms 2.25x, torque(t) every step 2.15x (target: at most 3x)
Lagrange-RK45 whole run: 1.710 s for 2 s simulated
"""

BENCH_VECTOR = """\
case                                   N  env-steps/s
FlexArm-v0 batched                    64       100477
FlexArm-v0 batched                   256       124066
FlexArm-v0 batched                  1024       168713
FlexArm-v0 SyncVectorEnv              64        21757
CartPole-v1 vector entry point      1024     10974868
"""

BENCH_CHAIN = """\
env                                          steps/s  vs Acrobot-v1  vs Reacher-v5   (medians over 3 rounds)
FlexArm2-v0                                    25509           1.30           1.29
FlexArm2-v0 {'observation': 'sensors'}         13045           0.63           0.60
FlexArm2Goals-v0                               20544           1.05           1.04
FlexArm3-v0                                    17301           0.77           0.78
Acrobot-v1                                     20660           1.00           0.99
Reacher-v5                                     21872           1.01           1.00
FlexArm2-v0 batched, N = 256 (env-steps/s)     40604           1.95   (1.6x the single env)
FlexArm3-v0 batched, N = 256 (env-steps/s)     36439           1.76   (2.1x the single env)

composite control, first 300 steps         predict [us]  env step [us]   ratio  ratio of totals
FlexArm-v0                                          3.1           23.8    0.13             0.08
"""

#: A canned output of every command of GENERATORS.
SAMPLES = {
    "flexarm compare": COMPARE,
    "flexarm compare --arm two-link": TWO_LINK,
    "flexarm compare --arm three-link": THREE_LINK,
    "python benchmarks/bench_accuracy.py": ACCURACY,
    "python benchmarks/bench_env.py": BENCH_ENV,
    "python benchmarks/bench_simulator.py": BENCH_SIMULATOR,
    "python benchmarks/bench_vector.py": BENCH_VECTOR,
    "python benchmarks/bench_chain.py --repeats 15": BENCH_CHAIN,
}


def blocks():
    return regenerate_docs.check(ROOT)[0]


def test_every_marked_block_names_a_known_command_and_the_markers_balance():
    found, problems = regenerate_docs.check(ROOT)
    assert not problems, "\n".join(problems)
    assert len(found) >= 10  # README's headline table, the controllers', chains', speed and batched pages ...
    assert {b.page.name for b in found} >= {"README.md", "controllers.md", "chains.md", "speed.md"}


def test_the_check_finds_malformed_and_unbalanced_markers(tmp_path):
    (tmp_path / "docs").mkdir()
    begin = "<!-- generated by: {} (regenerate: make numbers) -->"
    (tmp_path / "README.md").write_text("\n".join([
        begin.format("flexarm compare"), "", "| a |", "|---|", "", regenerate_docs.END,  # fine
        begin.format("python benchmarks/no_such.py"), "", "| a |", "", regenerate_docs.END,  # unknown command
        "<!-- generated by: flexarm compare -->",  # malformed
        regenerate_docs.END, regenerate_docs.END,  # one too many
        begin.format("flexarm compare"), "some prose", regenerate_docs.END,  # not a table
        begin.format("flexarm compare"), "| a |",  # never closed
    ]) + "\n")
    found, problems = regenerate_docs.check(tmp_path)
    assert [b.command for b in found] == ["flexarm compare", "python benchmarks/no_such.py", "flexarm compare"]
    text = "\n".join(problems)
    for expected in ("is not in GENERATORS", "malformed marker", "without its opening marker",
                     "something other than one table", "never closed"):
        assert expected in text, text


def test_every_command_has_a_sample_here():
    assert set(SAMPLES) == set(regenerate_docs.GENERATORS)


@pytest.mark.parametrize("block", blocks(), ids=lambda b: f"{b.page.name}:{b.begin + 1}")
def test_the_formatter_gives_the_pages_header_row(block):
    lines = block.page.read_text().splitlines()[block.begin + 1:block.end]
    header = regenerate_docs.cells(next(x for x in lines if x.startswith("|")))
    formatted = regenerate_docs.GENERATORS[block.command].tables[block.table](SAMPLES[block.command])
    rows = formatted.splitlines()
    assert regenerate_docs.cells(rows[0]) == header
    assert all(set(c) <= set("-:") for c in regenerate_docs.cells(rows[1]))
    assert len(rows) > 2 and all(len(regenerate_docs.cells(r)) == len(header) for r in rows[2:])


def test_the_formatters_read_the_numbers():
    headline = regenerate_docs.compare_headline(COMPARE).splitlines()
    assert headline[3] == "| composite control (`composite`) | 1.163 | 55.1 |"
    env = regenerate_docs.bench_env_table(BENCH_ENV).splitlines()
    assert env[2] == "| FlexArm-v0 (5 substeps of the constrained DAE per step) | 38,400 | 1.32 |"
    sim = regenerate_docs.bench_simulator_table(BENCH_SIMULATOR).splitlines()
    assert sim[4] == "| `simulate()`, constant torque, every step recorded | 2.9 | 350 | 1.18x the compiled step |"
    assert sim[7] == "| Lagrange-RK45 (2 s run: 1.71 s) | 855 | 1.2 | 0.07x |"
    chain = regenerate_docs.bench_chain_table(BENCH_CHAIN).splitlines()
    assert chain[2:] == ["| FlexArm2-v0 | 1.30 | 1.29 |", '| FlexArm2-v0, `observation="sensors"` | 0.63 | 0.60 |',
                         "| FlexArm2Goals-v0 | 1.05 | 1.04 |", "| FlexArm3-v0 | 0.77 | 0.78 |",
                         "| FlexArm2-v0 batched, N = 256 | 1.95 | - |", "| FlexArm3-v0 batched, N = 256 | 1.76 | - |"]
    vector = regenerate_docs.bench_vector_table(BENCH_VECTOR).splitlines()
    assert vector[2] == "| FlexArm-v0 batched (`vector_entry_point`) | 64 | 100,000 |"
    assert vector[-1] == "| CartPole-v1 vector entry point (numpy, no DAE) | 1024 | 11,000,000 |"


def test_rewrite_replaces_only_the_table_between_the_markers(tmp_path):
    page = tmp_path / "page.md"
    marker = "<!-- generated by: flexarm compare --arm two-link (regenerate: make numbers) -->"
    page.write_text(f"before\n\n{marker}\n\n| old |\n|---|\n| 1 |\n\n{regenerate_docs.END}\n\nafter\n")
    assert regenerate_docs.rewrite(page, {("flexarm compare --arm two-link", "default"): "| new |\n|---|\n| 2 |"})
    assert page.read_text() == f"before\n\n{marker}\n\n| new |\n|---|\n| 2 |\n\n{regenerate_docs.END}\n\nafter\n"

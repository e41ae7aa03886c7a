"""flexarm sweep: the config refuses bad input before anything starts; the statistics match
scipy and rliable; a tiny sweep runs end to end on Ray, again identically, survives a failing
trial and an interruption; runs are idempotent; rl-zoo3 trains on the project's files."""

import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from agents.config import ConfigError
from agents.sweep import parse_sweep_config
from agents.sweep.config import load_sweep_config
from agents.sweep.engine import check_address
from agents.sweep.stats import aggregate, bootstrap_ci, iqm

ROOT = pathlib.Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "agents" / "sweep" / "configs"
TINY = CONFIGS / "tiny.yml"
FLEXARM = [sys.executable, "-m", "agents.cli"]
BASE = {"name": "t", "algos": ["sac"], "seeds": [0, 1]}
# the slow tests (Ray, subprocesses, compiles) are one xdist group: `make test-slow` runs pytest -n 2
# --dist loadgroup, so they share one worker (and its module fixtures) while the other runs the rest
RAY = pytest.mark.xdist_group("ray")
APART = pytest.mark.xdist_group("apart")  # the two that start their own processes: on the other worker


def _cfg(**kw):
    return parse_sweep_config({**BASE, **kw})


# -- the config: every mistake before any trial ------------------------------------------------
@pytest.mark.parametrize("raw, message", [
    ({**BASE, "seed": [0]}, "unknown key in <config>: 'seed' (did you mean 'seeds'?)"),
    ({**BASE, "algos": ["sac", "dqn"]}, "unknown algorithm 'dqn'"),
    ({**BASE, "algos": []}, "'algos' is empty"),
    ({**BASE, "seeds": []}, "'seeds' is empty"),
    ({**BASE, "seeds": [0, 0]}, "'seeds' repeats a value"),
    ({**BASE, "seeds": [-1]}, "seeds must be integers in [0, 2**32)"),
    ({**BASE, "env_ids": ["FlexArm-v9"]}, "unknown env id 'FlexArm-v9'"),
    ({**BASE, "hyperparams": {"sac": {"learning_rate": {"grid": []}}}}, "the grid is empty"),
    ({**BASE, "hyperparams": {"sac": {"learnin_rate": 0.001}}}, "did you mean 'learning_rate'?"),
    ({**BASE, "hyperparams": {"td3": {"tau": 0.01}}}, "hyperparams for 'td3', which is not in algos"),
    ({**BASE, "hyperparams": {"sac": {"learning_rate": float("nan")}}}, "not a finite number"),
    ({**BASE, "hyperparams": {"sac": {"learning_rate": {"loguniform": [1e-4, 1e-3]}}}}, "is a search distribution"),
    ({**BASE, "hyperparams": {"sac": {"tau": {"grid": [0.01, 0.01]}}}}, "the grid repeats a value"),
    ({**BASE, "env_kwargs": {"tip_weight": {"grid": []}}}, "the grid is empty"),
    ({**BASE, "cases": ["nominal", "windy"]}, "unknown case 'windy'"),
    ({**BASE, "controllers": ["lqg"]}, "unknown controller 'lqg'"),
    ({**BASE, "timesteps": 100, "eval_freq": 500}, "no evaluation"),
    ({**BASE, "name": "../x"}, "plain folder name"),
    ({**BASE, "search": {"num_samples": 4, "metric": "speed"}}, "unknown search metric 'speed'"),
    ({**BASE, "algos": ["sac", "td3"], "search": {"num_samples": 4}}, "one algorithm on one env id"),
    ({**BASE, "search": {"num_samples": 4}, "hyperparams": {"sac": {"tau": {"grid": [0.01, 0.02]}}}},
     "a search samples its values"),
    ({**BASE, "search": {"num_samples": 0}}, "search.num_samples"),
    ({**BASE, "hyperparams": {"sac": {"tau": {"uniform": [0.02, 0.01]}}}, "search": {"num_samples": 2}},
     "low < high"),
])
def test_config_refuses_what_it_cannot_run(raw, message):
    with pytest.raises(ConfigError) as e:
        parse_sweep_config(raw)
    assert message in str(e.value)


def test_grid_expands_algorithms_seeds_and_axes_into_named_runs():
    config = _cfg(algos=["sac", "td3"], seeds=[0, 1, 2], env_ids=["FlexArm-v0", "FlexArmResidual-v0"],
                  hyperparams={"sac": {"learning_rate": {"grid": [0.0003, 0.001]}}}, timesteps=1000, eval_freq=500)
    runs = config.runs()
    assert len(runs) == (2 + 1) * 2 * 3  # sac: 2 learning rates, td3: 1; 2 envs; 3 seeds
    assert len({r.name for r in runs}) == len(runs)
    labels = {r.configuration for r in runs}
    assert "sac scratch learning_rate=0.001" in labels and "td3 residual" in labels
    assert {r.seed for r in runs} == {0, 1, 2}
    # the run name of a configuration does not depend on the other configurations of the sweep
    alone = _cfg(seeds=[1], hyperparams={"sac": {"learning_rate": 0.001}}, timesteps=1000, eval_freq=500).runs()[0]
    assert alone.name in {r.name for r in runs}
    assert "nominal" in config.cases  # the table's metrics are the nominal step's, always evaluated


def test_the_shipped_sweep_configs_are_valid():
    for path in sorted(CONFIGS.glob("*.yml")):
        config = load_sweep_config(path)
        assert config.n_trials() >= 1, path


def test_an_unreachable_address_is_an_error_before_ray_starts():
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match="no Ray cluster answers at"):
        check_address(f"127.0.0.1:{port}")
    assert time.perf_counter() - t0 < 6
    with pytest.raises(ConfigError, match="give host:port"):
        check_address("http://x")
    assert check_address("local") is None and check_address(None) is None


def test_the_cli_refuses_a_bad_config_without_starting_anything(tmp_path, capsys):
    from agents.sweep.cli import main

    bad = tmp_path / "bad.yml"
    bad.write_text(yaml.safe_dump({**BASE, "algos": ["sac", "a2c"]}))
    assert main([str(bad), "--out", str(tmp_path / "out")]) == 2
    assert "unknown algorithm 'a2c'" in capsys.readouterr().err
    assert not (tmp_path / "out" / "t").exists()
    good = tmp_path / "good.yml"
    good.write_text(yaml.safe_dump({**BASE, "timesteps": 100, "eval_freq": 50}))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    assert main([str(good), "--out", str(tmp_path / "out"), "--address", f"127.0.0.1:{port}"]) == 2
    assert "no Ray cluster answers" in capsys.readouterr().err
    assert not (tmp_path / "out" / "t").exists()
    # a hyperparameter SB3 refuses is found by building the model, before Ray
    sb3_bad = tmp_path / "sb3.yml"
    sb3_bad.write_text(yaml.safe_dump({**BASE, "hyperparams": {"sac": {"ent_coef": "sometimes"}}}))
    assert main([str(sb3_bad), "--out", str(tmp_path / "out")]) == 2
    assert "SAC on FlexArm-v0 does not accept" in capsys.readouterr().err
    env_bad = tmp_path / "env.yml"
    env_bad.write_text(yaml.safe_dump({**BASE, "env_kwargs": {"tip_weight": {"grid": [0.5, -1.0]}}}))
    assert main([str(env_bad), "--out", str(tmp_path / "out")]) == 2
    assert "rejects env_kwargs {'tip_weight': -1.0}" in capsys.readouterr().err
    import ray

    assert not ray.is_initialized()


# -- statistics -----------------------------------------------------------------------------
def test_iqm_and_intervals_match_scipy_and_rliable(rng):
    from rliable import metrics
    from scipy.stats import trim_mean

    for n in (1, 2, 3, 4, 5, 8, 13):
        x = rng.normal(size=n)
        assert iqm(x) == pytest.approx(trim_mean(x, 0.25), abs=1e-12)
        assert iqm(x) == pytest.approx(metrics.aggregate_iqm(x.reshape(-1, 1)), abs=1e-12)
    assert iqm([1.0, 2.0, 3.0, np.inf]) == 2.5  # the unsettled seed is trimmed
    assert iqm([1.0, np.inf, np.inf]) == np.inf
    assert bootstrap_ci([3.0], np.median) == (3.0, 3.0)
    # coverage: the 95 % interval of the median of 20 normal draws holds the true median ~95 % of the time
    hits = sum(lo <= 0 <= hi for lo, hi in (bootstrap_ci(rng.normal(size=20), np.median, 500, seed=k)
                                             for k in range(200)))
    assert 0.88 <= hits / 200 <= 0.995
    a = aggregate([1.0, 2.0, 4.0, 8.0])
    assert a == aggregate([1.0, 2.0, 4.0, 8.0])  # reproducible
    assert a["median"] == 3.0 and a["median_lo"] <= 3.0 <= a["median_hi"] and a["iqm_lo"] <= a["iqm"] <= a["iqm_hi"]


def test_the_table_aggregates_over_seeds_and_keeps_failures(tmp_path):
    from agents.sweep.report import format_markdown, table_rows

    def result(seed, settle, tip, ret):
        return {"spec": {"configuration": "sac scratch", "seed": seed, "name": f"r{seed}"},
                "metrics": {"settling_time": settle, "peak_tip_deflection": tip, "return": ret,
                            "settled": np.isfinite(settle), "worst_settling_time": settle},
                "timesteps": 100, "train_wall_time_s": 10.0}

    results = [result(0, 0.7, 0.05, -40.0), result(1, np.inf, 0.09, -80.0), result(2, 0.8, 0.06, -50.0)]
    failed = [{"spec": {"configuration": "td3 scratch", "seed": 0, "name": "x"}, "error": "boom"}]
    controllers = {"composite": {"settling_time": 1.165, "peak_tip_deflection": 0.055, "return": -38.0,
                                 "settled": True, "worst_settling_time": 1.2}}
    rows = {r["configuration"]: r for r in table_rows(results, controllers, failed)}
    sac = rows["sac scratch"]
    assert sac["seeds"] == 3 and sac["settling_time_median"] == 0.8
    assert sac["settled_fraction"] == pytest.approx(2 / 3)
    assert sac["return_iqm"] == pytest.approx(-170.0 / 3)  # trim_mean of 3 values cuts none: the mean
    assert rows["td3 scratch"]["seeds"] == 0 and rows["td3 scratch"]["failed"] == 1
    assert rows["composite"]["kind"] == "controller" and rows["composite"]["settling_time_iqm"] == 1.165
    text = format_markdown(list(rows.values()), ("nominal",), "t")
    assert "| sac scratch | 3 | 0.800 [" in text and "| td3 scratch | 0 (1 failed) |" in text
    assert "| composite | - | 1.165 | 1.165 |" in text


# -- a worker compiles once per node ------------------------------------------------------------
@pytest.mark.slow
@APART
def test_concurrent_workers_compile_the_kernels_once(tmp_path):
    """Two processes warming up into one empty cache folder: one compiles, the other waits and loads."""
    code = ("import json, flexarm_env; from flexarm_env.warmup import warm; "
            "print(json.dumps(warm(['simulate'])))")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-2000:] for o in outs]
    done = sorted((json.loads(o[0].strip().splitlines()[-1]) for o in outs), key=lambda d: -d["compiled"])
    assert done[0]["compiled"] >= 1
    assert done[1]["compiled"] == 0 and done[1]["loaded"] >= 1  # (compiled counts the inlined callees too)
    assert done[1]["waited_s"] > 0.5
    assert not list((tmp_path / "numba").rglob("*.tmp"))


# -- runs are idempotent --------------------------------------------------------------------------
@pytest.mark.slow
@RAY
def test_a_run_is_never_trained_twice_and_an_early_killed_one_restarts(tmp_path):
    from agents.run_folder import RunFolder
    from agents.sweep.trial import RESULT_FILE, run_one

    config = parse_sweep_config({**BASE, "seeds": [0], "timesteps": 128, "eval_freq": 64, "controllers": [],
                                 "hyperparams": {"sac": {"learning_starts": 32, "batch_size": 16,
                                                         "buffer_size": 500, "policy_kwargs": {"net_arch": [8]}}}})
    spec = config.runs()[0]
    first = run_one(spec, tmp_path, log=lambda line: None)
    stamp = (tmp_path / "runs" / spec.name / RESULT_FILE).stat().st_mtime_ns
    again = run_one(spec, tmp_path, log=lambda line: None)
    assert again == json.loads(json.dumps(first))
    assert (tmp_path / "runs" / spec.name / RESULT_FILE).stat().st_mtime_ns == stamp
    assert len(RunFolder(tmp_path / "runs" / spec.name).read_config()["sessions"]) == 1
    # a run killed before its first resume point: set aside (not deleted), trained again
    other = config.run_spec("sac", "FlexArm-v0", 1, spec.hyperparams, {})
    folder = tmp_path / "runs" / other.name
    (folder / "checkpoints").mkdir(parents=True)
    (folder / "config.yml").write_text(yaml.safe_dump({"algo": "sac", "env_id": "FlexArm-v0", "seed": 1,
                                                       "status": "running", "hyperparams": {}, "sessions": []}))
    result = run_one(other, tmp_path, log=lambda line: None)
    assert result["timesteps"] == 128
    assert [p.name.split("-")[0] for p in (tmp_path / "runs" / ".abandoned").iterdir()] == [other.name]


# -- Ray: the tiny sweep end to end, again with a failing trial, and interrupted ----------------


@pytest.fixture(scope="module")
def local_ray():
    """An embedded Ray in this process, shared by the module's in-process tests."""
    import ray

    from agents.sweep.engine import connect

    connect(None)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweeps")
    proc = subprocess.run([*FLEXARM, "sweep", str(TINY), "--out", str(out)], capture_output=True, text=True,
                          timeout=600, cwd=ROOT)
    return out / "tiny", proc


def _metrics_by_run(sweep_dir):
    return {p.parent.name: json.loads(p.read_text())["metrics"]
            for p in (sweep_dir / "runs").glob("*/sweep_result.json")}


@pytest.mark.slow
@RAY
def test_a_tiny_sweep_writes_its_table_and_plots(tiny_sweep):
    sweep_dir, proc = tiny_sweep
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "4 runs finished, 0 failed, 0 trials unfinished" in proc.stdout
    table = (sweep_dir / "results.md").read_text()
    for row in ("| sac scratch | 2 |", "| ppo scratch | 2 |", "| composite | - |"):
        assert row in table
    for name in ("runs.csv", "results.csv", "learning_curves.png", "rliable.png", "rliable.csv", "sweep.yml"):
        assert (sweep_dir / name).is_file(), name
    runs = _metrics_by_run(sweep_dir)
    assert len(runs) == 4
    for name in runs:  # every run is a flexarm train run folder, finished, with its evaluation history
        config = yaml.safe_load((sweep_dir / "runs" / name / "config.yml").read_text())
        assert config["status"] == "finished" and config["seed"] == int(name.rsplit("_s", 1)[1])
        assert (sweep_dir / "runs" / name / "evaluations.npz").is_file()
    # different seeds give different agents
    sac = [m["return"] for n, m in runs.items() if n.startswith("sac")]
    assert sac[0] != sac[1]
    # the folder is never overwritten: the same command again is refused
    again = subprocess.run([*FLEXARM, "sweep", str(TINY), "--out", str(sweep_dir.parent)], capture_output=True,
                           text=True, timeout=120, cwd=ROOT)
    assert again.returncode == 2 and "exists: continue it with --resume" in again.stderr


@pytest.mark.slow
@RAY
def test_the_same_sweep_again_is_identical_and_a_failing_trial_stops_no_other(tiny_sweep, tmp_path, local_ray):
    from agents.sweep.engine import run_sweep
    from agents.sweep.trial import run_trial

    sweep_dir, proc = tiny_sweep
    assert proc.returncode == 0, proc.stderr[-3000:]

    def flaky(trial):  # shipped to the workers by value
        if trial["runs"][0]["name"].startswith("ppo") and trial["runs"][0]["seed"] == 1:
            raise RuntimeError("injected failure of ppo seed 1")
        return run_trial(trial)

    done = run_sweep(TINY, tmp_path, trial_fn=flaky, verbose=0, printer=lambda line: None)
    assert done["finished"] == 3 and done["unfinished"] == 0
    assert [f["spec"]["seed"] for f in done["failed"]] == [1]
    assert "injected failure of ppo seed 1" in done["failed"][0]["error"]
    again = _metrics_by_run(tmp_path / "tiny")
    first = _metrics_by_run(sweep_dir)
    assert len(again) == 3
    for name, metrics in again.items():  # the same seeds: the same results, to the last digit
        assert metrics == first[name], name
    table = (tmp_path / "tiny" / "results.md").read_text()
    assert "| ppo scratch | 1 (1 failed) |" in table
    runs_csv = (tmp_path / "tiny" / "runs.csv").read_text()
    assert "failed" in runs_csv and "injected failure" in runs_csv


INTERRUPTED = {"name": "interrupted", "algos": ["sac"], "seeds": [0, 1, 2], "timesteps": 750, "eval_freq": 50,
               "max_concurrent": 1, "controllers": [],
               "hyperparams": {"sac": {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000,
                                       "policy_kwargs": {"net_arch": [32, 32]}}}}


def _wait_for_a_run_in_training(runs, deadline, skip=()):
    """The name of a run past its first resume point and not finished, other than ``skip``."""
    while time.time() < deadline:
        for p in runs.glob("*/checkpoints/resume_*_steps.zip"):
            run = p.parent.parent
            if run.name not in skip and not (run / "model.zip").exists() and (runs / f".{run.name}.lock").is_file():
                return run.name
        time.sleep(0.05)
    pytest.fail("no run reached its first resume point in time")


@pytest.mark.slow
@APART
def test_a_killed_worker_and_an_interrupted_sweep_lose_nothing_and_rerun_nothing(tmp_path):
    config = tmp_path / "interrupted.yml"
    config.write_text(yaml.safe_dump(INTERRUPTED))
    out = tmp_path / "out"
    runs = out / "interrupted" / "runs"
    proc = subprocess.Popen([*FLEXARM, "sweep", str(config), "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    deadline = time.time() + 300
    try:
        first = _wait_for_a_run_in_training(runs, deadline)
        # 1. the worker of a run in training dies (SIGKILL): Tune retries the trial, which continues the run
        pid = int((runs / f".{first}.lock").read_text().split()[0])
        os.kill(pid, signal.SIGKILL)
        # 2. Ctrl-C while another run trains
        second = _wait_for_a_run_in_training(runs, deadline, skip={first})
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr[-3000:]
    assert "--resume" in stderr
    assert (runs / first / "sweep_result.json").is_file(), "the killed worker's trial was retried to its end"
    done_before = {p.parent.name: p.stat().st_mtime_ns for p in runs.glob("*/sweep_result.json")}
    assert second not in done_before or len(done_before) < 3

    proc = subprocess.run([*FLEXARM, "sweep", str(config), "--out", str(out), "--resume"], capture_output=True,
                          text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "3 runs finished, 0 failed, 0 trials unfinished" in proc.stdout
    results = {p.parent.name: p for p in runs.glob("*/sweep_result.json")}
    assert len(results) == 3
    for name, stamp in done_before.items():  # finished runs were not run again
        assert results[name].stat().st_mtime_ns == stamp
    sessions = {n: yaml.safe_load((runs / n / "config.yml").read_text())["sessions"] for n in results}
    assert len(sessions[first]) == 2 and sessions[first][0]["status"] == "running"  # killed, then continued
    for name in results:  # every run's evaluation history is whole: every 50 steps to 750, once each
        with np.load(runs / name / "evaluations.npz") as h:
            assert list(h["timesteps"]) == list(range(50, 800, 50)), name
        config_ = yaml.safe_load((runs / name / "config.yml").read_text())
        assert config_["status"] == "finished" and config_["timesteps"] == 750


# -- rl-baselines3-zoo trains on the project's hyperparameter files --------------------------------
@pytest.mark.slow
@RAY
def test_rl_zoo3_trains_on_flexarm_and_flexarm_evaluates_its_model(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "rl_zoo3.train", "--algo", "sac", "--env", "FlexArm-v0",
                           "--gym-packages", "flexarm_env", "--conf-file", str(ROOT / "agents/hyperparams/sac.yml"),
                           "-n", "300", "--hyperparams", "learning_starts:100", "buffer_size:1000",
                           "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "3"],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    model = next((tmp_path / "logs" / "sac").glob("FlexArm-v0_*/FlexArm-v0.zip"))
    from agents.evaluate import evaluate
    from agents.policies import agent_spec

    rows, _ = evaluate([agent_spec(model, "sac", "FlexArm-v0")], ["nominal"])  # safe load: nothing unpickled
    assert len(rows) == 1 and np.isfinite(rows[0]["episode_return"])
    # zoo scripts without --gym-packages run through agents.zoo, which registers the envs first
    enjoy = subprocess.run([sys.executable, "-m", "agents.zoo", "enjoy", "--algo", "sac", "--env", "FlexArm-v0",
                            "-f", str(tmp_path / "logs"), "--exp-id", "1", "-n", "50", "--no-render"],
                           capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert enjoy.returncode == 0, enjoy.stderr[-3000:]
    missing = subprocess.run([sys.executable, "-m", "agents.zoo", "no_such_script"], capture_output=True, text=True,
                             timeout=60, cwd=tmp_path)
    assert missing.returncode == 2 and "no module 'rl_zoo3.no_such_script'" in missing.stderr


# -- flexarm evaluate on the same engine -------------------------------------------------------------
@pytest.mark.slow
@RAY
def test_evaluate_on_ray_gives_the_local_results(local_ray):
    from agents.evaluate import TARGETS, evaluate
    from agents.policies import PolicySpec, pretrained_specs

    specs = [PolicySpec("composite", "controller"), PolicySpec("zvd", "controller")]
    specs += [s for s in pretrained_specs() if s.env_id == "FlexArm-v0"][:1]
    assert len(specs) == 3
    local, local_series = evaluate(specs, ["nominal", "targets"])
    remote, remote_series = evaluate(specs, ["nominal", "targets"], address="local")
    assert len(local) == len(remote) == 3 * (1 + len(TARGETS))
    assert remote == local  # every metric, to the last digit, in the same order
    for case in local_series:
        assert list(remote_series[case]) == list(local_series[case])
        for label in local_series[case]:
            assert list(remote_series[case][label]) == list(local_series[case][label])


@pytest.mark.slow
@RAY
def test_an_optuna_search_samples_its_space_and_trains_every_seed(tmp_path, local_ray):
    from agents.sweep.engine import run_sweep

    config = {"name": "search", "algos": ["sac"], "seeds": [0, 1], "timesteps": 64, "eval_freq": 32,
              "controllers": [],
              "hyperparams": {"sac": {"learning_rate": {"loguniform": [1e-4, 1e-3]}, "batch_size": {"choice": [16, 32]},
                                      "learning_starts": 16, "buffer_size": 500, "policy_kwargs": {"net_arch": [8]}}},
              "search": {"algorithm": "optuna", "num_samples": 2, "metric": "return", "mode": "max", "seed": 3}}
    done = run_sweep(config, tmp_path, verbose=0, printer=lambda line: None)
    assert done["finished"] == 4 and not done["failed"] and done["unfinished"] == 0  # 2 samples x 2 seeds
    results = [json.loads(p.read_text()) for p in (tmp_path / "search" / "runs").glob("*/sweep_result.json")]
    rates = {r["spec"]["hyperparams"]["learning_rate"] for r in results}
    assert len(rates) == 2 and all(1e-4 <= lr <= 1e-3 for lr in rates)
    assert sorted(r["spec"]["seed"] for r in results) == [0, 0, 1, 1]
    table = (tmp_path / "search" / "results.md").read_text()
    assert table.count("| sac scratch batch_size=") == 2  # one row per sampled configuration, over its 2 seeds


def test_the_report_is_reproduced_exactly(tmp_path, rng):
    """rliable's bootstrap draws from numpy's global generator: the report seeds it (and restores it)."""
    from agents.sweep.report import write_report

    def rows(ret):
        return [{"case": "nominal", "variant": "90 deg", "episode_return": ret[0], "settling_time": 1.0,
                 "peak_tip_deflection": 0.05, "torque_chatter": 0.0},
                {"case": "targets", "variant": "30 deg", "episode_return": ret[1], "settling_time": 1.0,
                 "peak_tip_deflection": 0.05, "torque_chatter": 0.0}]

    results = []
    for name in ("a", "b"):
        for seed in range(4):
            ret = -rng.uniform(30, 90, size=2)
            results.append({"spec": {"configuration": name, "seed": seed, "name": f"{name}{seed}", "algo": "sac",
                                     "env_id": "FlexArm-v0"},
                            "metrics": {"settling_time": 1.0, "peak_tip_deflection": 0.05, "return": ret[0],
                                        "settled": True, "worst_settling_time": 1.0},
                            "rows": rows(ret), "history": {"timesteps": [10], "results": [ret[0]],
                                                           "settling_time": [1.0], "peak_tip_deflection": [0.05]},
                            "timesteps": 10, "train_wall_time_s": 1.0, "sessions": 1, "host": "h"})
    controllers = {"composite": rows([-38.0, -30.0])}
    state = np.random.get_state()[1].copy()
    texts = []
    for k in range(2):
        out = tmp_path / str(k)
        out.mkdir()
        files = write_report(out, results, [], controllers, ("nominal", "targets"), "t", reps=300)
        assert {f.name for f in files} >= {"results.md", "rliable.csv", "rliable.png", "learning_curves.png"}
        texts.append(((out / "rliable.csv").read_text(), (out / "results.csv").read_text()))
    assert texts[0] == texts[1]
    assert (np.random.get_state()[1] == state).all()  # the caller's global generator is left as it was


def test_a_clusters_workers_get_this_checkout_as_their_working_dir():
    """default_runtime_env ships the repository the driver runs (its pyproject.toml and agents/)."""
    import pathlib

    from agents.ray_cluster import PROJECT_ROOT, default_runtime_env

    assert (PROJECT_ROOT / "pyproject.toml").is_file() and (PROJECT_ROOT / "agents" / "cli.py").is_file()
    assert PROJECT_ROOT == pathlib.Path(__file__).resolve().parents[2]
    env = default_runtime_env({"pip": ["rich"]})
    assert env["working_dir"] == str(PROJECT_ROOT) and ".venv" in env["excludes"] and env["pip"] == ["rich"]

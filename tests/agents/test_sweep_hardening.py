"""flexarm sweep hardening: hostile YAML (alias bombs, deep nesting) is refused at once; every
numeric field has a range, checked before any trial; a failed Ray join leaves no sweep folder;
an interrupted sweep saves a resume point in every running trial and --resume trains nothing twice."""

import contextlib
import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import yaml

from agents.config import ConfigError
from agents.sweep import parse_sweep_config

ROOT = pathlib.Path(__file__).resolve().parents[2]
FLEXARM = [sys.executable, "-m", "agents.cli"]
BASE = {"name": "t", "algos": ["sac"], "seeds": [0, 1]}
TINY_SAC = {"learning_starts": 32, "batch_size": 16, "buffer_size": 2000, "policy_kwargs": {"net_arch": [16, 16]}}


@contextlib.contextmanager
def within(seconds: float):
    """Fail (instead of hanging for minutes) if the block takes longer than ``seconds``."""
    def expired(signum, frame):
        raise TimeoutError(f"took more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    return lines[0]


# -- hostile YAML ---------------------------------------------------------------------------------
BOMB = """\
name: bomb
algos: [sac]
seeds: [0]
env_kwargs:
  a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]
  b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
  c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
  d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]
  e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]
  f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]
  g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]
  h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g]
  i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h]
"""


@pytest.mark.parametrize("text, problem", [
    (BOMB, "aliases"),
    ("name: deep\nalgos: [sac]\nseeds: [0]\nenv_kwargs: {x: " + "[" * 5000 + "]" * 5000 + "}\n", "nest"),
    ("name: deep\nalgos: [sac]\nseeds: [0]\nenv_kwargs:\n" + "".join("  " * (i + 1) + f"k{i}:\n"
                                                                       for i in range(200)) + "  " * 201 + "1\n",
     "nest"),
    ("name: loop\nalgos: [sac]\nseeds: [0]\nenv_kwargs: &x {a: *x}\n", "recursive"),
])
def test_hostile_yaml_is_refused_in_one_line_at_once(tmp_path, capsys, text, problem):
    from agents.sweep.cli import main

    path = tmp_path / "hostile.yml"
    path.write_text(text)
    t0 = time.perf_counter()
    with within(10):
        code = main([str(path), "--out", str(tmp_path / "out"), "--dry-run"])
    assert time.perf_counter() - t0 < 1.0
    assert code == 2
    line = _one_line_error(capsys)
    assert problem in line and "hostile.yml" in line, line
    assert not (tmp_path / "out").exists()


def test_an_oversize_config_file_is_refused(tmp_path):
    from agents.sweep.config import load_sweep_config
    from agents.yaml_files import MAX_CONFIG_BYTES

    path = tmp_path / "big.yml"
    path.write_text(yaml.safe_dump({**BASE, "env_kwargs": {"step_values": [0.5] * (MAX_CONFIG_BYTES // 4)}}))
    with within(10), pytest.raises(ConfigError, match=rf"more than the {MAX_CONFIG_BYTES} bytes"):
        load_sweep_config(path)


def test_a_deep_or_circular_mapping_given_in_python_is_refused():
    deep = {}
    inner = deep
    for _ in range(5000):
        inner["x"] = {}
        inner = inner["x"]
    with within(10), pytest.raises(ConfigError, match="nested more than"):
        parse_sweep_config({**BASE, "env_kwargs": deep})
    loop = {}
    loop["a"] = loop
    with within(10), pytest.raises(ConfigError, match="nested more than"):
        parse_sweep_config({**BASE, "env_kwargs": loop})


# -- every numeric field has a range ---------------------------------------------------------------
SEARCH = {"search": {"num_samples": 2}, "seeds": [0], "hyperparams": {"sac": {"tau": {"uniform": [0.01, 0.02]}}}}


@pytest.mark.parametrize("raw, field, value, allowed", [
    ({"cpus_per_trial": 1e-5}, "cpus_per_trial", "1e-05", "[0.0001, 256]"),
    ({"cpus_per_trial": 0.0}, "cpus_per_trial", "0.0", "[0.0001, 256]"),
    ({"bootstrap_samples": 10**9}, "bootstrap_samples", "1000000000", "[1, 100000]"),
    ({"seeds": list(range(1001))}, "seeds", "1001 seeds", "[1, 1000]"),
    ({"timesteps": 10**12}, "timesteps", "1000000000000", "[1, 1000000000]"),
    ({"eval_freq": 10**12}, "eval_freq", "1000000000000", "[1, 1000000000]"),
    ({"max_concurrent": 10**9}, "max_concurrent", "1000000000", "[1, 10000]"),
    ({"max_failures": 10**6}, "max_failures", "1000000", "[0, 100]"),
    ({"keep_buffers": 10**6}, "keep_buffers", "1000000", "[0, 1000]"),
    ({**SEARCH, "search": {"num_samples": 10**9}}, "search.num_samples", "1000000000", "[1, 10000]"),
    ({**SEARCH, "search": {"num_samples": 2, "seed": -1}}, "search.seed", "-1", "[0, 4294967295]"),
    ({"hyperparams": {"sac": {"policy_kwargs": {"net_arch": [50000, 50000]}}}},
     "hyperparams.sac.policy_kwargs.net_arch", "[50000, 50000]", "at most 10000000 parameters"),
    ({"hyperparams": {"sac": {"policy_kwargs": {"net_arch": [16] * 1000}}}},
     "hyperparams.sac.policy_kwargs.net_arch", "1000 layers", "[0, 64] layers"),
    ({"hyperparams": {"sac": {"policy_kwargs": {"net_arch": [16, 0]}}}},
     "hyperparams.sac.policy_kwargs.net_arch", "0", "[1, 100000]"),
    ({"hyperparams": {"sac": {"policy_kwargs": {"grid": [{"net_arch": [8]},
                                                         {"net_arch": {"pi": [8], "qf": [10**7]}}]}}}},
     "hyperparams.sac.policy_kwargs.net_arch", "10000000", "[1, 100000]"),
    ({"hyperparams": {"sac": {"buffer_size": 10**12}}}, "hyperparams.sac.buffer_size", "1000000000000",
     "[1, 10000000]"),
    ({"hyperparams": {"sac": {"batch_size": {"grid": [64, 10**9]}}}}, "hyperparams.sac.batch_size", "1000000000",
     "[1, 1000000]"),
    ({**SEARCH, "hyperparams": {"sac": {"batch_size": {"randint": [16, 10**10]}}}}, "hyperparams.sac.batch_size",
     "10000000000", "[1, 1000000]"),
    ({"hyperparams": {"sac": {"n_timesteps": 10**13}}}, "hyperparams.sac.n_timesteps", "10000000000000",
     "[1, 1000000000]"),
    ({"hyperparams": {"sac": {"train_freq": [10**12, "step"]}}}, "hyperparams.sac.train_freq", "1000000000000",
     "[1, 1000000000]"),
    ({"env_kwargs": {f"k{i}": {"grid": list(range(10))} for i in range(10)}}, "runs", "20000000000",
     "[1, 10000]"),
    ({"env_kwargs": {"tip_weight": {"grid": [0.1 * k for k in range(1, 1002)]}}}, "env_kwargs.tip_weight",
     "1001 values", "[1, 1000]"),
])
def test_every_numeric_field_is_checked_against_its_range(raw, field, value, allowed):
    with within(10), pytest.raises(ConfigError) as e:
        parse_sweep_config({**BASE, **raw})
    message = str(e.value)
    assert field in message and value in message and allowed in message, message
    assert "\n" not in message


def test_sane_values_at_the_edges_of_the_ranges_are_kept():
    config = parse_sweep_config({**BASE, "cpus_per_trial": 1e-4, "bootstrap_samples": 100_000, "max_failures": 100,
                                 "keep_buffers": 0, "seeds": list(range(1000)), "timesteps": 10**9,
                                 "hyperparams": {"sac": {"policy_kwargs": {"net_arch": {"pi": [256, 256],
                                                                                        "qf": [400, 300]}},
                                                         "buffer_size": 10**7}}})
    assert config.cpus_per_trial == 1e-4 and len(config.seeds) == 1000


def test_the_cli_names_the_field_the_value_and_the_range(tmp_path, capsys):
    from agents.sweep.cli import main

    path = tmp_path / "cpus.yml"
    path.write_text(yaml.safe_dump({**BASE, "cpus_per_trial": 1e-6}))
    assert main([str(path), "--out", str(tmp_path / "out")]) == 2
    line = _one_line_error(capsys)
    assert "cpus_per_trial" in line and "1e-06" in line and "[0.0001, 256]" in line, line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("raw", [{"cases": [["nominal"]]}, {"cases": [{"a": 1}]}, {"controllers": [["zvd"]]},
                                 {"algos": [{"sac": 1}]}, {"env_ids": [["FlexArm-v0"]]}])
def test_wrong_types_in_lists_are_a_config_error(raw):
    with pytest.raises(ConfigError):
        parse_sweep_config({**BASE, **raw})


# -- a failed Ray join leaves no sweep folder -------------------------------------------------------
def test_a_failed_ray_join_leaves_no_sweep_folder(tmp_path, capsys, monkeypatch):
    """Something answers at the address (so the TCP check passes) but Ray cannot join it."""
    import ray

    from agents.sweep import cli, preflight

    calls = []

    def failed_join(*args, **kwargs):
        calls.append(kwargs.get("address"))
        raise ConnectionError("could not connect to the GCS")

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", failed_join)
    monkeypatch.setattr(preflight, "preflight", lambda config: None)  # SB3 models are not the point here
    config = tmp_path / "t.yml"
    config.write_text(yaml.safe_dump({**BASE, "timesteps": 100, "eval_freq": 50}))
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        address = f"127.0.0.1:{server.getsockname()[1]}"
        assert cli.main([str(config), "--out", str(tmp_path / "out"), "--address", address]) == 2
    assert calls == [address]
    line = _one_line_error(capsys)
    assert "cannot join the Ray cluster" in line
    assert not (tmp_path / "out" / "t").exists()
    # and nothing listening at all (127.0.0.1:1): refused before the folder too
    assert cli.main([str(config), "--out", str(tmp_path / "out"), "--address", "127.0.0.1:1"]) == 2
    assert "no Ray cluster answers" in _one_line_error(capsys)
    assert not (tmp_path / "out" / "t").exists()


# -- interrupting a sweep: every running trial saves a resume point ---------------------------------
def test_a_stop_request_reaches_flexarm_trains_own_interrupt_handling(tmp_path):
    """In a trial (the main thread of a Ray worker), the driver's stop request (a file in the
    sweep folder) is a SIGINT to flexarm train's handler, which saves a resume point; outside
    training it is recorded, not a KeyboardInterrupt."""
    from agents.callbacks import Interrupts
    from agents.sweep.trial import STOP_FILE, interruptible

    before = signal.getsignal(signal.SIGINT)
    with interruptible(tmp_path, poll=0.02) as stop:
        os.kill(os.getpid(), signal.SIGINT)  # outside training: no KeyboardInterrupt, the trial will stop
        time.sleep(0.05)
        assert stop.is_set()
    assert signal.getsignal(signal.SIGINT) is before
    with interruptible(tmp_path, poll=0.02) as stop:
        with Interrupts() as interrupts:
            (tmp_path / STOP_FILE).touch()
            deadline = time.monotonic() + 5
            while interrupts.requested is None and time.monotonic() < deadline:
                time.sleep(0.01)
            assert interrupts.requested == signal.SIGINT  # what Ctrl-C does to flexarm train
            time.sleep(0.1)
            assert interrupts.requested == signal.SIGINT  # once: a second SIGINT would abort the clean stop
        assert stop.is_set()


def test_the_driver_asks_the_running_trials_to_stop_and_waits_for_them(tmp_path):
    from agents.sweep.engine import StopTrials
    from agents.sweep.trial import STOP_FILE, run_lock

    runs = tmp_path / "runs"
    runs.mkdir()
    held, release = threading.Event(), threading.Event()

    def trial():  # a trial that takes 0.5 s to save its resume point once asked
        with run_lock(runs, "sac_x_s0", log=lambda line: None):
            held.set()
            while not (tmp_path / STOP_FILE).exists():
                time.sleep(0.01)
            time.sleep(0.5)
            release.set()

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    worker = threading.Thread(target=trial)
    worker.start()
    held.wait(5)
    tune_stopped = []
    previous = signal.signal(signal.SIGUSR1, lambda signum, frame: tune_stopped.append(release.is_set()))
    lines = []
    try:
        with StopTrials(tmp_path, printer=lines.append) as stop, within(10):
            os.kill(os.getpid(), signal.SIGTERM)  # the handler returns once the trial let go of its run
            time.sleep(0.05)
        assert stop.requested == signal.SIGTERM
    finally:
        signal.signal(signal.SIGUSR1, previous)
        worker.join(5)
    assert tune_stopped == [True]  # Tune was told to end only after the trial had saved and let go of its run
    assert (tmp_path / STOP_FILE).is_file()
    assert any("asking every running trial to save a resume point" in line for line in lines)

    # a second signal does not wait: here a run that never lets go
    def second_signal():
        time.sleep(0.2)
        os.kill(os.getpid(), signal.SIGINT)

    with run_lock(runs, "sac_y_s0", log=lambda line: None):
        with StopTrials(tmp_path, printer=lines.append), within(10), pytest.raises(KeyboardInterrupt):
            threading.Thread(target=second_signal).start()
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_an_interrupted_trial_counts_as_unfinished_not_failed():
    from agents.sweep.engine import _collect

    class Result:
        def __init__(self, metrics, error, config):
            self.metrics, self.error, self.config = metrics, error, config

    config = parse_sweep_config({**BASE, "timesteps": 100, "eval_freq": 50})
    a, b = [r.name for r in config.runs()]
    payloads = {r.name: {"runs": [r.to_dict()]} for r in config.runs()}
    grid = [Result({}, RuntimeError(f"ray.exceptions.RayTaskError: SweepInterrupted: {a}: stopped"), {"run": a}),
            Result({}, RuntimeError("boom"), {"run": b})]
    results, failed, unfinished = _collect(grid, config, payloads)
    assert results == [] and unfinished == 1
    assert [f["spec"]["name"] for f in failed] == [b]


@pytest.mark.slow
def test_an_interrupted_trial_continues_from_its_resume_point(tmp_path):
    """The trial body in this process (the main thread, as in a Ray worker): a stop request saves
    a resume point mid-run; run again, the run continues from it (one more session, not a restart)."""
    from agents.run_folder import RunFolder
    from agents.sweep.trial import STOP_FILE, SweepInterrupted, run_trial

    config = parse_sweep_config({**BASE, "seeds": [0], "timesteps": 600, "eval_freq": 50, "controllers": [],
                                 "hyperparams": {"sac": TINY_SAC}})
    spec = config.runs()[0]
    run = tmp_path / "runs" / spec.name
    trial = {"runs": [spec.to_dict()], "sweep_dir": str(tmp_path), "cases": ["nominal"], "evaluate_model": "final",
             "keep_buffers": 1}

    def stop_after_first_evaluations():
        while not (run / "checkpoints" / "rl_model_150_steps.zip").is_file():
            time.sleep(0.01)
        (tmp_path / STOP_FILE).touch()

    threading.Thread(target=stop_after_first_evaluations, daemon=True).start()
    with pytest.raises(SweepInterrupted, match="resume point saved"):
        run_trial(trial)
    first = RunFolder(run).read_config()
    assert first["status"] == "interrupted"
    stopped = first["timesteps"]
    assert 150 <= stopped < 600
    assert RunFolder(run).listed("resume")[-1][0] == stopped  # the resume point of the interruption
    with pytest.raises(SweepInterrupted, match="before the run started"):
        run_trial(trial)  # the stop request stands: nothing starts
    (tmp_path / STOP_FILE).unlink()
    (result,) = run_trial(trial)["runs"]
    sessions = RunFolder(run).read_config()["sessions"]
    assert [s["status"] for s in sessions] == ["interrupted", "finished"]
    assert sessions[1]["from_step"] == stopped and result["timesteps"] == 600
    with np.load(run / "evaluations.npz") as h:
        assert list(h["timesteps"]) == list(range(50, 650, 50))  # every evaluation once: nothing trained twice


INTERRUPT = {"name": "stopped", "algos": ["sac"], "seeds": [0, 1], "timesteps": 1500, "eval_freq": 100,
             "max_concurrent": 1, "controllers": [], "bootstrap_samples": 100, "hyperparams": {"sac": TINY_SAC}}


@pytest.mark.slow
@pytest.mark.xdist_group("apart")
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_to_the_sweep_saves_every_running_trial_and_resume_retrains_nothing(tmp_path, signum):
    config = tmp_path / "stopped.yml"
    config.write_text(yaml.safe_dump(INTERRUPT))
    out = tmp_path / "out"
    runs = out / "stopped" / "runs"
    proc = subprocess.Popen([*FLEXARM, "sweep", str(config), "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        deadline = time.time() + 300
        running = None
        while running is None and time.time() < deadline:  # one run finished, the other mid-training
            finished = [p.parent.name for p in runs.glob("*/sweep_result.json")]
            for p in runs.glob("*/checkpoints/rl_model_300_steps.zip"):
                if finished and p.parent.parent.name not in finished:
                    running = p.parent.parent.name
            time.sleep(0.05)
        assert running is not None, "no run got going in time"
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr[-3000:]
    (done,) = finished
    stamp = (runs / done / "sweep_result.json").stat().st_mtime_ns
    interrupted = yaml.safe_load((runs / running / "config.yml").read_text())
    assert interrupted["status"] == "interrupted", interrupted["sessions"]
    assert "resume point" in stdout and "--resume" in stderr
    stopped = interrupted["timesteps"]
    assert 300 <= stopped < 1500
    assert (runs / running / "checkpoints" / f"resume_{stopped}_steps.zip").is_file()

    again = subprocess.run([*FLEXARM, "sweep", str(config), "--out", str(out), "--resume"], capture_output=True,
                           text=True, timeout=600, cwd=ROOT)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "2 runs finished, 0 failed, 0 trials unfinished" in again.stdout
    assert (runs / done / "sweep_result.json").stat().st_mtime_ns == stamp  # the finished run: not trained again
    assert len(yaml.safe_load((runs / done / "config.yml").read_text())["sessions"]) == 1
    sessions = yaml.safe_load((runs / running / "config.yml").read_text())["sessions"]
    assert [s["status"] for s in sessions] == ["interrupted", "finished"]
    assert sessions[1]["from_step"] == stopped  # continued from its resume point, not restarted
    with np.load(runs / running / "evaluations.npz") as h:
        assert list(h["timesteps"]) == list(range(100, 1600, 100))
    assert json.loads((runs / running / "sweep_result.json").read_text())["timesteps"] == 1500
    assert not list(runs.parent.glob(".stop*"))  # the stop request is gone once the sweep resumed

"""The speed ratios of the README's bars, every case measured in the same run.

    python benchmarks/bench_ratios.py [--seconds 2] [--repeats 5]

This machine's absolute speed drifts (1.5x within an hour), so the bars are ratios of cases
measured side by side: the single FlexArm-v0 against Gymnasium's Acrobot-v1 (bar: at least
1.3x its steps/s), the batched env at N = 1024 against the single env (at least 3.5x its
env-steps/s), and one compiled MBD-HHT step (dt = 1 ms, 2 modes, Newton to tolerance)
against one Acrobot-v1 step (at most 1/15 of it). Pendulum-v1 is a second peer, without a bar.

Each round measures every case once, in turn, for about ``--seconds`` each, with the
measuring functions of the other benchmarks: ``bench_env.steps_per_second`` (``gym.make``,
random actions sampled beforehand; a first, untimed round sizes its step counts),
``bench_vector.rate`` (``vector_entry_point``, autoreset on) and the compiled loop of
``bench_simulator`` (a 2 s bang-bang run of ``MBDArm``). A round's ratios are of that
round's rates; the table gives the medians over ``--repeats`` rounds and their range.
The batched env runs on every core (numba's parallel loop, threads that wait for each
other), so any other process on the machine slows it most: measure on an idle machine (the
load average is printed before and after).
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np
from bench_env import steps_per_second
from bench_vector import rate

import flexarm_env  # noqa: F401  (registers FlexArm-v0)

N_BATCH = 1024
PEERS = ("Acrobot-v1", "Pendulum-v1")
#: (name, numerator, denominator, bar on numerator / denominator) over rates (per second).
RATIOS = (
    ("single FlexArm-v0 / Acrobot-v1", "single", "Acrobot-v1", 1.3),
    (f"batched N={N_BATCH} / single FlexArm-v0", "batched", "single", 3.5),
    ("compiled MBD-HHT step / Acrobot-v1 step, in steps/s (its time <= 1/15)", "compiled", "Acrobot-v1", 15.0),
    ("single FlexArm-v0 / Pendulum-v1", "single", "Pendulum-v1", None),
)
CASES = {
    "single": ("FlexArm-v0, gym.make", "steps/s"),
    "batched": (f"FlexArm-v0 batched, N = {N_BATCH}", "env-steps/s"),
    "Acrobot-v1": ("Acrobot-v1, gym.make", "steps/s"),
    "Pendulum-v1": ("Pendulum-v1, gym.make", "steps/s"),
    "compiled": ("MBD-HHT step, compiled loop (dt = 1 ms)", "steps/s"),
}


def batched(n):
    return gym.make_vec("FlexArm-v0", num_envs=n, vectorization_mode="vector_entry_point")


def compiled_steps_per_second(seconds: float) -> float:
    """Simulator steps per second of the compiled MBD-HHT loop: ``bench_simulator``'s 2 s
    bang-bang run (2000 steps of 1 ms), repeated for about ``seconds``."""
    from flexarm_env.simulation import MBDArm

    arm = MBDArm(dt=1e-3)
    arm.reset()
    arm.step(1.0, 10)  # compile (or load from the cache)
    runs, t0 = 0, time.perf_counter()
    while True:
        arm.reset()
        arm.step(4.66, 500)
        arm.step(-4.66, 500)
        arm.step(0.0, 1000)
        runs += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds:
            return 2000 * runs / elapsed


def measure_round(seconds: float, n_steps: dict) -> dict:
    """One rate per case, measured in turn."""
    return {
        "single": steps_per_second("FlexArm-v0", n_steps["FlexArm-v0"], 1),
        "batched": rate(batched, N_BATCH, seconds, 1),
        **{peer: steps_per_second(peer, n_steps[peer], 1) for peer in PEERS},
        "compiled": compiled_steps_per_second(seconds),
    }


def step_counts(seconds: float) -> dict:
    """Steps of each gym.make env that take about ``seconds`` (an untimed first round, which also warms up)."""
    out = {}
    for env_id in ("FlexArm-v0", *PEERS):
        probe = steps_per_second(env_id, 2000, 1)
        out[env_id] = max(2000, int(probe * seconds))
    return out


def table(rounds: list) -> str:
    rates = {case: np.array([r[case] for r in rounds]) for case in CASES}
    lines = ["| ratio | numerator (median) | denominator (median) | ratio: median [min, max] | bar | meets bar |",
             "|---|---:|---:|---:|---:|---|"]
    for name, num, den, bar in RATIOS:
        ratios = rates[num] / rates[den]  # round by round: each ratio from one round's rates
        med = float(np.median(ratios))
        verdict = "-" if bar is None else ("yes" if med >= bar else "NO")
        lines.append(f"| {name} | {np.median(rates[num]):,.0f} {CASES[num][1]} | {np.median(rates[den]):,.0f} "
                     f"{CASES[den][1]} | {med:.2f} [{ratios.min():.2f}, {ratios.max():.2f}] | "
                     f"{'-' if bar is None else f'>= {bar:g}'} | {verdict} |")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="time per case per round [s] (default 2)")
    parser.add_argument("--repeats", type=int, default=5, help="rounds; medians over them (default 5)")
    args = parser.parse_args(argv)
    if not args.seconds > 0 or args.repeats < 1:
        parser.error("--seconds must be positive and --repeats at least 1")
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} before", flush=True)
    n_steps = step_counts(args.seconds)
    rounds = []
    for k in range(args.repeats):
        r = measure_round(args.seconds, n_steps)
        rounds.append(r)
        print(f"round {k + 1}/{args.repeats}: " + ", ".join(f"{case} {v:,.0f}/s" for case, v in r.items()),
              flush=True)
    compiled_us = 1e6 / np.median([r["compiled"] for r in rounds])
    acrobot_us = 1e6 / np.median([r["Acrobot-v1"] for r in rounds])
    print(f"\nmedians over {args.repeats} rounds of about {args.seconds:g} s per case "
          f"(compiled step {compiled_us:.2f} us, Acrobot-v1 step {acrobot_us:.2f} us; "
          f"load average {os.getloadavg()[0]:.2f} after):\n")
    print(table(rounds))
    return rounds


if __name__ == "__main__":
    main()

"""Env steps per second of FlexArm2-v0 against Acrobot-v1 and Reacher-v5 (MuJoCo), in one run.

    python benchmarks/bench_two_link.py [--steps 5000] [--repeats 5]

As benchmarks/bench_env.py: every env made with ``gym.make``, random actions sampled
beforehand, an episode end resets; the rounds alternate between the envs and each ratio is
taken within a round, then the median over rounds (this machine's speed drifts). Reacher-v5
needs the ``bench`` extra (``pip install 'flexarm[bench]'``: mujoco); without it its row is
skipped. One FlexArm2-v0 step is 5 simulator steps of 2 ms of the 10-coordinate, 4-constraint
multibody DAE (HHT, Newton) and the compiled task.
"""

from __future__ import annotations

import argparse
import importlib.util
import time

import gymnasium as gym
import numpy as np
from bench_env import steps_per_second  # run from benchmarks/ (its folder is on sys.path)

CASES = [("FlexArm2-v0", {}), ("FlexArm2-v0", {"observation": "sensors"}), ("FlexArm2Goals-v0", {}),
         ("Acrobot-v1", {}), ("Reacher-v5", {})]


def batched_rate(num_envs: int, seconds: float = 1.0) -> float:
    """Env-steps per second of the batched FlexArm2-v0 (``vector_entry_point``), zero actions."""
    venv = gym.make_vec("FlexArm2-v0", num_envs=num_envs, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    actions = np.zeros((num_envs, 2), dtype=np.float32)
    venv.step(actions)  # compiled before the clock starts
    t0, steps = time.perf_counter(), 0
    while time.perf_counter() - t0 < seconds:
        venv.step(actions)
        steps += 1
    venv.close()
    return steps * num_envs / (time.perf_counter() - t0)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    cases = [c for c in CASES if c[0] != "Reacher-v5" or importlib.util.find_spec("mujoco") is not None]
    rounds = [[steps_per_second(env_id, args.steps, 1, **kw) for env_id, kw in cases] + [batched_rate(256)]
              for _ in range(args.repeats)]
    rates = np.array(rounds)[:, :-1]  # (repeats, cases)
    batched = np.array(rounds)[:, -1]
    acrobot = rates[:, [c[0] for c in cases].index("Acrobot-v1")]
    reacher = rates[:, -1] if cases[-1][0] == "Reacher-v5" else None
    print(f"{'env':42s} {'steps/s':>9s} {'vs Acrobot-v1':>14s} {'vs Reacher-v5':>14s}   (medians over {args.repeats} "
          f"rounds of {args.steps} steps)")
    for k, (env_id, kw) in enumerate(cases):
        name = env_id + (f" {kw}" if kw else "")
        vs_reacher = f"{np.median(rates[:, k] / reacher):14.2f}" if reacher is not None else f"{'-':>14s}"
        print(f"{name:42s} {np.median(rates[:, k]):9.0f} {np.median(rates[:, k] / acrobot):14.2f} {vs_reacher}")
    single = rates[:, 0]
    print(f"{'FlexArm2-v0 batched, N = 256 (env-steps/s)':42s} {np.median(batched):9.0f} "
          f"{np.median(batched / acrobot):14.2f}   ({np.median(batched / single):.1f}x the single env)")
    return rates


if __name__ == "__main__":
    main()

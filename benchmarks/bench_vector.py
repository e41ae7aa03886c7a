"""Env-steps per second of the batched FlexArm-v0, in one run with its peers.

    python benchmarks/bench_vector.py [--seconds 3] [--repeats 3]

Cases: the batched env (``vector_entry_point``) at N = 64, 256 and 1024; N = 64 single
FlexArm-v0 envs in Gymnasium's SyncVectorEnv; Gymnasium's CartPole-v1 vector entry point
at N = 1024 for scale. Random actions sampled beforehand, autoreset on; medians.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import flexarm_env  # noqa: F401


def rate(make, n, seconds, repeats):
    env = make(n)
    env.reset(seed=0)
    space = env.action_space
    actions = [space.sample() for _ in range(64)]
    for a in actions[:5]:
        env.step(a)
    out = []
    for _ in range(repeats):
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            env.step(actions[steps % len(actions)])
            steps += 1
        out.append(steps * n / (time.perf_counter() - t0))
    env.close()
    return float(np.median(out))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    batched = lambda n: gym.make_vec("FlexArm-v0", num_envs=n, vectorization_mode="vector_entry_point")  # noqa: E731
    sync = lambda n: gym.make_vec("FlexArm-v0", num_envs=n, vectorization_mode="sync")  # noqa: E731
    cartpole = lambda n: gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")  # noqa: E731
    cases = [("FlexArm-v0 batched", batched, 64), ("FlexArm-v0 batched", batched, 256),
             ("FlexArm-v0 batched", batched, 1024), ("FlexArm-v0 SyncVectorEnv", sync, 64),
             ("CartPole-v1 vector entry point", cartpole, 1024)]
    print(f"{'case':34s} {'N':>5s} {'env-steps/s':>12s}")
    rows = []
    for name, make, n in cases:
        r = rate(make, n, args.seconds, args.repeats)
        rows.append((name, n, r))
        print(f"{name:34s} {n:5d} {r:12.0f}")
    return rows


if __name__ == "__main__":
    main()

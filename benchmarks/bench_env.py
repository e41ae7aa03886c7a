"""Env steps per second of FlexArm-v0 against Pendulum-v1 and Acrobot-v1, in one run.

    python benchmarks/bench_env.py [--steps 20000] [--repeats 5]

All three are made with ``gym.make`` (so with the same wrappers: TimeLimit, OrderEnforcing,
PassiveEnvChecker) and stepped with random actions sampled beforehand; an episode end
resets. Medians over repeats; read the ratios, measured side by side.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import flexarm_env  # noqa: F401  (registers FlexArm-v0)


def steps_per_second(env_id: str, n_steps: int, repeats: int, **kwargs) -> float:
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(n_steps)]
    env.reset(seed=0)
    for a in actions[:200]:  # warm up (compiled code, caches)
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    rates = []
    for _ in range(repeats):
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        rates.append(n_steps / (time.perf_counter() - t0))
    env.close()
    return float(np.median(rates))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    cases = [
        ("FlexArm-v0", {}),
        ("FlexArm-v0", {"observation": "sensors"}),
        ("Pendulum-v1", {}),
        ("Acrobot-v1", {}),
    ]
    results = [(env_id, kw, steps_per_second(env_id, args.steps, args.repeats, **kw)) for env_id, kw in cases]
    acrobot = results[-1][2]
    print(f"{'env':40s} {'steps/s':>10s} {'vs Acrobot-v1':>14s}")
    for env_id, kw, rate in results:
        name = env_id + (f" {kw}" if kw else "")
        print(f"{name:40s} {rate:10.0f} {rate / acrobot:14.2f}")
    return results


if __name__ == "__main__":
    main()

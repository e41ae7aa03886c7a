"""Env steps per second of the chain envs (FlexArm2-v0, FlexArm3-v0) against Acrobot-v1 and Reacher-v5, in one run,
and what composite control costs on each arm (FlexArm-v0 too).

    python benchmarks/bench_chain.py [--steps 5000] [--repeats 5]

As benchmarks/bench_env.py: every env made with ``gym.make``, random actions sampled
beforehand, an episode end resets; the rounds alternate between the envs and each ratio is
taken within a round, then the median over rounds (this machine's speed drifts). Reacher-v5
needs the ``bench`` extra (``pip install 'flexarm[bench]'``: mujoco); without it its row is
skipped. One FlexArm2-v0 step is 5 simulator steps of 2 ms of the 10-coordinate, 4-constraint
multibody DAE (HHT, Newton) and the compiled task; one FlexArm3-v0 step the same on 15
coordinates and 6 constraints. The goals: FlexArm2-v0 at least 1x Acrobot-v1, FlexArm3-v0 at
least 0.5x, composite control at most 20 % of its env's step on every arm (the last table: the
median time of the controller's ``predict`` over the first 300 steps of the move against the env's
``step``, measured side by side, and the ratio of their totals, which counts the fast gains the
chains' schedules solve on the way; :func:`controller_cost`). Composite control's ``predict`` is one
compiled call (:mod:`controllers.composite_kernel`); the controller is built, and its kernel loaded,
before the clock starts, as the env is made and reset.
"""

from __future__ import annotations

import argparse
import importlib.util
import time

import gymnasium as gym
import numpy as np
from bench_env import steps_per_second  # run from benchmarks/ (its folder is on sys.path)

import flexarm_env  # noqa: F401
from controllers.registry import make_controller

CHAINS = ("FlexArm2-v0", "FlexArm3-v0")
#: The envs of the composite-control table: the one-link arm and the chains.
COMPOSITE_ENVS = ("FlexArm-v0", *CHAINS)
CASES = [("FlexArm2-v0", {}), ("FlexArm2-v0", {"observation": "sensors"}), ("FlexArm2Goals-v0", {}),
         ("FlexArm3-v0", {}), ("Acrobot-v1", {}), ("Reacher-v5", {})]


def batched_rate(env_id: str, num_envs: int, seconds: float = 1.0) -> float:
    """Env-steps per second of the batched env (``vector_entry_point``), zero actions."""
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    actions = np.zeros((num_envs,) + venv.single_action_space.shape, dtype=np.float32)
    venv.step(actions)  # compiled before the clock starts
    t0, steps = time.perf_counter(), 0
    while time.perf_counter() - t0 < seconds:
        venv.step(actions)
        steps += 1
    venv.close()
    return steps * num_envs / (time.perf_counter() - t0)


def controller_cost(env_id: str, name: str = "composite", steps: int = 300) -> tuple[float, float, float]:
    """(median seconds of the controller's predict, median seconds of the env's step, ratio of their totals)
    over ``steps`` steps from a fresh controller (the total counts the fast gains scheduled on the way)."""
    env = gym.make(env_id)
    controller = make_controller(name, env)
    obs, _ = env.reset(seed=0)
    control, step = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        action, _ = controller.predict(obs)
        t1 = time.perf_counter()
        obs, _, terminated, truncated, _ = env.step(action)
        t2 = time.perf_counter()
        control.append(t1 - t0)
        step.append(t2 - t1)
        if terminated or truncated:
            obs, _ = env.reset()
    return float(np.median(control)), float(np.median(step)), float(np.sum(control) / np.sum(step))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    cases = [c for c in CASES if c[0] != "Reacher-v5" or importlib.util.find_spec("mujoco") is not None]
    rounds = [[steps_per_second(env_id, args.steps, 1, **kw) for env_id, kw in cases]
              + [batched_rate(env_id, 256) for env_id in CHAINS] for _ in range(args.repeats)]
    rates = np.array(rounds)[:, :len(cases)]  # (repeats, cases)
    batched = np.array(rounds)[:, len(cases):]
    acrobot = rates[:, [c[0] for c in cases].index("Acrobot-v1")]
    reacher = rates[:, -1] if cases[-1][0] == "Reacher-v5" else None
    print(f"{'env':42s} {'steps/s':>9s} {'vs Acrobot-v1':>14s} {'vs Reacher-v5':>14s}   (medians over {args.repeats} "
          f"rounds of {args.steps} steps)")
    for k, (env_id, kw) in enumerate(cases):
        name = env_id + (f" {kw}" if kw else "")
        vs_reacher = f"{np.median(rates[:, k] / reacher):14.2f}" if reacher is not None else f"{'-':>14s}"
        print(f"{name:42s} {np.median(rates[:, k]):9.0f} {np.median(rates[:, k] / acrobot):14.2f} {vs_reacher}")
    for j, env_id in enumerate(CHAINS):
        single = rates[:, [c for c, _ in cases].index(env_id)]
        print(f"{env_id + ' batched, N = 256 (env-steps/s)':42s} {np.median(batched[:, j]):9.0f} "
              f"{np.median(batched[:, j] / acrobot):14.2f}   ({np.median(batched[:, j] / single):.1f}x the single env)")
    print(f"\n{'composite control, first 300 steps':42s} {'predict [us]':>12s} {'env step [us]':>14s} {'ratio':>7s} "
          f"{'ratio of totals':>16s}")
    for env_id in COMPOSITE_ENVS:
        control, step, totals = controller_cost(env_id)
        print(f"{env_id:42s} {1e6 * control:12.1f} {1e6 * step:14.1f} {control / step:7.2f} {totals:16.2f}")
    return rates


if __name__ == "__main__":
    main()

"""Speed of the simulator against Gymnasium's Acrobot-v1, measured in one run.

    python benchmarks/bench_simulator.py [--repeats 7]

Prints medians over repeats: one MBD-HHT step (dt = 1 ms, 2 modes, Newton to tolerance)
inside the compiled loop and called from Python one step at a time; simulate() of the MBD
arm for 2 s with a constant torque, a torque law every 5 ms and a torque(t) sampled at every
step (per step, recording included, against the compiled step); the whole 2 s
bang-bang run of the Lagrange model with RK45, and one Acrobot-v1 step through gym.make.
Timings on a shared machine are noisy: read the ratios, measured side by side.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def bang_bang(t, state=None):
    return 4.66 if t < 0.5 else (-4.66 if t < 1.0 else 0.0)


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)

    import gymnasium as gym

    from flexarm_env.simulation import MBDArm, simulate

    arm = MBDArm(dt=1e-3)
    arm.reset()
    arm.step(1.0, 10)  # compile (or load from the cache)

    def mbd_loop():
        arm.reset()
        arm.step(4.66, 500)
        arm.step(-4.66, 500)
        arm.step(0.0, 1000)

    def mbd_calls():
        arm.reset()
        for k in range(2000):
            arm.sim.step((bang_bang(k * 1e-3),), 1)

    def simulate_constant():
        simulate(1.0, 2.0)

    def simulate_law_5ms():
        simulate(bang_bang, 2.0, control_dt=5e-3)

    def simulate_time_function():
        simulate(lambda t: bang_bang(t), 2.0)

    def lagrange_rk45():
        simulate(bang_bang, 2.0, "lagrange", "RK45", 1e-3)

    env = gym.make("Acrobot-v1")
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 3, size=2000)

    def acrobot():
        env.reset(seed=0)
        for a in actions:
            _, _, term, trunc, _ = env.step(int(a))
            if term or trunc:
                env.reset()

    loop = median_time(mbd_loop, args.repeats) / 2000
    calls = median_time(mbd_calls, args.repeats) / 2000
    sim_const = median_time(simulate_constant, args.repeats) / 2000
    sim_law = median_time(simulate_law_5ms, args.repeats) / 2000
    sim_time = median_time(simulate_time_function, args.repeats) / 2000
    lag = median_time(lagrange_rk45, max(3, args.repeats // 2))
    acro = median_time(acrobot, args.repeats) / 2000

    print(f"{'case':46s} {'us/step':>9s} {'steps/s':>11s} {'x real time':>12s} {'vs Acrobot':>11s}")
    rows = [
        ("MBD-HHT step, compiled loop (dt = 1 ms)", loop),
        ("MBD-HHT step, one Python call per step", calls),
        ("simulate(), constant torque, per step", sim_const),
        ("simulate(), torque law every 5 ms, per step", sim_law),
        ("simulate(), torque(t) every step, per step", sim_time),
        ("Lagrange-RK45, 2 s bang-bang run / 2000", lag / 2000),
        ("Acrobot-v1 step via gym.make (RK4 in Python)", acro),
    ]
    for name, t in rows:
        print(f"{name:46s} {t * 1e6:9.2f} {1 / t:11.0f} {1e-3 / t:12.0f} {acro / t:11.1f}")
    print(f"\nsimulate() / compiled step: constant {sim_const / loop:.2f}x, law every 5 ms {sim_law / loop:.2f}x, "
          f"torque(t) every step {sim_time / loop:.2f}x (target: at most 3x)")
    print(f"Lagrange-RK45 whole run: {lag:.3f} s for 2 s simulated")
    return rows


if __name__ == "__main__":
    main()

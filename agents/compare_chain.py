"""``flexarm compare --arm ARM``: joint PD, feedback linearization and composite control on a chain arm.

The arm's env and default task (``--arm two-link``: FlexArm2-v0, from rest at 0, 0 to 90 and
45 degrees, torques at most 0.3 and 0.1 N m, 8 s; ``--arm three-link``: FlexArm3-v0) with each
controller of :mod:`controllers.chain` acting on the state observation. Writes
``<arm>_metrics.csv`` (one row per controller and joint, plus the arm's settling time),
``<arm>_timeseries.csv`` and, with matplotlib (the ``plot`` extra), ``<arm>.png`` (joint
angles, tip deflections and torques), ``<arm>`` the arm's name in file names: ``two_link_metrics.csv``,
``three_link.png`` ...
"""

from __future__ import annotations

import csv
import math
import pathlib
import sys

import gymnasium as gym
import numpy as np

from controllers.chain import DEFAULT_BANDWIDTH
from controllers.metrics import joint_step_metrics
from controllers.registry import controllers_for, make_controller

from .env_ids import ARM_ENV_IDS, arm_of_id, arm_slug, controller_family
from .extras import missing_extra
from .text import plural

__all__ = ["run_chain", "main_chain", "write_chain_outputs", "format_table", "SIMPLEST_FIRST"]

#: The controllers' order in the outputs: simplest first.
SIMPLEST_FIRST = ("pd", "fl", "composite")


def run_chain(env_id: str, **env_kwargs) -> dict:
    """{controller key: (series dict, metrics, controller name)} of one episode of each controller of
    ``env_id``'s arm; the series' ``joints`` are the arm's joint names."""
    out = {}
    keys = controllers_for(controller_family(arm_of_id(env_id)))
    for key in sorted(keys, key=lambda k: (SIMPLEST_FIRST + tuple(keys)).index(k)):
        env = gym.make(env_id, **env_kwargs)
        controller = make_controller(key, env)
        obs, info = env.reset(seed=0)
        rows, rewards = [info], [0.0]
        while True:
            action, _ = controller.predict(obs)
            obs, reward, terminated, truncated, info = env.step(action)
            rows.append(info)
            rewards.append(reward)
            if terminated or truncated:
                break
        series = {name: np.array([r[name] for r in rows]) for name in ("time", "joint_angles", "tip_deflections",
                                                                         "torques")}
        # torques[k] is held over [t[k], t[k+1]): the torque applied after sample k is the next info's
        series["torques"] = np.vstack([series["torques"][1:], series["torques"][-1:]])
        config = env.unwrapped.config
        series["joints"] = tuple(config.params.joints)
        metrics = joint_step_metrics(series["time"], series["joint_angles"], series["tip_deflections"],
                                     series["torques"], config.task.target, config.task.initial,
                                     config.task.max_torque,
                                     rewards=rewards)
        out[key] = (series, metrics, controller.name)
    return out


def _fmt(v, scale=1.0, digits=2):
    return "inf" if not math.isfinite(v) else f"{v * scale:.{digits}f}"


def _joints(results) -> tuple[str, ...]:
    return tuple(next(iter(results.values()))[0]["joints"])


def format_table(results) -> str:
    joints = _joints(results)
    links = " / ".join(str(k + 1) for k in range(len(joints)))
    head = (f"| controller | arm settles [s] | {' / '.join(joints)} settle [s] | overshoot [%] | peak tip link {links} "
            "[mm] | peak torque [N m] | return |")
    lines = [head, "|" + "---|" * 7]

    def each(j, key, scale=1.0, digits=2):
        return " / ".join(_fmt(jm[key], scale, digits) for jm in j)

    for _, (_, m, name) in results.items():
        j = m["joints"]
        lines.append(
            f"| {name} | {_fmt(m['settling_time'])} | {each(j, 'settling_time')} "
            f"| {each(j, 'overshoot', digits=1)} "
            f"| {each(j, 'peak_tip_deflection', 1e3, 1)} "
            f"| {each(j, 'peak_torque', digits=3)} "
            f"| {_fmt(m['episode_return'], digits=1)} |")
    return "\n".join(lines)


def write_chain_outputs(out: pathlib.Path, results, arm: str) -> list[str]:
    """The CSV files (and the figure, with matplotlib) in ``out``, named after ``arm``
    (``two_link_metrics.csv`` ...); returns the names written."""
    stem = arm_slug(arm)
    joints = _joints(results)
    written = []
    with open(out / f"{stem}_metrics.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        names = list(next(iter(results.values()))[1]["joints"][0])
        w.writerow(["controller", "joint", *names, "arm_settling_time", "episode_return"])
        for key, (_, m, _) in results.items():
            for joint, jm in zip(joints, m["joints"], strict=True):
                w.writerow([key, joint, *(jm[n] for n in names), m["settling_time"], m["episode_return"]])
    written.append(f"{stem}_metrics.csv")
    with open(out / f"{stem}_timeseries.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["controller", "t", *(f"{j}_angle" for j in joints),
                    *(f"link{k + 1}_tip" for k in range(len(joints))), *(f"{j}_torque" for j in joints)])
        for key, (s, _, _) in results.items():
            for k in range(len(s["time"])):
                w.writerow([key, s["time"][k], *s["joint_angles"][k], *s["tip_deflections"][k], *s["torques"][k]])
    written.append(f"{stem}_timeseries.csv")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return written
    n = len(joints)
    fig, axes = plt.subplots(3, n, figsize=(5 * n, 8), sharex=True, squeeze=False)
    for s, _, name in results.values():
        for j in range(n):
            axes[0, j].plot(s["time"], np.degrees(s["joint_angles"][:, j]), label=name)
            axes[1, j].plot(s["time"], 1e3 * s["tip_deflections"][:, j], label=name)
            axes[2, j].step(s["time"], s["torques"][:, j], where="post", label=name)
    for j, joint in enumerate(joints):
        axes[0, j].set_ylabel(f"{joint} angle [deg]")
        axes[1, j].set_ylabel(f"link {j + 1} tip [mm]")
        axes[2, j].set_ylabel(f"{joint} torque [N m]")
        axes[2, j].set_xlabel("t [s]")
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(out / f"{stem}.png", dpi=100)
    plt.close(fig)
    written.append(f"{stem}.png")
    return written


def _numbers(values, scale=1.0) -> str:
    return "(" + ", ".join(f"{scale * v:g}" for v in values) + ")"


def main_chain(out: pathlib.Path, arm: str) -> int:
    env_id = ARM_ENV_IDS[arm]
    results = run_chain(env_id)
    files = write_chain_outputs(out, results, arm)
    if f"{arm_slug(arm)}.png" not in files:
        print(f"flexarm compare: skipped the figure: {missing_extra('matplotlib')}", file=sys.stderr)
    task = gym.make(env_id).unwrapped.config.task
    deg = 180 / math.pi
    print(f"{env_id}: from rest at {_numbers(task.initial, deg)} to {_numbers(task.target, deg)} degrees, "
          f"|tau| <= {_numbers(task.max_torque)} N m, {task.horizon:g} s, joint loops critically damped at "
          f"{DEFAULT_BANDWIDTH:g} rad/s; "
          "composite: fast LQR Q = 35 I, R = 8 I\n")
    print(format_table(results))
    print(f"\nwrote {plural(len(files), 'file')} to {out}")
    return 0

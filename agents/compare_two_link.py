"""``flexarm compare --arm two-link``: joint PD, feedback linearization and composite control on FlexArm2-v0.

The env's default task (from rest at 0, 0 to 90 and 45 degrees, torques at most 0.3 and 0.1 N m,
8 s) with each controller of :mod:`controllers.two_link` acting on the state observation.
Writes ``two_link_metrics.csv`` (one row per controller and joint, plus the arm's settling
time), ``two_link_timeseries.csv`` and, with matplotlib (the ``plot`` extra),
``two_link.png`` (joint angles, tip deflections and torques of the three).
"""

from __future__ import annotations

import csv
import math
import pathlib
import sys

import gymnasium as gym
import numpy as np

from controllers.metrics import joint_step_metrics
from controllers.registry import controllers_for, make_controller

from .extras import missing_extra
from .text import plural

__all__ = ["run_two_link", "main_two_link", "JOINTS"]

JOINTS = ("shoulder", "elbow")


def run_two_link(env_id: str = "FlexArm2-v0", **env_kwargs) -> dict:
    """{controller key: (series dict, metrics)} of one episode of each controller."""
    out = {}
    for key in sorted(controllers_for("two-link"), key=("pd", "fl", "composite").index):  # simplest first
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
        metrics = joint_step_metrics(series["time"], series["joint_angles"], series["tip_deflections"],
                                     series["torques"], config.target, config.initial, config.max_torque,
                                     rewards=rewards)
        out[key] = (series, metrics, controller.name)
    return out


def _fmt(v, scale=1.0, digits=2):
    return "inf" if not math.isfinite(v) else f"{v * scale:.{digits}f}"


def format_table(results) -> str:
    head = ("| controller | arm settles [s] | shoulder / elbow settle [s] | overshoot [%] | peak tip link 1 / 2 "
            "[mm] | peak torque [N m] | return |")
    lines = [head, "|" + "---|" * 7]
    for _, (_, m, name) in results.items():
        j = m["joints"]
        lines.append(
            f"| {name} | {_fmt(m['settling_time'])} | {_fmt(j[0]['settling_time'])} / {_fmt(j[1]['settling_time'])} "
            f"| {_fmt(j[0]['overshoot'], digits=1)} / {_fmt(j[1]['overshoot'], digits=1)} "
            f"| {_fmt(j[0]['peak_tip_deflection'], 1e3, 1)} / {_fmt(j[1]['peak_tip_deflection'], 1e3, 1)} "
            f"| {_fmt(j[0]['peak_torque'], digits=3)} / {_fmt(j[1]['peak_torque'], digits=3)} "
            f"| {_fmt(m['episode_return'], digits=1)} |")
    return "\n".join(lines)


def write_two_link_outputs(out: pathlib.Path, results) -> list[str]:
    """The CSV files (and the figure, with matplotlib) in ``out``; returns the names written."""
    written = []
    with open(out / "two_link_metrics.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        names = list(next(iter(results.values()))[1]["joints"][0])
        w.writerow(["controller", "joint", *names, "arm_settling_time", "episode_return"])
        for key, (_, m, _) in results.items():
            for joint, jm in zip(JOINTS, m["joints"], strict=True):
                w.writerow([key, joint, *(jm[n] for n in names), m["settling_time"], m["episode_return"]])
    written.append("two_link_metrics.csv")
    with open(out / "two_link_timeseries.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["controller", "t", "shoulder_angle", "elbow_angle", "link1_tip", "link2_tip", "shoulder_torque",
                    "elbow_torque"])
        for key, (s, _, _) in results.items():
            for k in range(len(s["time"])):
                w.writerow([key, s["time"][k], *s["joint_angles"][k], *s["tip_deflections"][k], *s["torques"][k]])
    written.append("two_link_timeseries.csv")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return written
    fig, axes = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    for s, _, name in results.values():
        for j in range(2):
            axes[0, j].plot(s["time"], np.degrees(s["joint_angles"][:, j]), label=name)
            axes[1, j].plot(s["time"], 1e3 * s["tip_deflections"][:, j], label=name)
            axes[2, j].step(s["time"], s["torques"][:, j], where="post", label=name)
    for j, joint in enumerate(JOINTS):
        axes[0, j].set_ylabel(f"{joint} angle [deg]")
        axes[1, j].set_ylabel(f"link {j + 1} tip [mm]")
        axes[2, j].set_ylabel(f"{joint} torque [N m]")
        axes[2, j].set_xlabel("t [s]")
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(out / "two_link.png", dpi=100)
    plt.close(fig)
    written.append("two_link.png")
    return written


def main_two_link(out: pathlib.Path) -> int:
    results = run_two_link()
    files = write_two_link_outputs(out, results)
    if "two_link.png" not in files:
        print(f"flexarm compare: skipped the figure: {missing_extra('matplotlib')}", file=sys.stderr)
    print("FlexArm2-v0: from rest at (0, 0) to (90, 45) degrees, |tau| <= (0.3, 0.1) N m, 8 s, joint loops "
          "critically damped at 1 rad/s; composite: fast LQR Q = 35 I, R = 8 I\n")
    print(format_table(results))
    print(f"\nwrote {plural(len(files), 'file')} to {out}")
    return 0

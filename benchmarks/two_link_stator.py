"""How the two-link arm's response to a joint-2 torque step converges with link 1's modes,
for no joint-2 stator inertia (the paper's arm) and small ones:
``python benchmarks/two_link_stator.py [--out docs/two_link_stator.md]``.

A 0.1 N m step at the elbow from rest, 0.5 s, HHT at 0.1 ms (link 1's eighth mode, 594 Hz,
is resolved); link 2 keeps its 2 modes. Each run is compared with the 8-mode run of the same
stator inertia: the largest error over the run of the elbow and shoulder angles, link 1's
tip deflection and its tip slope (the stator's turn), each relative to its peak. Without a
stator inertia the torque acts on link 1's bare tip slope and excites every link-1 mode:
the response converges like 1/n. A stator inertia puts a rotary inertia on that slope and
the modes beyond the first few are barely excited.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from flexarm_env.model.arms import TwoLinkParameters
from flexarm_env.model.chain import chain_arm, chain_readouts
from flexarm_env.simulation import simulate

STATOR_INERTIAS = (0.0, 1e-4, 1e-3, 1e-2)  # [kg m^2]
LINK1_MODES = (1, 2, 3, 4, 6)
REFERENCE_MODES = 8
QUANTITIES = ("elbow_angle", "shoulder_angle", "link1_tip_deflection", "link1_tip_slope")
STEP, T_FINAL, DT = 0.1, 0.5, 1e-4  # [N m], [s], [s]


def step_response(stator_inertia: float, link1_modes: int) -> dict:
    """The read-outs of the elbow torque step (plus link 1's tip slope psi^T q_1 [rad])."""
    params = TwoLinkParameters(stator_inertia=stator_inertia, n_modes=(link1_modes, 2))
    system = chain_arm(params)
    readouts = chain_readouts(system)
    modal = system.modal_slice("link1")
    slope = system.point_data("link1", params.link1_length).psi
    readouts["link1_tip_slope"] = lambda t, q, qd: float(slope @ q[modal])
    result = simulate(np.array([0.0, STEP]), T_FINAL, system=system, dt=DT, integrator="hht", readouts=readouts)
    return result.readouts


def convergence_table() -> list[dict]:
    rows = []
    for stator in STATOR_INERTIAS:
        reference = step_response(stator, REFERENCE_MODES)
        for n in LINK1_MODES:
            run = step_response(stator, n)
            row = {"stator_inertia": stator, "link1_modes": n}
            for k in QUANTITIES:
                row[k] = float(np.abs(run[k] - reference[k]).max() / np.abs(reference[k]).max())
            rows.append(row)
    return rows


def markdown(rows: list[dict]) -> str:
    lines = [
        "# The joint-2 stator inertia: convergence of a joint-2 torque step with link 1's modes",
        "",
        "Made by `python benchmarks/two_link_stator.py --out docs/two_link_stator.md`: a "
        f"{STEP} N m elbow step from rest, {T_FINAL} s, HHT at {DT * 1e3:g} ms, link 2 with 2 modes; "
        f"each entry is the largest error over the run against the {REFERENCE_MODES}-mode run of the same "
        "stator inertia, relative to the quantity's peak.",
        "",
        "| stator inertia [kg m^2] | link-1 modes | elbow angle | shoulder angle | link-1 tip deflection "
        "| link-1 tip slope |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['stator_inertia']:g} | {r['link1_modes']} | "
                     + " | ".join(f"{r[k]:.1e}" for k in QUANTITIES) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="also write the table to this markdown file (default: print only)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    text = markdown(convergence_table())
    print(text)
    print(f"({time.perf_counter() - t0:.1f} s)")
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            f.write(text)


if __name__ == "__main__":
    main()

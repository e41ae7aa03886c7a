"""Open-loop comparison of the formulations on the bang-bang slew: ``python benchmarks/bench_accuracy.py``.

+4.66 N m on [0, 0.5) s, -4.66 N m on [0.5, 1.0) s, then zero to 2 s: a slew of about 90
degrees. Every run is compared with the Lagrange model integrated by DOP853 at rtol 1e-12.
It prints the table of the README's validation section (``make demo`` runs
``flexarm compare`` and ``flexarm evaluate`` instead).
"""

from __future__ import annotations

import time

import numpy as np

from flexarm_env.simulation import simulate

RUNS = [
    ("mbd", "newmark", {}),
    ("mbd", "hht", {}),
    ("mbd", "generalized-alpha", {}),
    ("lagrange", "RK45", {}),
    ("lagrange", "DOP853", {"rtol": 1e-10, "atol": 1e-12}),
]


def bang_bang(t, state=None):
    return 4.66 if t < 0.5 else (-4.66 if t < 1.0 else 0.0)


def open_loop_table(dt: float = 1e-3) -> list[dict]:
    ref = simulate(bang_bang, 2.0, "lagrange", "DOP853", dt, rtol=1e-12, atol=1e-14)
    peak = np.abs(ref.tip_deflection).max()
    rows = []
    for model, integrator, options in RUNS:
        t0 = time.perf_counter()
        r = simulate(bang_bang, 2.0, model, integrator, dt, **options)
        wall = time.perf_counter() - t0
        rows.append(
            {
                "model": model,
                "integrator": integrator,
                "final angle [deg]": np.degrees(r.theta[-1]),
                "peak tip [mm]": 1e3 * np.abs(r.tip_deflection).max(),
                "max dtheta [rad]": np.abs(r.theta - ref.theta).max(),
                "max dtip / peak [%]": 100 * np.abs(r.tip_deflection - ref.tip_deflection).max() / peak,
                "max residual phi": np.nan if r.constraint_residual is None else r.constraint_residual.max(),
                "wall [s]": wall,
            }
        )
    return rows


def _cell(v) -> str:
    if isinstance(v, str):
        return v
    if not np.isfinite(v):
        return "-"
    return f"{v:.2e}" if v != 0 and (abs(v) < 1e-2 or abs(v) >= 1e5) else f"{v:.4f}"


def format_table(rows: list[dict]) -> str:
    """Plain-text table with right-aligned columns (also valid Markdown)."""
    keys = list(rows[0])
    cells = [[_cell(row[k]) for k in keys] for row in rows]
    widths = [max(len(k), *(len(c[i]) for c in cells)) for i, k in enumerate(keys)]
    lines = ["| " + " | ".join(k.rjust(w) for k, w in zip(keys, widths)) + " |"]
    lines.append("|" + "|".join("-" * (w + 1) + ":" for w in widths) + "|")
    lines += ["| " + " | ".join(c.rjust(w) for c, w in zip(row, widths)) + " |" for row in cells]
    return "\n".join(lines)


def main() -> None:
    print(__doc__.strip().splitlines()[0])
    print("dt = 1 ms, 2 clamped-mass modes, geometric stiffening on; reference: Lagrange + DOP853, rtol 1e-12\n")
    print(format_table(open_loop_table()))


if __name__ == "__main__":
    main()

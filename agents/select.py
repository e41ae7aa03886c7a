"""``flexarm select RUN_DIR``: rank a run's checkpoints on the nominal step, by the bar.

A checkpoint passes when it settles the nominal step (angle within +-2 %, tip within
+-1 mm, to the end) with a peak tip deflection no larger than composite control's and a
quiet torque (``torque_chatter`` below 1 N m: no step-to-step limit cycle); the passing
ones rank by settling time, the rest after them. The algorithm and env come from
the run's ``config.yml``. This is how the shipped agents were chosen.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import re
import sys

import yaml

from .config import ConfigError
from .evaluate import make_env, rollout
from .policies import PolicySpec

__all__ = ["rank_checkpoints", "main", "MAX_CHATTER"]

MAX_CHATTER = 1.0  # [N m] mean torque change per step over the last second


def _metrics(spec: PolicySpec):
    from controllers.metrics import step_metrics

    env = make_env(spec, {})
    run = rollout(spec.build(env), env, 0)
    env.close()
    return step_metrics(run["t"], run["theta"], run["tip_deflection"], run["torque"], math.pi / 2, 0.0, 20.0,
                        run["rewards"])


def rank_checkpoints(run_dir) -> list[dict]:
    run_dir = pathlib.Path(run_dir)
    config_path = run_dir / "config.yml"
    if not config_path.is_file():
        raise ConfigError(f"{str(run_dir)!r} is not a run folder (no config.yml)")
    config = yaml.safe_load(config_path.read_text())
    ref = _metrics(PolicySpec("composite", "controller"))
    files = sorted((run_dir / "checkpoints").glob("rl_model_*_steps.zip"),
                   key=lambda p: int(re.findall(r"(\d+)_steps", p.name)[0]))
    files += [p for p in (run_dir / "best_model.zip", run_dir / "model.zip") if p.is_file()]
    rows = []
    for path in files:
        m = _metrics(PolicySpec(path.stem, "agent", config["env_id"], config["algo"], str(path)))
        passes = (math.isfinite(m["settling_time"]) and m["peak_tip_deflection"] <= ref["peak_tip_deflection"]
                  and m["torque_chatter"] < MAX_CHATTER)
        rows.append({"checkpoint": str(path), "passes": passes, **m})
    rows.sort(key=lambda r: (not r["passes"], r["settling_time"], -r["episode_return"]))
    return [{"checkpoint": "composite control", "passes": True, **ref}] + rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="flexarm select", description=__doc__.splitlines()[0])
    parser.add_argument("run_dir")
    args = parser.parse_args(argv)
    try:
        rows = rank_checkpoints(args.run_dir)
    except (ConfigError, ValueError) as e:
        print(f"flexarm select: error: {e}", file=sys.stderr)
        return 2
    print(f"{'checkpoint':60s} {'passes':>6s} {'settle [s]':>10s} {'peak tip [mm]':>13s} {'chatter':>8s} {'return':>8s}")
    for r in rows:
        print(f"{r['checkpoint'][-60:]:60s} {str(r['passes']):>6s} {r['settling_time']:10.3f} "
              f"{1e3 * r['peak_tip_deflection']:13.2f} {r['torque_chatter']:8.3f} {r['episode_return']:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

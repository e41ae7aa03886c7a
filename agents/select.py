"""flexarm select RUN_DIR: rank a training run's checkpoints on the nominal step, by the bar.

The bar: a checkpoint passes (the "passes" column) when, on the nominal step (0 to 90
degrees, 0.1 kg payload, one deterministic episode), it settles (angle within +-2 % of the
step and tip within +-1 mm, from then to the end of the episode), its peak tip deflection is
no larger than composite control's (the paper's controller, the first row), and its torque
is quiet (torque_chatter, the mean step-to-step torque change over the last second, below
1 N m: no limit cycle). Passing checkpoints rank by settling time, the rest after them by
settling time and return. "chatter (ep)" is the same torque change over the whole episode.
The algorithm and env come from the run's config.yml; every file is loaded without running
code from it (agents.model_files) unless --trust-model-file. This is how the shipped agents
were chosen.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys

from controllers.metrics import step_metrics
from flexarm_env.tasks.slew import DEFAULT_MAX_TORQUE

from .config import ALGOS, ConfigError
from .env_ids import ENV_IDS
from .evaluate import rollout
from .policies import PolicySpec, make_env
from .run_folder import RunFolder

__all__ = ["rank_checkpoints", "main", "MAX_CHATTER"]

MAX_CHATTER = 1.0  # [N m] mean torque change per step over the last second


def _metrics(spec: PolicySpec):
    env = make_env(spec, {})
    run = rollout(spec.build(env), env, 0)
    env.close()
    return step_metrics(run["t"], run["theta"], run["tip_deflection"], run["torque"], math.pi / 2, 0.0,
                        DEFAULT_MAX_TORQUE, run["rewards"])


def rank_checkpoints(run_dir, trust_model_file: bool = False) -> list[dict]:
    run_dir = pathlib.Path(run_dir)
    config_path = run_dir / "config.yml"
    if not config_path.is_file():
        raise ConfigError(f"{str(run_dir)!r} is not a run folder (no config.yml)")
    config = RunFolder(run_dir).read_config()
    if config["env_id"] not in ENV_IDS or config["algo"] not in ALGOS:
        raise ConfigError(f"{str(config_path)!r}: env_id {config['env_id']!r} / algo {config['algo']!r} unknown "
                          f"(env ids: {', '.join(ENV_IDS)}; algos: {', '.join(ALGOS)})")
    ref = _metrics(PolicySpec("composite", "controller"))
    files = [p for _, p in RunFolder(run_dir).listed("rl_model")]
    files += [p for p in (run_dir / "best_model.zip", run_dir / "model.zip") if p.is_file()]
    rows = []
    for path in files:
        spec = PolicySpec(path.stem, "agent", config["env_id"], config["algo"], str(path), trust_model_file)
        try:
            m = _metrics(spec)
        except ConfigError as e:  # one unreadable checkpoint does not hide the others
            print(f"flexarm select: skipped {path}: {e}", file=sys.stderr)
            continue
        passes = (math.isfinite(m["settling_time"]) and m["peak_tip_deflection"] <= ref["peak_tip_deflection"]
                  and m["torque_chatter"] < MAX_CHATTER)
        rows.append({"checkpoint": str(path), "passes": passes, **m})
    rows.sort(key=lambda r: (not r["passes"], r["settling_time"], -r["episode_return"]))
    return [{"checkpoint": "composite control", "passes": True, **ref}] + rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="flexarm select", description=__doc__.split("\n\n")[0],
                                     epilog=__doc__.split("\n\n", 1)[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", help="a run folder written by flexarm train")
    parser.add_argument("--trust-model-file", action="store_true",
                        help="load checkpoints with SB3's full loader, which runs code in them (default: safe load)")
    args = parser.parse_args(argv)
    try:
        rows = rank_checkpoints(args.run_dir, args.trust_model_file)
    except (ConfigError, ValueError) as e:
        print(f"flexarm select: error: {e}", file=sys.stderr)
        return 2
    print(f"{'checkpoint':60s} {'passes':>6s} {'settle [s]':>10s} {'peak tip [mm]':>13s} {'chatter':>8s} "
          f"{'chatter (ep)':>12s} {'return':>8s}")
    for r in rows:
        print(f"{r['checkpoint'][-60:]:60s} {r['passes']!s:>6s} {r['settling_time']:10.3f} "
              f"{1e3 * r['peak_tip_deflection']:13.2f} {r['torque_chatter']:8.3f} "
              f"{r.get('torque_chatter_episode', float('nan')):12.3f} {r['episode_return']:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

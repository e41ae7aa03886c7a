"""flexarm ship: one agent per family of a finished sweep, chosen by a rule fixed in advance.

    flexarm ship SWEEP_DIR [--rule median-return] [--out agents/pretrained] [--prefix NAME]
                 [--configurations "sac residual" ...]

A *family* is a sweep configuration (an algorithm, an env and its settings) over its seeds.
Picking the best seed after the fact reports the luckiest run as if it were the method's; the
rule here is the opposite, fixed before the sweep ran:

* ``median-return``: the run whose final model's nominal-step return is the median over the
  family's seeds (the lower median for an even count; ties by seed). It is the typical seed,
  so the shipped agent behaves as the table's medians say.

For each family the chosen run's final model is exported without its optimizer state
(:func:`agents.policies.export_for_shipping`), refused above :data:`MAX_SIZE`, and described by
a model card ``<name>.md`` next to it (env id and kwargs, hyperparameters, how it was trained,
seed, budget, wall time, the evaluation table, the family's numbers over seeds); the manifest
``manifest.yml`` gains (or updates) its entry. A sweep folder is untrusted input: every file
read is parsed as data (JSON, YAML), never unpickled, and checked.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

import yaml

from ..cli import plural
from ..config import ConfigError
from ..policies import PRETRAINED_DIR, export_for_shipping, load_manifest
from ..run_folder import atomic_write
from .report import format_number

__all__ = ["RULES", "MAX_SIZE", "choose", "ship", "main"]

#: Shipped zips stay below this [bytes].
MAX_SIZE = 5 * 1024 * 1024
RULES = ("median-return",)


def _results(sweep_dir: pathlib.Path) -> list[dict]:
    out = []
    for path in sorted((sweep_dir / "runs").glob("*/sweep_result.json")):
        try:
            data = json.loads(path.read_text())
            spec, metrics = data["spec"], data["metrics"]
            name, configuration, seed = spec["name"], spec["configuration"], int(spec["seed"])
            float(metrics["return"])
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ConfigError(f"{str(path)!r} is not a sweep result ({type(e).__name__}: {e})") from None
        if path.parent.name != name:
            raise ConfigError(f"{str(path)!r} records the run {name!r}, not {path.parent.name!r}")
        out.append({**data, "path": path.parent, "configuration": configuration, "seed": seed})
    if not out:
        raise ConfigError(f"{str(sweep_dir)!r} holds no finished run (runs/*/sweep_result.json)")
    return out


def choose(runs: list[dict], rule: str = "median-return") -> dict:
    """The run of one family that ``rule`` ships (see the module docstring)."""
    if rule not in RULES:
        raise ConfigError(f"unknown rule {rule!r}; use one of {', '.join(RULES)}")
    ranked = sorted(runs, key=lambda r: (float(r["metrics"]["return"]), r["seed"]))
    return ranked[(len(ranked) - 1) // 2]


def _num(v, digits=3, scale=1.0):
    return format_number(scale * float(v), digits)


def _card(name: str, run: dict, family: list[dict], config: dict, sweep: dict, rule: str, file: str) -> str:
    m = run["metrics"]
    seeds = sorted(r["seed"] for r in family)
    lines = [
        f"# Model card: {name}", "",
        f"`{file}`: {config['algo'].upper()} on `{config['env_id']}`, seed {run['seed']}, the run "
        f"`{run['path'].name}` of the sweep `{sweep.get('name')}`; chosen by the rule `{rule}` (fixed before the "
        f"sweep: the seed whose nominal-step return is the median of its family's {plural(len(family), 'seed')} "
        f"{seeds}, not the best one).", "",
        "## Environment", "",
        f"- env id: `{config['env_id']}`",
        "- env kwargs (training):", "", "```yaml", yaml.safe_dump(config.get("env_kwargs") or {},
                                                                    sort_keys=False).rstrip(), "```", "",
        "## Training", "",
        f"- command: `flexarm sweep agents/sweep/configs/{sweep.get('name')}.yml` (its run `{run['path'].name}`; "
        "every run is `flexarm train`'s code)",
        f"- budget: {run.get('timesteps')} environment steps, evaluated every {sweep.get('eval_freq')}",
        f"- wall time: {_num(run.get('train_wall_time_s') or math.nan, 0)} s training on one CPU core "
        f"(torch one thread), host {run.get('host')}",
        f"- model evaluated and shipped: the {run.get('evaluated', 'final')} model (optimizer state dropped)", "",
        "Hyperparameters:", "", "```yaml", yaml.safe_dump(config.get("hyperparams") or {}, sort_keys=False).rstrip(),
        "```", "",
        "## Evaluation (`flexarm evaluate`'s cases, deterministic)", "",
        "| case | variant | settle [s] | peak tip [mm] | overshoot [%] | chatter, episode [N m] | return |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in run.get("rows", []):
        lines.append(f"| {r['case']} | {r['variant']} | {_num(r['settling_time'])} | "
                     f"{_num(r['peak_tip_deflection'], 1, 1e3)} | {_num(r.get('overshoot', math.nan), 2)} | "
                     f"{_num(r.get('torque_chatter_episode', math.nan))} | {_num(r['episode_return'], 2)} |")
    lines += ["", "## Its family over seeds", "",
              "| seed | nominal settle [s] | peak tip [mm] | worst settle, task [s] | unmodelled chatter [N m] | "
              "return |", "|---:|---:|---:|---:|---:|---:|"]
    for r in sorted(family, key=lambda r: r["seed"]):
        f = r["metrics"]
        mark = " (shipped)" if r is run else ""
        lines.append(f"| {r['seed']}{mark} | {_num(f['settling_time'])} | {_num(f['peak_tip_deflection'], 1, 1e3)} | "
                     f"{_num(f.get('worst_task_settling_time', math.nan))} | "
                     f"{_num(f.get('unmodelled_chatter', math.nan))} | {_num(f['return'], 2)} |")
    lines += ["", f"Shipped seed: nominal step {_num(m['settling_time'])} s, peak tip "
                  f"{_num(m['peak_tip_deflection'], 1, 1e3)} mm, return {_num(m['return'], 2)}.", ""]
    return "\n".join(lines)


def ship(sweep_dir, out=PRETRAINED_DIR, rule: str = "median-return", prefix: str | None = None,
         configurations=None, printer=print) -> list[dict]:
    """Export one agent per family of ``sweep_dir`` into ``out``; returns the manifest entries written."""
    sweep_dir, out = pathlib.Path(sweep_dir), pathlib.Path(out)
    try:
        sweep = yaml.safe_load((sweep_dir / "sweep.yml").read_text())
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError(f"{str(sweep_dir)!r} is not a sweep folder (sweep.yml: {e})") from None
    if not isinstance(sweep, dict) or not isinstance(sweep.get("config"), dict):
        raise ConfigError(f"{str(sweep_dir / 'sweep.yml')!r} is not a sweep's record (a mapping with its config)")
    sweep = sweep["config"]  # the config as given (flexarm sweep writes it with the version and sessions)
    prefix = prefix or str(sweep.get("name") or sweep_dir.name)
    families: dict[str, list[dict]] = {}
    for r in _results(sweep_dir):
        families.setdefault(r["configuration"], []).append(r)
    if configurations:
        unknown = sorted(set(configurations) - set(families))
        if unknown:
            raise ConfigError(f"no finished runs of {unknown} in {str(sweep_dir)!r}; it has {sorted(families)}")
        families = {k: v for k, v in families.items() if k in configurations}
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    for configuration, runs in families.items():
        run = choose(runs, rule)
        config = yaml.safe_load((run["path"] / "config.yml").read_text())
        if not isinstance(config, dict) or "algo" not in config or "env_id" not in config:
            raise ConfigError(f"{str(run['path'] / 'config.yml')!r} is not a run config")
        stem = f"{configuration.replace(' ', '_')}_{prefix}"
        file = f"{stem}.zip"
        model = run["path"] / ("model.zip" if run.get("evaluated", "final") == "final" else "best_model.zip")
        tmp = out / f".{file}.tmp.zip"
        size = export_for_shipping(config["algo"], model, tmp)
        if size > MAX_SIZE:
            tmp.unlink()
            raise ConfigError(f"{file}: {size / 2**20:.1f} MB exceeds the {MAX_SIZE / 2**20:.0f} MB of a shipped agent")
        tmp.replace(out / file)
        atomic_write(out / f"{stem}.md", _card(f"{configuration} ({prefix})", run, runs, config, sweep, rule, file))
        entries.append({
            "name": f"{configuration.replace(' ', '-')}-{prefix}", "algo": config["algo"], "env_id": config["env_id"],
            "file": file, "card": f"{stem}.md",
            "command": f"flexarm sweep agents/sweep/configs/{sweep.get('name')}.yml (run {run['path'].name})",
            "seed": run["seed"], "timesteps": run.get("timesteps"), "checkpoint": "model.zip (final)",
            "train_wall_time_s": run.get("train_wall_time_s"),
            "selected_by": f"{rule} over seeds {sorted(r['seed'] for r in runs)}",
            # what flexarm evaluate measured on the nominal step (tests/agents/test_pretrained.py reproduces it)
            "nominal": {k: float(run["metrics"][k]) for k in ("settling_time", "peak_tip_deflection", "return")},
            "note": f"trained on {config['env_id']} with the sweep's env kwargs (its card)",
        })
        printer(f"{configuration}: seed {run['seed']} (return {float(run['metrics']['return']):.2f}, the median "
                f"of {len(runs)}) -> {out / file} ({size / 1e6:.2f} MB), card {stem}.md")
    manifest = [{k: v for k, v in e.items() if k != "path"} for e in load_manifest(out)]
    names = {e["name"] for e in entries}
    manifest = [e for e in manifest if e["name"] not in names] + entries
    header = ("# Shipped agents: how each was produced (command, seed, budget, wall time); the sweep\n"
              "# families' agents have a model card (card:). Loaded by `flexarm evaluate --pretrained`.\n")
    path = out / "manifest.yml"
    if path.is_file():  # keep the manifest's own comment block
        lines = path.read_text().splitlines(keepends=True)
        kept = "".join(line for line in lines[:next((i for i, x in enumerate(lines) if not x.startswith("#")),
                                                     len(lines))])
        header = kept or header
    atomic_write(out / "manifest.yml", header + yaml.safe_dump(manifest, sort_keys=False))
    return entries


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="flexarm ship", description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep_dir", help="a finished sweep's folder (runs/sweeps/NAME)")
    parser.add_argument("--rule", default="median-return", choices=RULES,
                        help="how each family's shipped seed is chosen, fixed in advance: median-return, the seed "
                             "whose nominal-step return is the family's median (default: %(default)s)")
    parser.add_argument("--out", default=str(PRETRAINED_DIR), help="where the agents go (default: %(default)s)")
    parser.add_argument("--prefix", default=None, metavar="NAME",
                        help="NAME that ends each shipped agent's file, card and manifest names, e.g. "
                             "sac_residual_NAME.zip, sac_residual_NAME.md and sac-residual-NAME for the family "
                             "'sac residual' (default: the sweep's name)")
    parser.add_argument("--configurations", nargs="*", default=None, help="only these families (default: all)")
    args = parser.parse_args(argv)
    try:
        ship(args.sweep_dir, args.out, args.rule, args.prefix, args.configurations)
    except ConfigError as e:
        print(f"flexarm ship: {e}", file=sys.stderr)
        return 2
    return 0

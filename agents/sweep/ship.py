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
read is parsed as data (JSON, YAML), never unpickled, and checked (:func:`_results`): the names
that make file names and card lines are plain (:data:`PLAIN`) or refused, the numbers are
numbers (a non-finite return is refused), every path stays in the sweep folder (a symlink out
of it is refused), the card escapes what it quotes. Everything is checked, then exported into a
temporary folder in ``--out`` and moved into place: a refusal (an oversize agent, too many
families or seeds, see :data:`MAX_FAMILIES`) leaves ``--out`` as it was.
"""

from __future__ import annotations

import argparse
import json
import math
import numbers
import os
import pathlib
import re
import shutil
import sys
import tempfile

import yaml

from ..config import ALGOS, ConfigError
from ..env_ids import ENV_IDS
from ..manifest import PRETRAINED_DIR, load_manifest
from ..policies import export_for_shipping
from ..run_folder import atomic_write, check_writable
from ..text import plural
from ..yaml_files import read_yaml_file
from .report import format_number

__all__ = ["RULES", "MAX_SIZE", "MAX_FAMILIES", "MAX_MEMBERS", "PLAIN", "choose", "ship", "main"]

#: Shipped zips stay below this [bytes].
MAX_SIZE = 5 * 1024 * 1024
#: Families one ship exports, and runs (seeds) of one family.
MAX_FAMILIES = 100
MAX_MEMBERS = 1000
#: Files read from a sweep folder [bytes]: a run's sweep_result.json; sweep.yml and a run's
#: config.yml; the model a family ships (an SB3 zip of the project's networks is 1-4 MB).
MAX_RESULT_BYTES = 16 * 2**20
MAX_RECORD_BYTES = 2**20
MAX_MODEL_BYTES = 256 * 2**20
#: A plain name (a configuration, the sweep, a run, --prefix): letters, digits, ``_ . = + -``
#: and, in a configuration, spaces ("sac residual learning_rate=0.001"); at most 200 characters,
#: no "..", not starting with ".". Anything else (a path, a newline, markup) is refused.
PLAIN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.=+-]*")
PLAIN_WITH_SPACES = re.compile(r"[A-Za-z0-9][A-Za-z0-9 _.=+-]*")
MAX_NAME = 200
RULES = ("median-return",)


# -- the sweep folder, checked --------------------------------------------------------------------
def _plain(kind: str, name, spaces: bool = False) -> str:
    pattern = PLAIN_WITH_SPACES if spaces else PLAIN
    if (not isinstance(name, str) or len(name) > MAX_NAME or not pattern.fullmatch(name) or ".." in name
            or name != name.strip()):
        allowed = "letters, digits, " + ("spaces and " if spaces else "") + "_ . = + -"
        raise ConfigError(f"{kind} {name!r} is not a plain name ({allowed}; no '/', '..', control characters or "
                          "markup): ship makes file names and model-card lines of it, so it refuses it")
    return name


def _number(where: str, value, finite: bool = False) -> float:
    """``value`` as a float; not a number (or, with ``finite``, not finite) names ``where``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{where} must be a number, got {value!r}")
    v = float(value)
    if finite and not math.isfinite(v):
        raise ConfigError(f"{where} is {v!r}: not a finite number")
    return v


def _inside(path: pathlib.Path, root: pathlib.Path) -> pathlib.Path:
    """``path`` when it (symlinks followed) is in ``root``; else refused: ship does not follow links out."""
    try:
        resolved = path.resolve()
    except (OSError, RuntimeError) as e:
        raise ConfigError(f"{str(path)!r} cannot be resolved: {e}") from None
    if resolved != root and root not in resolved.parents:
        raise ConfigError(f"{str(path)!r} leads outside the sweep folder {str(root)!r} (a symlink): ship does not "
                          "follow it")
    return path


def _read_json(path: pathlib.Path):
    try:
        size = path.stat().st_size
        if size > MAX_RESULT_BYTES:
            raise ConfigError(f"{str(path)!r} is {size} bytes: more than the {MAX_RESULT_BYTES} of a sweep result")
        return json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as e:
        raise ConfigError(f"{str(path)!r} is not a sweep result ({type(e).__name__}: {e})") from None


def _check_result(path: pathlib.Path, data) -> dict:
    """A run's sweep_result.json as ship uses it: every name plain, every number a number."""
    where = repr(str(path))
    try:
        spec, metrics = data["spec"], data["metrics"]
        name, configuration, seed = spec["name"], spec["configuration"], spec["seed"]
        rows = data.get("rows", [])
    except (KeyError, TypeError) as e:
        raise ConfigError(f"{where} is not a sweep result ({type(e).__name__}: {e})") from None
    if not isinstance(metrics, dict):
        raise ConfigError(f"{where}: metrics must be a mapping, got {metrics!r}")
    _plain(f"{where}: the run", name)
    _plain(f"{where}: the configuration", configuration, spaces=True)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= seed < 2**32:
        raise ConfigError(f"{where}: the seed must be an integer in [0, 2**32), got {seed!r}")
    if path.parent.name != name:
        raise ConfigError(f"{where} records the run {name!r}, not {path.parent.name!r}")
    for key in ("return", "peak_tip_deflection"):
        _number(f"{where}: metrics.{key}", metrics.get(key), finite=True)
    if math.isnan(_number(f"{where}: metrics.settling_time", metrics.get("settling_time"))):
        raise ConfigError(f"{where}: metrics.settling_time is nan (inf is a step that never settles)")
    for key in ("worst_task_settling_time", "unmodelled_chatter"):
        if metrics.get(key) is not None:
            _number(f"{where}: metrics.{key}", metrics[key])
    if not isinstance(rows, list) or len(rows) > 10_000:
        raise ConfigError(f"{where}: rows must be a list (of at most 10000 evaluation rows), got {type(rows).__name__}")
    for i, r in enumerate(rows):
        if not isinstance(r, dict):
            raise ConfigError(f"{where}: rows[{i}] must be a mapping, got {r!r}")
        for key in ("case", "variant"):
            if not isinstance(r.get(key), str):
                raise ConfigError(f"{where}: rows[{i}].{key} must be a string, got {r.get(key)!r}")
        _number(f"{where}: rows[{i}].episode_return", r.get("episode_return"), finite=True)
        for key in ("settling_time", "peak_tip_deflection"):
            _number(f"{where}: rows[{i}].{key}", r.get(key))
        for key in ("overshoot", "torque_chatter_episode"):
            if r.get(key) is not None:
                _number(f"{where}: rows[{i}].{key}", r[key])
    timesteps = data.get("timesteps")
    if timesteps is not None and (isinstance(timesteps, bool) or not isinstance(timesteps, numbers.Integral)
                                  or timesteps < 0):
        raise ConfigError(f"{where}: timesteps must be a non-negative integer, got {timesteps!r}")
    if data.get("train_wall_time_s") is not None:
        _number(f"{where}: train_wall_time_s", data["train_wall_time_s"], finite=True)
    host = data.get("host")
    if host is not None and (not isinstance(host, str) or len(host) > MAX_NAME):
        raise ConfigError(f"{where}: host must be a name, got {host!r}")
    if data.get("evaluated", "final") not in ("final", "best"):
        raise ConfigError(f"{where}: evaluated must be 'final' or 'best', got {data.get('evaluated')!r}")
    return {**data, "configuration": configuration, "seed": int(seed)}


def _results(sweep_dir: pathlib.Path, root: pathlib.Path | None = None) -> list[dict]:
    """Every finished run of the sweep folder (its ``runs/*/sweep_result.json``), checked."""
    root = root or sweep_dir.resolve()
    runs = _inside(sweep_dir / "runs", root)
    if not runs.is_dir():
        raise ConfigError(f"{str(sweep_dir)!r} holds no finished run (runs/*/sweep_result.json)")
    out = []
    try:
        entries = sorted(runs.iterdir())
    except OSError as e:
        raise ConfigError(f"{str(runs)!r} cannot be read: {e.strerror or e}") from None
    for entry in entries:
        if entry.name.startswith("."):  # .abandoned/, the runs' locks
            continue
        path = entry / "sweep_result.json"
        if not path.is_file():
            continue  # not finished
        _inside(entry, root)
        _inside(path, root)
        out.append({**_check_result(path, _read_json(path)), "path": entry})
    if not out:
        raise ConfigError(f"{str(sweep_dir)!r} holds no finished run (runs/*/sweep_result.json)")
    return out


def _run_config(run: dict, root: pathlib.Path) -> dict:
    path = _inside(run["path"] / "config.yml", root)
    config = read_yaml_file(path, "run config", max_bytes=MAX_RECORD_BYTES)
    if not isinstance(config, dict) or "algo" not in config or "env_id" not in config:
        raise ConfigError(f"{str(path)!r} is not a run config")
    if not isinstance(config["algo"], str) or config["algo"] not in ALGOS:
        raise ConfigError(f"{str(path)!r}: unknown algorithm {config['algo']!r}; ship takes {', '.join(ALGOS)}")
    if not isinstance(config["env_id"], str) or config["env_id"] not in ENV_IDS:
        raise ConfigError(f"{str(path)!r}: unknown env id {config['env_id']!r}; ship takes {', '.join(ENV_IDS)}")
    for key in ("env_kwargs", "hyperparams"):
        if config.get(key) is not None and not isinstance(config[key], dict):
            raise ConfigError(f"{str(path)!r}: {key} must be a mapping, got {config[key]!r}")
    return config


def _sweep_record(sweep_dir: pathlib.Path, root: pathlib.Path) -> dict:
    try:
        record = read_yaml_file(_inside(sweep_dir / "sweep.yml", root), "sweep record", max_bytes=MAX_RECORD_BYTES)
    except ConfigError as e:
        raise ConfigError(f"{str(sweep_dir)!r} is not a sweep folder (sweep.yml: {e})") from None
    if not isinstance(record, dict) or not isinstance(record.get("config"), dict):
        raise ConfigError(f"{str(sweep_dir / 'sweep.yml')!r} is not a sweep's record (a mapping with its config)")
    sweep = record["config"]  # the config as given (flexarm sweep writes it with the version and sessions)
    if sweep.get("name") is not None:
        _plain("the sweep's name", sweep["name"])
    eval_freq = sweep.get("eval_freq")
    if eval_freq is not None and (isinstance(eval_freq, bool) or not isinstance(eval_freq, numbers.Integral)):
        raise ConfigError(f"{str(sweep_dir / 'sweep.yml')!r}: eval_freq must be an integer, got {eval_freq!r}")
    return sweep


def choose(runs: list[dict], rule: str = "median-return") -> dict:
    """The run of one family that ``rule`` ships (see the module docstring)."""
    if rule not in RULES:
        raise ConfigError(f"unknown rule {rule!r}; use one of {', '.join(RULES)}")
    ranked = sorted(runs, key=lambda r: (float(r["metrics"]["return"]), r["seed"]))
    return ranked[(len(ranked) - 1) // 2]


# -- the model card -------------------------------------------------------------------------------
def _num(v, digits=3, scale=1.0):
    return format_number(scale * float(v), digits)


_MARKUP = re.compile(r"([\\`*_\[\]|])")


def _md(value) -> str:
    """``value`` as Markdown text that renders as itself: one line (control characters, newlines
    as spaces), HTML's ``& < >`` as entities, Markdown's ``\\ ` * _ [ ] |`` escaped."""
    text = "".join(ch if ch.isprintable() else " " for ch in str(value))
    text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return _MARKUP.sub(r"\\\1", text)


def _code(value) -> str:
    """``value`` as an inline code span (one line; a longer fence than any backticks in it)."""
    text = "".join(ch if ch.isprintable() else " " for ch in str(value))
    fence = "`" * (max((len(m) for m in re.findall(r"`+", text)), default=0) + 1)
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    return f"{fence}{pad}{text}{pad}{fence}"


def _block(text: str, lang: str = "yaml") -> list[str]:
    """A fenced code block of ``text``, its fence longer than any run of backticks in it."""
    fence = "`" * max(3, max((len(m) for m in re.findall(r"`+", text)), default=0) + 1)
    return [f"{fence}{lang}", text, fence]


def _card(name: str, run: dict, family: list[dict], config: dict, sweep: dict, rule: str, file: str) -> str:
    m = run["metrics"]
    seeds = sorted(r["seed"] for r in family)
    command = _code(f"flexarm sweep agents/sweep/configs/{sweep.get('name')}.yml")
    lines = [
        f"# Model card: {_md(name)}", "",
        f"{_code(file)}: {_md(str(config['algo']).upper())} on {_code(config['env_id'])}, seed {int(run['seed'])}, "
        f"the run {_code(run['path'].name)} of the sweep {_code(sweep.get('name'))}; chosen by the rule "
        f"{_code(rule)} (fixed before the sweep: the seed whose nominal-step return is the median of its family's "
        f"{plural(len(family), 'seed')} {seeds}, not the best one).", "",
        "## Environment", "",
        f"- env id: {_code(config['env_id'])}",
        "- env kwargs (training):", "", *_block(yaml.safe_dump(config.get("env_kwargs") or {},
                                                                sort_keys=False).rstrip()), "",
        "## Training", "",
        f"- command: {command} (its run {_code(run['path'].name)}; every run is `flexarm train`'s code)",
        f"- budget: {_md(run.get('timesteps'))} environment steps, evaluated every {_md(sweep.get('eval_freq'))}",
        f"- wall time: {_num(run.get('train_wall_time_s') or math.nan, 0)} s training on one CPU core "
        f"(torch one thread), host {_md(run.get('host'))}",
        f"- model evaluated and shipped: the {_md(run.get('evaluated', 'final'))} model (optimizer state dropped)", "",
        "Hyperparameters:", "", *_block(yaml.safe_dump(config.get("hyperparams") or {}, sort_keys=False).rstrip()),
        "",
        "## Evaluation (`flexarm evaluate`'s cases, deterministic)", "",
        "| case | variant | settle [s] | peak tip [mm] | overshoot [%] | chatter, episode [N m] | return |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in run.get("rows", []):
        lines.append(f"| {_md(r['case'])} | {_md(r['variant'])} | {_num(r['settling_time'])} | "
                     f"{_num(r['peak_tip_deflection'], 1, 1e3)} | {_num(r.get('overshoot', math.nan), 2)} | "
                     f"{_num(r.get('torque_chatter_episode', math.nan))} | {_num(r['episode_return'], 2)} |")
    lines += ["", "## Its family over seeds", "",
              "| seed | nominal settle [s] | peak tip [mm] | worst settle, task [s] | unmodelled chatter [N m] | "
              "return |", "|---:|---:|---:|---:|---:|---:|"]
    for r in sorted(family, key=lambda r: r["seed"]):
        f = r["metrics"]
        mark = " (shipped)" if r is run else ""
        lines.append(f"| {int(r['seed'])}{mark} | {_num(f['settling_time'])} | "
                     f"{_num(f['peak_tip_deflection'], 1, 1e3)} | "
                     f"{_num(f.get('worst_task_settling_time', math.nan))} | "
                     f"{_num(f.get('unmodelled_chatter', math.nan))} | {_num(f['return'], 2)} |")
    lines += ["", f"Shipped seed: nominal step {_num(m['settling_time'])} s, peak tip "
                  f"{_num(m['peak_tip_deflection'], 1, 1e3)} mm, return {_num(m['return'], 2)}.", ""]
    return "\n".join(lines)


# -- shipping ---------------------------------------------------------------------------------------
def _check_out(out: pathlib.Path) -> pathlib.Path:
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} is not a folder")
    return check_writable(out)


def _families(sweep_dir, root, configurations) -> dict[str, list[dict]]:
    """The finished runs of ``sweep_dir`` by configuration (only ``configurations``, if given)."""
    families: dict[str, list[dict]] = {}
    for r in _results(sweep_dir, root):
        families.setdefault(r["configuration"], []).append(r)
    if configurations:
        unknown = sorted(set(configurations) - set(families))
        if unknown:
            raise ConfigError(f"no finished runs of {unknown} in {str(sweep_dir)!r}; it has {sorted(families)}")
        families = {k: v for k, v in families.items() if k in configurations}
    if len(families) > MAX_FAMILIES:
        raise ConfigError(f"{str(sweep_dir)!r} has {len(families)} families: ship exports at most {MAX_FAMILIES} at "
                          "once (choose some with --configurations)")
    return families


def _plans(families, rule, root, prefix) -> list[tuple]:
    """Per family: (configuration, runs, the chosen run, its config, its model file, the file stem),
    every cap checked."""
    plans = []
    for configuration, runs in families.items():
        if len(runs) > MAX_MEMBERS:
            raise ConfigError(f"the family {configuration!r} has {len(runs)} runs: a family may have at most "
                              f"{MAX_MEMBERS}")
        run = choose(runs, rule)
        config = _run_config(run, root)
        model = _inside(run["path"] / ("model.zip" if run.get("evaluated", "final") == "final" else "best_model.zip"),
                        root)
        if not model.is_file():
            raise ConfigError(f"{str(model)!r} is missing: the run has no model to ship")
        size = model.stat().st_size
        if size > MAX_MODEL_BYTES:
            raise ConfigError(f"{str(model)!r} is {size / 2**20:.0f} MB: more than the {MAX_MODEL_BYTES // 2**20} MB "
                              "of a model ship exports")
        plans.append((configuration, runs, run, config, model, f"{configuration.replace(' ', '_')}_{prefix}"))
    stems = [p[-1] for p in plans]
    if len(set(stems)) != len(stems):
        raise ConfigError(f"two families make the same file name ({sorted(stems)}): give them other configurations")
    return plans


def _manifest_header(manifest_path: pathlib.Path) -> str:
    """The manifest's own comment block (a default one for a new manifest)."""
    header = ("# Shipped agents: how each was produced (command, seed, budget, wall time); the sweep\n"
              "# families' agents have a model card (card:). Loaded by `flexarm evaluate --pretrained`.\n")
    if manifest_path.is_file():
        lines = manifest_path.read_text(encoding="utf-8").splitlines(keepends=True)
        kept = "".join(line for line in lines[:next((i for i, x in enumerate(lines) if not x.startswith("#")),
                                                     len(lines))])
        header = kept or header
    return header


def _stage(plan, staging, out, sweep, rule, prefix) -> tuple[dict, list[str], str]:
    """Export one family's agent and card into ``staging``: (manifest entry, files, the line to print)."""
    configuration, runs, run, config, model, stem = plan
    file = f"{stem}.zip"
    try:
        size = export_for_shipping(config["algo"], model, staging / file)
    except ConfigError:
        raise
    except Exception as e:  # an unreadable model: one line, not a traceback
        raise ConfigError(f"{str(model)!r} cannot be exported: {type(e).__name__}: {e}") from None
    if size > MAX_SIZE:
        raise ConfigError(f"{file}: {size / 2**20:.1f} MB exceeds the {MAX_SIZE / 2**20:.0f} MB of a shipped "
                          "agent; nothing was shipped")
    atomic_write(staging / f"{stem}.md", _card(f"{configuration} ({prefix})", run, runs, config, sweep, rule, file))
    entry = {
        "name": f"{configuration.replace(' ', '-')}-{prefix}", "algo": config["algo"],
        "env_id": config["env_id"], "file": file, "card": f"{stem}.md",
        "command": f"flexarm sweep agents/sweep/configs/{sweep.get('name')}.yml (run {run['path'].name})",
        "seed": run["seed"], "timesteps": run.get("timesteps"), "checkpoint": "model.zip (final)",
        "train_wall_time_s": run.get("train_wall_time_s"),
        "selected_by": f"{rule} over seeds {sorted(r['seed'] for r in runs)}",
        # what flexarm evaluate measured on the nominal step (tests/agents/test_pretrained.py reproduces it)
        "nominal": {k: float(run["metrics"][k]) for k in ("settling_time", "peak_tip_deflection", "return")},
        "note": f"trained on {config['env_id']} with the sweep's env kwargs (its card)",
    }
    said = (f"{configuration}: seed {run['seed']} (return {float(run['metrics']['return']):.2f}, the "
            f"median of {len(runs)}) -> {out / file} ({size / 1e6:.2f} MB), card {stem}.md")
    return entry, [file, f"{stem}.md"], said


def ship(sweep_dir, out=PRETRAINED_DIR, rule: str = "median-return", prefix: str | None = None,
         configurations=None, printer=print) -> list[dict]:
    """Export one agent per family of ``sweep_dir`` into ``out``; returns the manifest entries written.

    Everything is read and checked first; the agents and cards are then written into a
    temporary folder in ``out`` and moved into place with the manifest last, so a refusal
    leaves ``out`` as it was."""
    sweep_dir, out = pathlib.Path(sweep_dir), pathlib.Path(out)
    if rule not in RULES:
        raise ConfigError(f"unknown rule {rule!r}; use one of {', '.join(RULES)}")
    if not sweep_dir.is_dir():
        raise ConfigError(f"{str(sweep_dir)!r} is not a sweep folder (not a folder)")
    root = sweep_dir.resolve()
    sweep = _sweep_record(sweep_dir, root)
    prefix = _plain("--prefix" if prefix else "the sweep's name", prefix or sweep.get("name") or sweep_dir.name)
    plans = _plans(_families(sweep_dir, root, configurations), rule, root, prefix)
    out = _check_out(out)
    manifest = [{k: v for k, v in e.items() if k != "path"} for e in load_manifest(out)]
    manifest_path = out / "manifest.yml"
    header = _manifest_header(manifest_path)
    staging = pathlib.Path(tempfile.mkdtemp(prefix=".ship-", dir=out))
    try:
        entries, files, said = [], [], []
        for plan in plans:
            entry, written, line = _stage(plan, staging, out, sweep, rule, prefix)
            entries.append(entry)
            files += written
            said.append(line)
        names = {e["name"] for e in entries}
        manifest = [e for e in manifest if e.get("name") not in names] + entries
        text = header + yaml.safe_dump(manifest, sort_keys=False)
        for f in files:  # every check passed: into place, the manifest last
            if (out / f).resolve().parent != out.resolve():
                raise ConfigError(f"{f!r} would be written outside --out {str(out)!r}")
            os.replace(staging / f, out / f)
        atomic_write(manifest_path, text)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    for line in said:
        printer(line)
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
    except (OSError, UnicodeDecodeError) as e:  # a file that cannot be read or written (disk full, permissions)
        print(f"flexarm ship: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    return 0

"""Agent files: load an SB3 ``.zip`` without running code from it, and the metadata it carries.

An SB3 model file is a zip whose ``data`` member is JSON in which every object that is not
plain JSON (the policy class, the spaces, schedules, buffers' classes, the last observation)
is a ``cloudpickle`` string: ``SAC.load(path)`` unpickles them, so a crafted file runs
arbitrary code on load. :func:`load_agent` does not: it reads ``data`` itself, supplies every
serialized entry a flexarm agent has through SB3's ``custom_objects`` (the spaces from the
env, the policy and buffer classes of the algorithm, schedules and exploration noise from the
run's hyperparameters or as constants for inference), so that SB3 unpickles nothing, and it
refuses a file whose ``data`` holds any other serialized entry, naming it. The weights
(``*.pth``) are loaded by SB3 with ``torch.load(weights_only=True)``, which restores tensors
only. ``trust_model_file=True`` restores SB3's full load, for files you made yourself.

Every model file flexarm writes also holds ``flexarm.json``: the algorithm, the env id and
kwargs it was trained on and the flexarm version, so that a residual agent is not silently
evaluated on the plain env. Files without it (older runs, other tools) are described by the
``config.yml`` of the run folder they are in, or by the shipped agents' manifest.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import pathlib
import re
import warnings
import zipfile

import numpy as np
import yaml

import flexarm_env

from .config import ALGOS, ConfigError, algo_class, sb3_arguments
from .env_ids import ENV_IDS, ONE_LINK_ENV_ID
from .manifest import PRETRAINED_DIR, load_manifest

__all__ = ["ModelFileError", "LoadedAgent", "load_agent", "read_metadata", "write_metadata", "model_summary",
           "METADATA_MEMBER"]

METADATA_MEMBER = "flexarm.json"
MAX_DATA_BYTES = 50_000_000      # the `data` JSON of a 256x256 SAC agent is 15 kB
MAX_ARCHIVE_BYTES = 2_000_000_000  # uncompressed; guards against zip bombs

# The policy class named by its constructor in the file's readable summary -> algorithm.
POLICY_CLASSES = {"SACPolicy": "sac", "TD3Policy": "td3", "ActorCriticPolicy": "ppo"}
# Classes a policy_kwargs entry may name (their repr in the file -> the class, imported lazily).
KNOWN_CLASSES = {
    "torch.nn.modules.activation.Tanh": ("torch.nn", "Tanh"),
    "torch.nn.modules.activation.ReLU": ("torch.nn", "ReLU"),
    "torch.nn.modules.activation.ELU": ("torch.nn", "ELU"),
    "torch.nn.modules.activation.LeakyReLU": ("torch.nn", "LeakyReLU"),
    "torch.nn.modules.activation.GELU": ("torch.nn", "GELU"),
    "torch.optim.adam.Adam": ("torch.optim", "Adam"),
    "stable_baselines3.common.torch_layers.FlattenExtractor": ("stable_baselines3.common.torch_layers",
                                                              "FlattenExtractor"),
}
# Serialized entries SB3 writes for these algorithms, all of which load_agent supplies.
SUPPLIED = frozenset({
    "policy_class", "observation_space", "action_space", "lr_schedule", "learning_rate", "policy_kwargs",
    "_last_obs", "_last_episode_starts", "_last_original_obs", "ep_info_buffer", "ep_success_buffer",
    "train_freq", "replay_buffer_class", "rollout_buffer_class", "clip_range", "clip_range_vf", "action_noise",
})


class ModelFileError(ConfigError):
    """A model file that cannot be used: not an SB3 zip, unsafe, or for another algorithm or env."""


@dataclasses.dataclass(frozen=True)
class LoadedAgent:
    model: object           # the SB3 algorithm, on the CPU
    algo: str               # "sac", "td3" or "ppo"
    env_id: str             # the env the agent acts on
    env_kwargs: dict        # the kwargs it was trained with (informative: evaluation may differ)
    metadata_source: str    # where algo and env id were read: "flexarm.json", a config.yml, the manifest, ...


def _open(path: pathlib.Path) -> zipfile.ZipFile:
    if not path.is_file():
        raise ModelFileError(f"model file {str(path)!r} not found")
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as e:
        raise ModelFileError(f"{str(path)!r} is not an SB3 model file (not a readable zip: {e})") from None
    total = sum(info.file_size for info in archive.infolist())
    if total > MAX_ARCHIVE_BYTES:
        archive.close()
        raise ModelFileError(f"{str(path)!r} unpacks to {total / 1e9:.1f} GB: not a model file of this project")
    return archive


def model_summary(path) -> dict:
    """The ``data`` JSON of an SB3 zip, parsed but not deserialized (nothing unpickled)."""
    path = pathlib.Path(path)
    with _open(path) as archive:
        names = archive.namelist()
        if "data" not in names or "policy.pth" not in names:
            raise ModelFileError(f"{str(path)!r} is a zip but not an SB3 model file (no 'data' or 'policy.pth' in it)")
        info = archive.getinfo("data")
        if info.file_size > MAX_DATA_BYTES:
            raise ModelFileError(f"{str(path)!r}: its 'data' member is {info.file_size} bytes, too large to be SB3's")
        try:
            data = json.loads(archive.read("data").decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, zipfile.BadZipFile, OSError) as e:
            raise ModelFileError(f"{str(path)!r}: its 'data' member is not SB3's JSON ({e})") from None
    if not isinstance(data, dict):
        raise ModelFileError(f"{str(path)!r}: its 'data' member is not a JSON object")
    return data


def read_metadata(path) -> dict | None:
    """The ``flexarm.json`` member of a model file, or None when it has none."""
    path = pathlib.Path(path)
    with _open(path) as archive:
        if METADATA_MEMBER not in archive.namelist():
            return None
        try:
            meta = json.loads(archive.read(METADATA_MEMBER).decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise ModelFileError(f"{str(path)!r}: {METADATA_MEMBER} is not JSON ({e})") from None
    if not isinstance(meta, dict):
        raise ModelFileError(f"{str(path)!r}: {METADATA_MEMBER} is not a JSON object")
    return meta


def write_metadata(path, algo: str, env_id: str, env_kwargs: dict, **extra) -> None:
    """Add (or replace) ``flexarm.json`` in a model file SB3 has written."""
    path = pathlib.Path(path)
    meta = {"algo": algo, "env_id": env_id, "env_kwargs": env_kwargs, "flexarm_version": flexarm_env.__version__,
            **extra}
    text = json.dumps(meta, indent=2, sort_keys=True, default=str)
    with zipfile.ZipFile(path) as archive:
        if METADATA_MEMBER not in archive.namelist():
            members = None
        else:
            members = [(i, archive.read(i.filename)) for i in archive.infolist() if i.filename != METADATA_MEMBER]
    if members is None:
        with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(METADATA_MEMBER, text)
        return
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for info, content in members:
            archive.writestr(info, content)
        archive.writestr(METADATA_MEMBER, text)
    tmp.replace(path)


def _algo_in_file(path: pathlib.Path, data: dict) -> str:
    entry = data.get("policy_class")
    text = entry.get("__init__", "") if isinstance(entry, dict) else ""
    match = re.match(r"<function (\w+)\.__init__", text if isinstance(text, str) else "")
    if not match or match.group(1) not in POLICY_CLASSES:
        found = match.group(1) if match else "an unnamed class"
        raise ModelFileError(f"{str(path)!r}: its policy class is {found}; a safe load knows "
                             f"{', '.join(POLICY_CLASSES)} (SAC, TD3, PPO MlpPolicy); pass trust_model_file / "
                             "--trust-model-file to load it with SB3's full (code-running) loader")
    return POLICY_CLASSES[match.group(1)]


def _side_metadata(path: pathlib.Path) -> tuple[dict | None, str]:
    """(algo/env metadata, where from) for a file without ``flexarm.json``."""

    for folder in (path.parent, path.parent.parent):
        config = folder / "config.yml"
        if config.is_file():
            try:
                table = yaml.safe_load(config.read_text())
            except (yaml.YAMLError, UnicodeDecodeError) as e:
                raise ConfigError(f"malformed run config {str(config)!r}: {e}") from None
            if isinstance(table, dict) and "env_id" in table:
                return table, str(config)
    if path.parent.resolve() == PRETRAINED_DIR.resolve():
        for entry in load_manifest():
            if entry.get("file") == path.name:
                return entry, str(PRETRAINED_DIR / "manifest.yml")
    return None, ""


def _known_class(key: str, value: str):
    match = re.fullmatch(r"<class '([\w.]+)'>", value)
    if not match or match.group(1) not in KNOWN_CLASSES:
        raise ModelFileError(f"policy_kwargs[{key!r}] names {value}, which a safe load does not know")
    module, name = KNOWN_CLASSES[match.group(1)]
    return getattr(importlib.import_module(module), name)


def _policy_kwargs(path: pathlib.Path, entry: dict) -> dict:
    """policy_kwargs rebuilt from the file's readable summary of it (plain values, known classes)."""
    out = {}
    for key, value in entry.items():
        if key in (":type:", ":serialized:"):
            continue
        if isinstance(value, str) and value.startswith("<"):
            out[key] = _known_class(key, value)
        elif isinstance(value, (int, float, bool, list, dict)) or value is None:
            out[key] = value
        else:
            raise ModelFileError(f"{str(path)!r}: policy_kwargs[{key!r}] = {value!r} cannot be restored safely")
    return out


def _constant_schedule(entry) -> float:
    """The constant of a FloatSchedule(ConstantSchedule(val=x)) summary, else 0 (inference only)."""
    text = entry.get("value_schedule", "") if isinstance(entry, dict) else ""
    match = re.fullmatch(r"ConstantSchedule\(val=([-+0-9.eE]+)\)", text if isinstance(text, str) else "")
    return float(match.group(1)) if match else 0.0


def _check_space(path, name, entry, space):
    shape = tuple(entry.get("_shape") or ()) if isinstance(entry, dict) else ()
    if shape != tuple(space.shape) or str(entry.get("dtype")) != str(space.dtype):
        raise ModelFileError(f"{str(path)!r} was trained with {name} {entry.get('dtype')}{list(shape)}, but the env "
                             f"has {space.dtype}{list(space.shape)}: another env, observation or number of modes")
    for bound in ("low", "high"):
        text = entry.get(bound)
        if not isinstance(text, str) or "..." in text:
            continue
        try:
            saved = np.array(text.strip("[]").split(), dtype=np.float64)
        except ValueError:
            continue
        if saved.shape == (int(np.prod(shape)),) and not np.allclose(saved, getattr(space, bound).ravel(),
                                                                     rtol=1e-5, atol=1e-6):
            raise ModelFileError(f"{str(path)!r} was trained with {name} bounds {bound} = {saved.tolist()}, the env "
                                 f"has {getattr(space, bound).ravel().tolist()}: another env or arm")


def _refuse_unknown_serialized(path, data) -> list[str]:
    serialized = sorted(k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v)
    unknown = [k for k in serialized if k not in SUPPLIED]
    if unknown:
        raise ModelFileError(f"{str(path)!r} holds serialized (pickled) entries a flexarm agent does not have: "
                             f"{', '.join(unknown)}; refusing to load it. If you made this file yourself, pass "
                             "trust_model_file / --trust-model-file (which runs the code in it)")
    return serialized


def describe(path, algo: str | None = None, env_id: str | None = None, trust_model_file: bool = False,
             data: dict | None = None) -> tuple[str, str, dict | None, str]:
    """(algo, env id, metadata, where it was read) of a model file, nothing deserialized.

    The algorithm is read from the file's policy class, the env id from its ``flexarm.json``,
    else the run's ``config.yml``, else the shipped agents' manifest. A given ``algo`` or
    ``env_id`` that contradicts them raises :class:`ModelFileError`; with no metadata at all
    the env id is ``env_id``, or FlexArm-v0 with a warning.
    """
    path = pathlib.Path(path)
    data = model_summary(path) if data is None else data
    meta, source = read_metadata(path), METADATA_MEMBER
    if meta is None:
        meta, source = _side_metadata(path)
    try:
        file_algo = _algo_in_file(path, data)
    except ModelFileError:
        if not trust_model_file:
            raise
        file_algo = (meta or {}).get("algo") or algo  # a custom policy class, loaded by SB3 itself
    if meta is not None and meta.get("algo") not in (None, file_algo):
        raise ModelFileError(f"{str(path)!r} holds a {file_algo} model but {source} says {meta.get('algo')}")
    if algo is not None and file_algo is not None and algo != file_algo:
        raise ModelFileError(f"{str(path)!r} holds a {file_algo.upper()} model, not {algo.upper()} "
                             f"(use {file_algo}=...)")
    algo = algo or file_algo
    if algo is None:
        raise ModelFileError(f"{str(path)!r}: no algorithm known; give it (algo=path)")
    saved_env = meta.get("env_id") if meta else None
    if saved_env is not None and saved_env not in ENV_IDS:
        raise ModelFileError(f"{str(path)!r} was trained on {saved_env!r} ({source}), which flexarm does not know")
    if saved_env is not None and env_id is not None and saved_env != env_id:
        raise ModelFileError(f"{str(path)!r} was trained on {saved_env} ({source}), not {env_id}: "
                             f"evaluate it on {saved_env}")
    if saved_env is None:
        if env_id is None:
            warnings.warn(f"{str(path)!r} does not say which env it was trained on (no {METADATA_MEMBER}, no run "
                          "config.yml next to it): assuming FlexArm-v0; give @ENV_ID if it was another",
                          UserWarning, stacklevel=3)
        saved_env, source = env_id or ONE_LINK_ENV_ID, "assumed"
    return algo, saved_env, meta, source


def _custom_objects(path, data, algo, env, hyperparams):
    """Everything serialized in ``data``, supplied, so that SB3 unpickles nothing."""
    from stable_baselines3.common.buffers import ReplayBuffer, RolloutBuffer

    serialized = _refuse_unknown_serialized(path, data)
    cls = algo_class(algo)
    for key in ("replay_buffer_class", "rollout_buffer_class"):
        entry = data.get(key)
        if isinstance(entry, dict) and entry.get("__module__") != "stable_baselines3.common.buffers":
            raise ModelFileError(f"{str(path)!r}: {key} is a custom class; a safe load knows SB3's own buffers")
    kwargs = {}
    if hyperparams is not None:
        _, kwargs = sb3_arguments(algo, hyperparams)
    objects = {
        "policy_class": cls.policy_aliases["MlpPolicy"],
        "observation_space": env.observation_space,
        "action_space": env.action_space,
        "_last_obs": None, "_last_episode_starts": None, "_last_original_obs": None,
        "ep_info_buffer": None, "ep_success_buffer": None,
        "replay_buffer_class": ReplayBuffer, "rollout_buffer_class": RolloutBuffer,
        "train_freq": kwargs.get("train_freq", 1),
        "action_noise": kwargs.get("action_noise"),
        "learning_rate": kwargs.get("learning_rate", _constant_schedule(data.get("lr_schedule"))),
        "lr_schedule": kwargs.get("learning_rate", _constant_schedule(data.get("lr_schedule"))),
        "clip_range": kwargs.get("clip_range", _constant_schedule(data.get("clip_range")) or 0.2),
        "clip_range_vf": kwargs.get("clip_range_vf"),
    }
    if "policy_kwargs" in serialized:
        objects["policy_kwargs"] = _policy_kwargs(path, data["policy_kwargs"])
    for name in ("observation_space", "action_space"):
        if name in data:
            _check_space(path, name, data[name], objects[name])
    return {k: objects[k] for k in serialized}


def _check_weights(path: pathlib.Path) -> None:
    """Every ``*.pth`` member loads with ``torch.load(weights_only=True)`` (tensors and plain
    containers only), whatever SB3's version does: a pickle that passes this restricted
    unpickler references no other global, so SB3's own load of the same bytes runs no code."""
    import torch

    with _open(path) as archive:
        for name in archive.namelist():
            if name.endswith(".pth"):
                try:
                    with archive.open(name) as fh:
                        torch.load(fh, map_location="cpu", weights_only=True)
                except Exception as e:  # noqa: BLE001 - torch raises UnpicklingError, RuntimeError, ...
                    raise ModelFileError(f"{str(path)!r}: {name} is not plain weights "
                                         f"(torch.load(weights_only=True) refuses it: {type(e).__name__})") from None


def load_agent(path, env, algo: str | None = None, env_id: str | None = None, trust_model_file: bool = False,
               hyperparams: dict | None = None, venv=None) -> LoadedAgent:
    """Load an SB3 agent file for ``env`` without running code from it.

    Parameters
    ----------
    path : model ``.zip``.
    env : the env the agent will act on (its spaces are checked against the file's and used
        in place of the pickled ones).
    algo : expected algorithm; the one in the file is used when None, refused when different.
    env_id : expected env id; refused when the file's metadata names another.
    trust_model_file : use SB3's full loader (unpickles, so runs code from the file).
    hyperparams : the run's zoo-style hyperparameters (schedules, train_freq, action noise:
        needed to resume training; inference does not use them).
    venv : a VecEnv to attach (to resume training).
    """
    path = pathlib.Path(path)
    if algo is not None and algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {algo!r}; choose from {', '.join(ALGOS)}")
    data = model_summary(path)
    if not trust_model_file:
        _refuse_unknown_serialized(path, data)
    algo, saved_env, meta, source = describe(path, algo, env_id, trust_model_file, data)
    cls = algo_class(algo)
    custom = None
    if not trust_model_file:
        custom = _custom_objects(path, data, algo, env, hyperparams)
        _check_weights(path)
    try:
        model = cls.load(path, env=venv, device="cpu", custom_objects=custom)
    except (ValueError, KeyError, RuntimeError, AssertionError, zipfile.BadZipFile, EOFError) as e:
        raise ModelFileError(f"{str(path)!r} could not be loaded as a {algo.upper()} model: {e}") from None
    env_kwargs = dict(meta.get("env_kwargs") or {}) if meta else {}
    return LoadedAgent(model, algo, saved_env, env_kwargs, source)

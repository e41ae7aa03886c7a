"""Policies to evaluate: trained SB3 agents and classical controllers behind one interface.

A :class:`PolicySpec` names a policy and the env it acts on (``FlexArm-v0``, or
``FlexArmResidual-v0`` for residual agents, which add a correction to composite control).
Shipped agents are listed in ``agents/pretrained/manifest.yml`` with the command and seed
that produced each.
"""

from __future__ import annotations

import dataclasses
import pathlib

import yaml

from .config import ALGOS, ConfigError

__all__ = ["PolicySpec", "PRETRAINED_DIR", "load_manifest", "parse_agent", "CONTROLLER_NAMES", "export_for_shipping"]

PRETRAINED_DIR = pathlib.Path(__file__).parent / "pretrained"
CONTROLLER_NAMES = ("fl", "composite", "pd", "zv", "zvd")


@dataclasses.dataclass(frozen=True)
class PolicySpec:
    name: str
    kind: str  # "agent" or "controller"
    env_id: str = "FlexArm-v0"
    algo: str | None = None
    path: str | None = None

    def build(self, env):
        """The policy object (with ``predict``) for ``env`` (already wrapped for residual agents)."""
        if self.kind == "controller":
            from controllers import make_controller

            return make_controller(self.name, env)
        from stable_baselines3 import PPO, SAC, TD3

        cls = {"sac": SAC, "td3": TD3, "ppo": PPO}[self.algo]
        return cls.load(self.path, device="cpu")


def parse_agent(text: str) -> PolicySpec:
    """``algo=path.zip`` or ``algo=path.zip@FlexArmResidual-v0`` (the env it was trained on)."""
    if "=" not in text:
        raise ConfigError(f"--agent takes algo=path.zip[@env_id], got {text!r}")
    algo, rest = text.split("=", 1)
    env_id = "FlexArm-v0"
    if "@" in rest:
        rest, env_id = rest.rsplit("@", 1)
    if algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {algo!r} in --agent {text!r}; choose from {', '.join(ALGOS)}")
    if env_id not in ("FlexArm-v0", "FlexArmResidual-v0"):
        raise ConfigError(f"unknown env id {env_id!r} in --agent {text!r}")
    path = pathlib.Path(rest)
    if not path.is_file():
        raise ConfigError(f"model file {str(path)!r} not found")
    name = f"{algo}:{path.stem}" + ("+residual" if env_id != "FlexArm-v0" and "resid" not in path.stem else "")
    return PolicySpec(name, "agent", env_id, algo, str(path))


def load_manifest(directory: pathlib.Path = PRETRAINED_DIR) -> list[dict]:
    path = directory / "manifest.yml"
    if not path.is_file():
        return []
    try:
        entries = yaml.safe_load(path.read_text()) or []
    except yaml.YAMLError as e:
        raise ConfigError(f"malformed YAML in {str(path)!r}: {e}") from None
    for e in entries:
        e["path"] = str(directory / e["file"])
    return entries


def pretrained_specs(directory: pathlib.Path = PRETRAINED_DIR) -> list[PolicySpec]:
    specs = []
    for e in load_manifest(directory):
        if not pathlib.Path(e["path"]).is_file():
            raise ConfigError(f"the manifest lists {e['file']!r} but it is not in {str(directory)!r}")
        specs.append(PolicySpec(e["name"], "agent", e["env_id"], e["algo"], e["path"]))
    return specs


def export_for_shipping(algo: str, source, destination) -> int:
    """Save a trained model without its optimizers' moment estimates; returns the size.

    Half of an SB3 zip is Adam's state, which inference does not use; the exported file
    still loads with ``<Algo>.load`` (fresh optimizers), but resume training from the run
    folder's checkpoints, not from it.
    """
    from stable_baselines3 import PPO, SAC, TD3

    model = {"sac": SAC, "td3": TD3, "ppo": PPO}[algo].load(source, device="cpu")
    for name in ("actor", "critic", "policy"):
        part = getattr(model, name, None)
        optimizer = getattr(part, "optimizer", None)
        if optimizer is not None:
            optimizer.state.clear()
    if getattr(model, "ent_coef_optimizer", None) is not None:
        model.ent_coef_optimizer.state.clear()
    model.save(destination)
    return pathlib.Path(destination).stat().st_size

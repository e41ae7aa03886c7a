"""Policies to evaluate: trained SB3 agents and classical controllers behind one interface.

A :class:`PolicySpec` names a policy and the env it acts on (``FlexArm-v0``, or
``FlexArmResidual-v0`` for residual agents, which add a correction to composite control).
Shipped agents are listed in ``agents/pretrained/manifest.yml`` with the command and seed
that produced each.
"""

from __future__ import annotations

import dataclasses
import pathlib

import gymnasium as gym

import agents  # noqa: F401  (registers FlexArmResidual-v0, which make_env makes)
import flexarm_env  # noqa: F401
from controllers import make_controller
from controllers.registry import controllers_for

from .config import ALGOS, ConfigError
from .env_ids import ARM_ENV_IDS, ENV_IDS, ONE_LINK, ONE_LINK_ENV_ID, arm_slug, controller_family, is_residual
from .manifest import PRETRAINED_DIR, load_manifest
from .model_files import describe, load_agent, read_metadata, write_metadata

__all__ = ["PolicySpec", "controller_spec", "CONTROLLER_ARMS", "INTERFACE_KWARGS", "interface_kwargs",
           "case_env_kwargs",
           "parse_agent", "agent_spec", "pretrained_specs", "make_env", "CONTROLLER_NAMES", "export_for_shipping"]



def _policy_name(arm: str, controller: str) -> str:
    """A classical controller's policy name: the one-link arm's (the default arm) by its own name
    (``pd``), a chain arm's prefixed with the arm (``two_link_pd``, ``three_link_pd``)."""
    return controller if arm == ONE_LINK else f"{arm_slug(arm)}_{controller}"


#: Every classical controller by policy name: (its arm, its name in controllers.registry), for each
#: arm (agents.env_ids.ARMS) the controllers that apply to it (controllers.registry.controllers_for).
CONTROLLER_ARMS = {_policy_name(arm, c): (arm, c) for arm in ARM_ENV_IDS
                   for c in controllers_for(controller_family(arm))}
#: Every classical controller's policy name: FlexArm-v0's, then each chain arm's.
CONTROLLER_NAMES = tuple(CONTROLLER_ARMS)


#: The training env kwargs that make a policy's interface: what it observes and what its
#: action means. They go with the policy into every evaluation case; the others (the task,
#: the plant: targets, payloads, modes simulated) are the case's.
INTERFACE_KWARGS = ("observation", "observed_modes", "max_torque", "control_dt", "residual_bound", "base",
                    "observe_base")


def interface_kwargs(env_kwargs: dict | None) -> dict:
    """The interface part of a policy's training env kwargs (see :data:`INTERFACE_KWARGS`):
    ``observed_modes`` is the number of modes observed (``n_modes`` when it was not given)."""
    env_kwargs = dict(env_kwargs or {})
    out = {k: env_kwargs[k] for k in INTERFACE_KWARGS if env_kwargs.get(k) is not None}
    if "observed_modes" not in out and env_kwargs.get("n_modes") is not None \
            and env_kwargs.get("observation", "state") == "state":
        out["observed_modes"] = env_kwargs["n_modes"]
    return out


def case_env_kwargs(interface: dict, case_kwargs: dict) -> dict:
    """The env kwargs of an evaluation case for a policy of ``interface``: the case's plant
    and task, the policy's interface; at least as many modes simulated as it observes."""
    out = {**case_kwargs, **interface}
    observed = out.get("observed_modes")
    if observed is not None and int(observed) > int(out.get("n_modes") or 2):
        out["n_modes"] = int(observed)
    return out


@dataclasses.dataclass(frozen=True)
class PolicySpec:
    name: str
    kind: str  # "agent" or "controller"
    env_id: str = ONE_LINK_ENV_ID
    algo: str | None = None
    path: str | None = None
    trust_model_file: bool = False  # load with SB3's full (code-running) loader
    #: the interface kwargs of its training env (:func:`interface_kwargs`), in every case
    env_kwargs: dict = dataclasses.field(default_factory=dict)

    def build(self, env):
        """The policy object (with ``predict``) for ``env`` (already wrapped for residual agents).

        Agents load safely (:func:`agents.model_files.load_agent`: nothing unpickled from the
        file) unless ``trust_model_file``; the file's algorithm and env id must match the spec's.
        """
        if self.kind == "controller":
            return make_controller(CONTROLLER_ARMS[self.name][1], env)
        return load_agent(self.path, env, self.algo, self.env_id, self.trust_model_file).model


def controller_spec(name: str) -> PolicySpec:
    """The spec of a classical controller by policy name (:data:`CONTROLLER_NAMES`), on its arm's env."""
    if name not in CONTROLLER_NAMES:
        raise ConfigError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLER_NAMES)}")
    return PolicySpec(name, "controller", ARM_ENV_IDS[CONTROLLER_ARMS[name][0]])


def agent_spec(path, algo: str | None = None, env_id: str | None = None, name: str | None = None,
               trust_model_file: bool = False) -> PolicySpec:
    """The spec of a model file, its algorithm and env id read from the file (or its run's
    config / the manifest) and checked against ``algo`` and ``env_id`` when given."""
    path = pathlib.Path(path)
    algo, env_id, meta, _ = describe(path, algo, env_id, trust_model_file)
    if name is None:
        name = f"{algo}:{path.stem}" + ("+residual" if is_residual(env_id) and "resid" not in path.stem else "")
    kwargs = (meta or {}).get("env_kwargs")
    if kwargs is not None and not isinstance(kwargs, dict):
        raise ConfigError(f"{str(path)!r}: its metadata's env_kwargs is not a mapping ({kwargs!r})")
    return PolicySpec(name, "agent", env_id, algo, str(path), trust_model_file, interface_kwargs(kwargs))


def parse_agent(text: str, trust_model_file: bool = False) -> PolicySpec:
    """``[algo=]path.zip[@env_id]``: the algorithm and env id default to what the file says."""
    algo, rest = (text.split("=", 1) if "=" in text else (None, text))
    env_id = None
    if "@" in rest:
        rest, env_id = rest.rsplit("@", 1)
    if algo is not None and algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {algo!r} in --agent {text!r}; choose from {', '.join(ALGOS)}")
    if env_id is not None and env_id not in ENV_IDS:
        raise ConfigError(f"unknown env id {env_id!r} in --agent {text!r}; choose from {', '.join(ENV_IDS)}")
    if not rest:
        raise ConfigError(f"--agent takes [algo=]path.zip[@env_id], got {text!r}")
    return agent_spec(rest, algo, env_id, trust_model_file=trust_model_file)


def pretrained_specs(directory: pathlib.Path = PRETRAINED_DIR) -> list[PolicySpec]:
    specs = []
    for e in load_manifest(directory):
        if not pathlib.Path(e["path"]).is_file():
            raise ConfigError(f"the manifest lists {e['file']!r} but it is not in {str(directory)!r}")
        specs.append(agent_spec(e["path"], e.get("algo"), e.get("env_id"), name=e.get("name")))
    return specs


def export_for_shipping(algo: str, source, destination) -> int:
    """Save a trained model without its optimizers' moment estimates; returns the size.

    Half of an SB3 zip is Adam's state, which inference does not use; the exported file
    still loads with ``<Algo>.load`` (fresh optimizers), but resume training from the run
    folder's checkpoints, not from it.
    """
    spec = agent_spec(source, algo)
    env = make_env(spec, {})  # the env of its interface (observation, base)
    model = load_agent(source, env, algo, spec.env_id).model
    env.close()
    meta = read_metadata(source) or {"env_kwargs": {}}
    for name in ("actor", "critic", "policy"):
        part = getattr(model, name, None)
        optimizer = getattr(part, "optimizer", None)
        if optimizer is not None:
            optimizer.state.clear()
    if getattr(model, "ent_coef_optimizer", None) is not None:
        model.ent_coef_optimizer.state.clear()
    model.save(destination)
    write_metadata(destination, algo, spec.env_id, meta.get("env_kwargs", {}), exported_from=str(source))
    return pathlib.Path(destination).stat().st_size


def make_env(spec: PolicySpec, env_kwargs: dict):
    """The env of ``spec``'s policy for a case of ``env_kwargs``, with the policy's interface."""
    return gym.make(spec.env_id, **case_env_kwargs(spec.env_kwargs, env_kwargs))

"""The arms and env ids the agents' tools train, evaluate and ship on (one place, below every command).

Everything here is read from Gymnasium's registry and the arms' descriptions
(:data:`flexarm_env.tasks.reach.REACH_ARMS`, :data:`agents.residual.RESIDUAL_ENVS`): a new
chain arm registered by flexarm_env, with its residual env, needs no edit here.

* :data:`ARM_ENV_IDS`: each arm's env (``one-link``: FlexArm-v0; a chain arm: the id
  registered with ``kwargs == {"arm": arm}``, e.g. FlexArm3-v0 for ``three-link``);
* :func:`arm_of_id`: the arm of an env id (a residual env's: that of the env it wraps);
* :data:`ENV_IDS`: every env id an agent may be trained on (each arm's env and its residual envs).
"""

from __future__ import annotations

import gymnasium as gym

import flexarm_env  # noqa: F401  (registers the arms' envs)
from flexarm_env.envs import ENV_ID as ONE_LINK_ENV_ID
from flexarm_env.tasks.reach import REACH_ARMS
from flexarm_env.tasks.slew import DEFAULT_HORIZON as ONE_LINK_HORIZON

from .residual import RESIDUAL_ENVS

__all__ = ["ONE_LINK", "ONE_LINK_ENV_ID", "ARMS", "ARM_ENV_IDS", "ENV_IDS", "arm_of_id", "arm_slug",
           "controller_family", "horizon_of", "residual_id_of", "is_residual"]

#: The slewing arm of FlexArm-v0 and its variants (a single joint): the default arm.
ONE_LINK = "one-link"


def _chain_env_id(arm: str) -> str:
    """The id registered for the reach on ``arm`` with the arm's defaults (no other keyword argument)."""
    for env_id, spec in gym.registry.items():
        if dict(spec.kwargs or {}) == {"arm": arm}:
            return env_id
    raise LookupError(f"no env is registered for the {arm} arm (kwargs {{'arm': {arm!r}}})")


#: Each arm's env id: the one-link arm's, then the chains' (in the order of REACH_ARMS).
ARM_ENV_IDS = {ONE_LINK: ONE_LINK_ENV_ID, **{arm: _chain_env_id(arm) for arm in REACH_ARMS}}
#: The arms' names.
ARMS = tuple(ARM_ENV_IDS)


def is_residual(env_id: str) -> bool:
    """True for a residual env (:data:`agents.residual.RESIDUAL_ENVS`)."""
    return env_id in RESIDUAL_ENVS


def arm_of_id(env_id: str) -> str:
    """The arm (a name of :data:`ARMS`) of a registered flexarm env id: a residual env's is that
    of the env it wraps, a chain's its registration's ``arm``, FlexArm-v0's (and its variants')
    ``one-link``. ValueError for an id that is not a flexarm env."""
    if env_id in RESIDUAL_ENVS:
        return arm_of_id(RESIDUAL_ENVS[env_id][0])
    try:
        spec = gym.spec(env_id)
    except gym.error.Error:
        raise ValueError(f"unknown env id {env_id!r}") from None
    arm = (spec.kwargs or {}).get("arm")
    if arm is not None:
        if arm not in ARM_ENV_IDS:
            raise ValueError(f"{env_id!r} is registered on the arm {arm!r}, which the agents do not know")
        return arm
    if spec.entry_point == gym.spec(ONE_LINK_ENV_ID).entry_point:
        return ONE_LINK
    raise ValueError(f"{env_id!r} is not a flexarm env")


def residual_id_of(env_id: str) -> str:
    """The residual env on ``env_id``'s arm (``env_id`` itself if it is one). ValueError if there is none."""
    if env_id in RESIDUAL_ENVS:
        return env_id
    for residual, (inner, _) in RESIDUAL_ENVS.items():
        if inner == env_id:
            return residual
    raise ValueError(f"no residual env is registered on {env_id!r}")


def arm_slug(arm: str) -> str:
    """The arm's name in identifiers and file names: ``two_link`` for ``two-link``."""
    return arm.replace("-", "_")


def controller_family(arm: str) -> str:
    """The arm's key in :data:`controllers.registry.ARMS`: ``chain`` for every chain arm."""
    return "chain" if arm in REACH_ARMS else ONE_LINK


def horizon_of(arm: str) -> float:
    """The arm's default episode length [s] (FlexArm-v0's slew, or the chain arm's reach)."""
    return REACH_ARMS[arm].horizon if arm in REACH_ARMS else ONE_LINK_HORIZON


#: Every env id an agent may be trained on (a model file's ``env_id`` is one of them): per arm, its
#: env, then the residual envs on it.
ENV_IDS = tuple(e for arm_id in ARM_ENV_IDS.values()
                for e in (arm_id, *(r for r, (inner, _) in RESIDUAL_ENVS.items() if inner == arm_id)))

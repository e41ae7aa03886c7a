"""The env ids the agents' tools train, evaluate and ship on (one place, below every command)."""

from __future__ import annotations

__all__ = ["ENV_IDS", "TWO_LINK_ENV_IDS"]

#: The two-link arm's env ids (their evaluation cases and controllers are its own).
TWO_LINK_ENV_IDS = ("FlexArm2-v0", "FlexArm2Residual-v0")
#: Every env id an agent may be trained on (a model file's ``env_id`` is one of them).
ENV_IDS = ("FlexArm-v0", "FlexArmResidual-v0", *TWO_LINK_ENV_IDS)

"""Stable-Baselines3 agents on FlexArm-v0: training and evaluation (the ``flexarm`` command).

Importing it registers the residual envs (:data:`agents.residual.RESIDUAL_ENVS`: residual RL on
composite control, ``FlexArmResidual-v0`` on FlexArm-v0 and one on each chain arm, e.g.
``FlexArm3Residual-v1`` on FlexArm3-v0).
"""

from .residual import register as _register_residual

_register_residual()

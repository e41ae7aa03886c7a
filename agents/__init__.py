"""Stable-Baselines3 agents on FlexArm-v0: training and evaluation (the ``flexarm`` command).

Importing it registers ``FlexArmResidual-v0`` (residual RL on composite control).
"""

from .residual import register as _register_residual

_register_residual()

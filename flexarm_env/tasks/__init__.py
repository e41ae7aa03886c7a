"""The tasks: what each flexarm task asks of the arm, as numbers, for the env and the controllers alike.

One module per concept, each constant defined once here and read by both the Gymnasium
layer (:mod:`flexarm_env.envs`, which builds its episodes, observations and rewards from
them) and everything that acts on or judges a task without an env (:mod:`controllers`,
the agents' tools, the benchmarks):

* :mod:`.slew`: the one-link slew of FlexArm-v0 (horizon, control period, torque limit,
  episode steps, observation scales, state bounds, settling bands, :func:`~.slew.angle_band`);
* :mod:`.reach`: the two-link reach of FlexArm2-v0 (arm, torque limits, horizon, control
  period, episode steps, joints, joint-angle bound, scales and bounds);
* :mod:`.observation`: the layouts of the full-state observations and their decoding
  (:class:`~.observation.ObservationSpec`, :class:`~.observation.ObservationSpec2`);
* :mod:`.limits`: the argument ranges every task shares (the torque limit's).

This layer sits below the controllers and the envs: it imports numpy, :mod:`flexarm_env.model`
and :mod:`flexarm_env.validation` only, never Gymnasium, torch or :mod:`flexarm_env.envs`
(``tests/test_layers.py`` checks it).
"""

from . import limits, observation, reach, slew

__all__ = ["limits", "observation", "reach", "slew"]

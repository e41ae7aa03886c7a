"""The reach on a flexible chain: FlexArm2-v0 (De Luca and Siciliano's two-link arm) and FlexArm3-v0 (three links).

:class:`~flexarm_env.envs.arm_env.ArmEnv` with the reach task, for every chain: its
configuration is a :class:`~flexarm_env.envs.chain_config.ChainConfig` (``arm`` names the arm),
its task a :class:`~flexarm_env.envs.reach_task.ReachTask`, which holds the physics, an
:class:`~flexarm_env.simulation.MBDSimulator` on the assembled arm
(:func:`~flexarm_env.model.chain.chain_arm`).
"""

from __future__ import annotations

import numpy as np

from .arm_env import ArmEnv
from .chain_config import ChainConfig
from .env_arguments import argument_table, env_signature
from .reach_task import ReachTask

__all__ = ["ChainEnv"]


class ChainEnv(ArmEnv):
    """
    ## Description

    A planar chain of flexible links in the horizontal plane (no gravity), on the validated
    multibody model (HHT-alpha, Newton to tolerance), each link bending in its clamped-mass
    modes with geometric stiffening. The task: from rest at ``initial`` joint angles, reach
    the ``target`` joint angles and stop there with every link at rest. The arms (``arm``):

    * ``"two-link"`` (FlexArm2-v0): De Luca and Siciliano (IEEE Trans. SMC 21(4), 1991): two
      0.5 m links (0.1 kg each, EI = 1 N m^2), a hub (0.1 kg m^2) at the shoulder, a 1 kg
      joint-2 motor at link 1's tip (rotor 0.1 kg m^2; stator 1e-2 kg m^2, which the paper
      does not have: docs/two_link_stator.md), a 0.1 kg payload; 2 + 2 modes (0.47, 1.77 Hz
      and 2.18, 15.91 Hz); torques 0.3 and 0.1 N m; target (90, 45) degrees; 8 s.
    * ``"three-link"`` (FlexArm3-v0): :data:`~flexarm_env.model.arms.THREE_LINK`, the two-link
      arm with a third 0.5 m link behind a 0.5 kg wrist motor; 2 + 2 + 2 modes; torques 0.3,
      0.15 and 0.05 N m; target (45, 30, 30) degrees; 10 s.

    ## Action Space

    ``Box(-1, 1, (n_j,), float32)``: the joint torques (shoulder first) divided by
    ``max_torque``, held over the control period. Finite values outside [-1, 1] are clipped;
    NaN, infinity, another shape or what is not a real number (complex, a string, bytes, a
    boolean, an object) raises ``ValueError`` before anything changes.

    ## Observation Space

    ``Box(float32)``, finite bounds. With ``observation="state"`` (default), the full state,
    each entry a physical value divided by a fixed scale (n_j joints, n modes):

    | entries | observation                                  | unit  | scale         | bound |
    |---------|----------------------------------------------|-------|---------------|-------|
    | n_j     | joint angle errors (shoulder first)          | rad   | pi/2          | 2 pi  |
    | n_j     | joint rates                                  | rad/s | 1             | 10    |
    | n       | modal coordinates (link 1's first)           | m     | 0.01 r_i      | 0.15 r_i |
    | n       | modal rates                                  | m/s   | 0.01 omega_i r_i | 1.5 omega_i r_i |
    | n_j     | tip deflections (each in its link's frame)   | m     | 0.01          | 0.15  |
    | n_j     | target joint angles                          | rad   | pi/2          | 2 pi  |

    Joint k's angle is link k's root against link k-1's tip cross-section; ``r_i =
    sqrt(K_11 / K_ii)`` of the mode's link (the amplitude with the strain energy of the same
    deflection of its first mode), ``omega_i`` its clamped frequency.
    ``env.unwrapped.observation_spec.decode(obs)`` gives the physical values back, by name.
    ``observation_noise`` adds Gaussian noise (observation units) to all but the targets.

    With ``observation="sensors"``: the encoders (angle minus target, rate) of every joint,
    a strain gauge at each link's root, an accelerometer at each link's tip (across the link,
    in its frame) and the targets: 5 n_j channels, the noise of FlexArm-v0's sensors
    (:mod:`flexarm_env.envs.sensors`) times ``sensor_noise``, clipped to their bounds.

    ## Rewards

    Per control step of length dt_c, with e_j the joint errors, delta_k the tip deflections,
    u_j the actions, the settling bands e_b,j = 2 % of each joint's commanded step (at least
    1e-3 rad) and delta_b = 1 mm:

        r = -dt_c [ w_angle sum |e_j|/e_b,j + w_tip sum |delta_k|/delta_b + w_rate sum dtheta_j^2
                    + w_torque sum u_j^2 + w_settle 1(not settled) ]

    each term in ``info`` (``reward_angle`` ... ``reward_settle``, ``reward_termination``);
    settled is every joint in its band and every tip within 1 mm (``info["settled"]``).

    ## Starting State

    At rest, undeformed, at ``initial`` (all zero), target ``target``;
    ``initial_range`` and ``target_range`` draw them at every reset from ``self.np_random``
    (initial first): ``FlexArm2Goals-v0`` draws targets in +-90 degrees for both joints.
    ``reset(options={"target": ..., "initial": ...})`` pins them, checked before anything changes.
    As on FlexArm-v0, a joint step (target minus initial angle) over 2 pi is a ``ValueError``,
    from the arguments, or from reset options against any start or target the config may draw.

    ## Episode End

    * Truncation at ``horizon`` (the arm's: 8 s, 800 steps, on two links).
    * Termination: the state leaves its bounds (``info["out_of_bounds"]``), or the simulator
      fails (``info["simulation_error"]``; the state is then the last good step's). The
      terminal step pays -(time left) x (the cost rate at the state bounds).

    ## Arguments

    ``gym.make("FlexArm2-v0", **kwargs)`` (or ``"FlexArm3-v0"``); each is checked at
    construction (``ValueError`` naming it); defaults:

    {arguments}

    ## Version History

    * v0: initial version (FlexArm2-v0, FlexArm2Goals-v0, FlexArm3-v0).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 100}
    task_class = ReachTask

    def __init__(self, render_mode: str | None = None, *, config: ChainConfig | None = None, **kwargs):
        super().__init__(render_mode, task=self.task_class, config=config, **kwargs)

    @property
    def system(self):
        """The assembled arm (:class:`~flexarm_env.model.MultibodySystem`)."""
        return self.task.system

    @property
    def simulator(self):
        """The arm's :class:`~flexarm_env.simulation.MBDSimulator` (the task's ``physics``)."""
        return self.task.physics

    def tip_position(self) -> np.ndarray:
        """The payload's position in the plane [m] (the last link's deformed tip)."""
        nj = self.n_joints
        return self.task.readout[3 * nj:3 * nj + 2].copy()


ChainEnv.__init__.__signature__ = env_signature(ChainConfig)
ChainEnv.__doc__ = ChainEnv.__doc__.replace("{arguments}", argument_table(
    ChainConfig, 'None, "rgb_array" (uint8 H x W x 3 frames) or "human" (a window, needs pygame)'))

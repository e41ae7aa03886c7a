"""FlexArm-v0: slew a one-link flexible arm to a target angle without exciting its beam.

The env is :class:`~flexarm_env.envs.arm_env.ArmEnv` with the slew task (dm_control's
physics / task / env split): its configuration is a
:class:`~flexarm_env.envs.config.FlexArmConfig`, its task a
:class:`~flexarm_env.envs.slew_task.SlewTask`, which holds the physics, an
:class:`~flexarm_env.simulation.MBDArm` or :class:`~flexarm_env.simulation.LagrangeArm`.
"""

from __future__ import annotations

from .arm_env import ArmEnv
from .config import FlexArmConfig
from .env_arguments import argument_table, env_signature
from .slew_task import SlewTask

__all__ = ["FlexArmEnv"]


class FlexArmEnv(ArmEnv):
    """
    ## Description

    A one-link flexible arm in the horizontal plane, the numerical example of Elbadawy and
    Mehrez: a hub (0.5 kg m^2) pinned to the ground and driven by a joint torque, a 1.2 m
    beam (0.2 kg, EI = 60 N m^2) clamped to it, and a payload (0.1 kg, 0.001 kg m^2) at the
    tip. The task is the paper's: slew from rest at 0 to the target angle (90 degrees) and
    stop there with the beam at rest, as fast as possible. Underneath runs the multibody
    DAE model (floating frame of reference, clamped-mass modes, geometric stiffening)
    integrated by HHT-alpha with Newton-Raphson to tolerance (``model="mbd"``), or the
    Lagrange ODE model (``model="lagrange"``), both validated against each other.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: the joint torque divided by ``max_torque``.

    | index | action       | unit          | range   |
    |-------|--------------|---------------|---------|
    | 0     | joint torque | max_torque N m| [-1, 1] |

    The torque is held over the control period (``control_dt``, a whole number of
    simulator steps ``dt``). An action has shape (1,) (or is a scalar); finite values
    outside [-1, 1] are clipped; NaN, infinity, another shape or what is not a real number
    (complex, a string, bytes, a boolean, an object) raises ``ValueError`` before anything
    changes. The default ``max_torque`` = 20 N m
    lets the time-optimal rest-to-rest slew of 90 degrees take 0.49 s, about two and a
    half periods of the first flexible mode (5.1 Hz): fast enough that vibration is the
    problem to solve, with room to spare for the classical controllers' peak torques.

    ## Observation Space

    ``Box(float32)``, finite bounds. With ``observation="state"`` (default) it is the full
    state, each entry a physical value divided by a fixed scale (``n`` modes):

    | index     | observation                        | unit  | scale          | bound  |
    |-----------|------------------------------------|-------|----------------|--------|
    | 0         | angle error theta - theta*         | rad   | pi/2           | 2 pi   |
    | 1         | joint rate                         | rad/s | 10             | 20     |
    | 2..1+n    | modal coordinates q_i              | m     | q_s,i          | q_b,i  |
    | 2+n..1+2n | modal rates                        | m/s   | omega_i q_s,i  | omega_i q_b,i |
    | 2+2n      | tip deflection (hub frame, CCW +)  | m     | 0.01           | 0.25   |
    | 3+2n      | target angle theta*                | rad   | pi/2           | 2 pi   |

    ``q_s,i`` is mode i's quasi-static deflection under the full torque's acceleration
    (4.9 cm, 0.12 mm for the paper's arm), ``omega_i`` its clamped frequency, and ``q_b,i``
    = 0.25 m sqrt(K_11 / K_ii). ``env.unwrapped.observation_spec.decode(obs)`` gives the
    physical values back, so a controller can act on observations alone.
    ``observation_noise`` adds Gaussian noise of that standard deviation (in observation
    units) to every entry but the target. With ``observed_modes`` m < ``n_modes`` the arm
    is simulated with all ``n_modes`` and the observation holds the first m modes only
    (n = m in the table; the tip deflection is still the whole beam's): a plant richer
    than the observation, for training and testing against unmodelled dynamics
    (``FlexArmUnmodelled-v0``: 4 simulated, 2 observed). Clamped-mass modes do not depend
    on how many are kept, so the observation means and scales exactly what the m-mode
    arm's does.

    With ``observation="sensors"``, what a laboratory arm measures, each channel with
    Gaussian noise (standard deviations times ``sensor_noise``): six channels, the hub
    encoder's angle minus the target and its rate, the root bending strain, the tip
    acceleration along and across the beam (hub frame) and the target angle. Their units,
    scales and noise are tabulated in :mod:`flexarm_env.envs.sensors`. Values beyond the
    bounds are clipped to them.

    ## Rewards

    Per control step of length dt_c, with e = theta - theta*, delta the tip deflection,
    tau the torque, the settling bands e_b = 2 % of the commanded step (at least 1e-3 rad)
    and delta_b = 1 mm:

        r = -dt_c [ w_angle |e|/e_b + w_tip |delta|/delta_b + w_rate (dtheta/10)^2
                    + w_torque (tau/max_torque)^2 + w_settle 1(|e| > e_b or |delta| > delta_b) ]

    The last term costs ``w_settle`` (10) per second spent outside the settling band, so
    the return counts settling time, the quantity the evaluation metrics reward; the L1
    terms guide towards it. (With a weight of 1 the returns of composite control and of
    the ZVD-shaped slew, which settles 0.43 s sooner, differed by 0.2; with 10 the
    classical baselines rank by settling time, vibration still counted.) Each term is in
    ``info`` (``reward_angle``, ``reward_tip``, ``reward_rate``, ``reward_torque``,
    ``reward_settle``, ``reward_termination``) and the reward is their sum.

    ## Starting State

    At rest, beam undeformed, at ``initial_angle`` (0), target ``target`` (pi/2), nominal
    payload; ``reset(options=...)`` accepts ``target``, ``initial_angle`` [rad],
    ``payload_mass`` [kg] and ``payload_inertia`` [kg m^2] (in the ranges of
    ``ArmParameters``), all checked before anything changes. With ``payload_mass_range`` or
    ``payload_inertia_range`` the payload is drawn uniformly from them at every reset
    (domain randomisation, off by default). The task family: ``initial_angle_range`` draws
    the start, ``step_range`` the slew |theta* - theta_0| and ``step_sign="either"`` its
    direction; with ``step_range`` or ``step_sign`` the target is the start plus the signed
    step, otherwise it stays ``target``. Draws come in a fixed order (payload mass, payload
    inertia, start, step, sign), every reset, from ``self.np_random`` only; reset options
    then replace what they name (a pinned ``initial_angle`` keeps the drawn step). The
    clamped-mass modes stay those of the nominal payload, so observations mean the same
    for every payload.

    Registered variants (``flexarm_env.envs.VARIANTS``): ``FlexArmTargets-v0``, slews of 15
    to 180 degrees either way from a start anywhere in +-180 degrees, payload 0 to 0.3 kg;
    ``FlexArmUnmodelled-v0``, the nominal task on 4 simulated modes, 2 observed;
    ``FlexArmTargetsUnmodelled-v0``, both.

    ## Episode End

    * Truncation: at ``horizon`` (3 s, 600 steps; ``max_episode_steps`` is set at
      registration: pass ``max_episode_steps=round(horizon / control_dt)`` to
      ``gym.make`` with another horizon or control period).
    * Termination: the state leaves its bounds (``info["out_of_bounds"]`` names which), or
      the simulator fails (``SimulationError``, its message in
      ``info["simulation_error"]``); the observation and ``info`` then show the state
      of the last good simulator step (``info["time"]`` its time). The terminal step
      pays ``reward_termination`` = -(time left) x (cost rate at the state bounds), so
      ending early never pays.

    ``step`` raises only for an invalid action; a valid one always returns.

    ## Arguments

    ``gym.make("FlexArm-v0", **kwargs)``; numbers may be Python or numpy scalars, each is
    checked at construction (``ValueError`` naming it and its value), with the observation
    bounds that follow from them (finite float32 numbers); defaults:

    {arguments}

    ## Version History

    * v0: initial version (what bumps the version: ``CHANGELOG.md``, "Versions of the environments").
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 200}
    #: The task (episode start, observation, reward, termination, info, the simulated arm): a subclass
    #: with another task class is another env on the same loop (the batched env follows its ``env_class``).
    task_class = SlewTask

    def __init__(self, render_mode: str | None = None, *, config: FlexArmConfig | None = None, **kwargs):
        super().__init__(render_mode, task=self.task_class, config=config, **kwargs)

    @property
    def params(self):
        """The arm's :class:`~flexarm_env.model.ArmParameters` (n_modes, stiffening applied)."""
        return self.config.params


FlexArmEnv.__init__.__signature__ = env_signature(FlexArmConfig)
FlexArmEnv.__doc__ = FlexArmEnv.__doc__.replace("{arguments}", argument_table(
    FlexArmConfig, 'None, "rgb_array" (uint8 H x W x 3 frames) or "human" (a window, needs pygame)',
    lambda name, default: "pi/2" if name == "target" else repr(default)))


"""A plain PD joint controller: T = J (kp (theta* - theta) - kv dtheta/dt).

J is the rigid arm's inertia about the joint (from the controller's model), so with the
same kp, kv the PD is feedback linearization without the configuration-dependent terms.
"""

from __future__ import annotations

from .one_link import OneLinkController

__all__ = ["PDController"]


class PDController(OneLinkController):
    r"""A PD joint loop scaled by the rigid arm's inertia :math:`J` about the joint [kg m^2].

    .. math::

        T = J\,[k_p(\theta_d - \theta) - k_v\dot\theta]

    Parameters
    ----------
    *args, **kwargs
        Those of :class:`~controllers.one_link.OneLinkController` (target [rad], initial angle [rad],
        ``max_torque`` [N m], ``params``, ``observation_spec``, ``control_dt`` [s], ``model``).
    kp : float, optional
        Joint-loop proportional gain [1/s^2] (default: the rule of
        :func:`~controllers.gains.gains_from_first_mode`).
    kv : float, optional
        Joint-loop rate gain [1/s] (default: the same rule).
    separation : float, optional
        :math:`\omega_1 / \omega_c` of the gain rule [-] (default 5), when kp or kv is not given.

    Attributes
    ----------
    inertia : float
        :math:`J` [kg m^2], ``ArmParameters.rigid_inertia`` of the controller's model.
    """

    name = "PD"
    time_invariant = True  # a law of the observation: predict() needs no state

    def __init__(self, *args, kp: float | None = None, kv: float | None = None, separation: float = 5.0, **kwargs):
        super().__init__(*args, **kwargs)
        self._joint_gains(kp, kv, separation)
        self.inertia = self.model.params.rigid_inertia

    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
        """Joint torque [N m] before saturation; the parameters are those of :meth:`OneLinkController.control`."""
        return self.inertia * (self.kp * (target - theta) - self.kv * theta_dot)

r"""Feedback linearization in multibody form (eqs. 5-8 of the paper).

With the commanded accelerations

.. math::

    a_q = [\,0 \;\; 0 \;\; \ddot\theta_d + k_v(\dot\theta_d - \dot\theta) + k_p(\theta_d - \theta)
           \;\; 0 \cdots 0\,]^T \qquad (8)

the generalized force that makes :math:`\ddot q = a_q` in eq. 3 is

.. math::

    F = M(q)\,a_q + K q + \varphi_q^T\lambda - Q_v(q, \dot q),

evaluated with the controller's own model at the measured state. (The paper prints eq. 6
as :math:`F = M a_q - \varphi_q^T\lambda + Q_v`; substituted into its eq. 5,
:math:`M\ddot q + \varphi_q^T\lambda - Q_v = F`, that would not give eq. 7, so the signs
here are the consistent ones.) The arm is under-actuated: F can only act through the
joint torque. The multipliers take the constrained directions (the pin's reaction), the
joint torque is F's component on the actuated coordinate, and the flexible rows, which
no actuator reaches, are left to respond.

How the flexible coordinates are treated: like the paper's eq. 8, the commanded modal
accelerations are zero. The torque is then the one that would move a beam whose
deflection does not accelerate, T = I_thth(q) a_theta + (Coriolis), with I_thth the
configuration-dependent rotary inertia about the joint. Commanding the true, coupled
joint acceleration instead (inverting through the flexible dynamics) would make the
joint track exactly but leave the modes as undamped zero dynamics; with eq. 8 as written
the joint loop stays collocated (a PD with inertia compensation), which is passive and
bleeds energy out of the beam through the joint damping.

Reference: a step (theta_d = target, zero rate and acceleration), as in the paper.
"""

from __future__ import annotations

import numpy as np

from .one_link import OneLinkController

__all__ = ["FeedbackLinearization"]


class FeedbackLinearization(OneLinkController):
    r"""The paper's feedback linearization in multibody form (eqs. 5-8), for a step to the target.

    .. math::

        T = [M(q)\,a_q + K q + \varphi_q^T\lambda - Q_v(q, \dot q)]_\theta, \qquad
        a_\theta = k_p(\theta_d - \theta) - k_v\dot\theta,

    the modal accelerations of :math:`a_q` zero (see the module docstring).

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
    """

    name = "feedback linearization"
    time_invariant = True  # a law of the observation: predict() needs no state

    def __init__(self, *args, kp: float | None = None, kv: float | None = None, separation: float = 5.0, **kwargs):
        super().__init__(*args, **kwargs)
        self._joint_gains(kp, kv, separation)
        self._zeros = np.zeros(len(self.model.flex))

    def commanded_acceleration(self, theta, theta_dot, target) -> float:
        r"""Eq. 8 for a step to ``target``: :math:`a_\theta = k_p(\theta_d - \theta) - k_v\dot\theta`.

        Parameters
        ----------
        theta : float
            Joint angle [rad].
        theta_dot : float
            Joint rate [rad/s].
        target : float
            Joint angle to reach, :math:`\theta_d` [rad].

        Returns
        -------
        float
            Commanded joint acceleration [rad/s^2].
        """
        return self.kp * (target - theta) - self.kv * theta_dot

    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
        """Joint torque [N m] of the eq. 8 accelerations by inverse dynamics, before saturation.

        The parameters are those of :meth:`OneLinkController.control` (``t`` and ``initial_angle``
        are not read).
        """
        a_theta = self.commanded_acceleration(theta, theta_dot, target)
        qq, qqd = self.model.configuration(theta, q, theta_dot, q_dot)
        T, _, _ = self.model.inverse_dynamics(qq, qqd, np.concatenate([[a_theta], self._zeros]))
        return T

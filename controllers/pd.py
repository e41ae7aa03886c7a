"""A plain PD joint controller: T = J (kp (theta* - theta) - kv dtheta/dt).

J is the rigid arm's inertia about the joint (from the controller's model), so with the
same kp, kv the PD is feedback linearization without the configuration-dependent terms.
"""

from __future__ import annotations

from .base import Controller

__all__ = ["PDController"]


class PDController(Controller):
    name = "PD"
    time_invariant = True  # a law of the observation: predict() needs no state

    def __init__(self, *args, kp: float | None = None, kv: float | None = None, separation: float = 5.0, **kwargs):
        super().__init__(*args, **kwargs)
        self._joint_gains(kp, kv, separation)
        self.inertia = self.model.params.rigid_inertia

    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
        return self.inertia * (self.kp * (target - theta) - self.kv * theta_dot)

"""Physical parameters of the one-link flexible arm of Elbadawy and Mehrez (section 4).

The arm moves in the horizontal plane (no gravity): a hub of inertia ``J_h`` pinned to
the ground and driven by the joint torque, a uniform Euler-Bernoulli beam clamped to the
hub, and a payload (mass ``M_p``, rotary inertia ``J_p``) fixed to the beam tip.

Variants are made with :func:`dataclasses.replace`::

    heavy = dataclasses.replace(ArmParameters(), payload_mass=0.3)
"""

from __future__ import annotations

import dataclasses

from ..validation import flag, integer, real

__all__ = ["ArmParameters", "MAX_MODES", "PARAMETER_RANGES"]

#: Largest number of assumed modes the model accepts.
MAX_MODES = 8

#: Accepted range of each physical parameter, (low, high, unit), bounds included. Wide
#: enough for any arm from a micro-cantilever to a space manipulator (the Canadarm2: 17 m,
#: 1.8 t, payloads of 116 t), narrow enough that the assembled matrices, the natural
#: frequencies and the observation scales stay far from float64 over- and underflow.
PARAMETER_RANGES = {
    "beam_mass": (1e-6, 1e6, "kg"),  # 1 mg (a micro-cantilever) to a 1000 t boom
    "length": (1e-3, 100.0, "m"),  # 1 mm to a 100 m boom
    "flexural_rigidity": (1e-6, 1e12, "N m^2"),  # a 0.1 mm polymer strip to a bridge girder (1 m steel I: 2e9)
    "payload_mass": (0.0, 1e6, "kg"),  # none to 1000 t
    "payload_inertia": (0.0, 1e8, "kg m^2"),  # none to 1000 t at a 10 m radius of gyration
    "hub_inertia": (0.0, 1e8, "kg m^2"),  # as the payload
    "damping_ratio": (0.0, 10.0, ""),  # ten times critical: no structure is damped more
}


@dataclasses.dataclass(frozen=True)
class ArmParameters:
    """Parameters of the one-link flexible arm; defaults are the paper's example.

    Attributes are in SI units. ``n_modes`` clamped-mass assumed modes describe the beam
    deflection; ``damping_ratio`` adds modal viscous damping
    ``C_ff = diag(2 zeta omega_i m_i)`` in the clamped-mass modes (omega_i, m_i: natural
    frequency and modal mass of the beam clamped at the hub).
    ``geometric_stiffening`` keeps the axial foreshortening of the bent beam in the
    kinetic energy (centrifugal stiffening); ``False`` gives the paper's linear-elastic
    floating-frame model. Each number must lie in its :data:`PARAMETER_RANGES` entry
    (``ValueError`` naming the field and the value otherwise); numpy scalars are accepted
    and stored as Python numbers.
    """

    beam_mass: float = 0.2  # [kg] M, uniform beam
    length: float = 1.2  # [m] L
    flexural_rigidity: float = 60.0  # [N m^2] EI
    payload_mass: float = 0.1  # [kg] M_p, at the tip
    payload_inertia: float = 0.001  # [kg m^2] J_p, about the tip
    hub_inertia: float = 0.5  # [kg m^2] J_h, about the joint axis
    n_modes: int = 2  # [-] assumed modes, 1..MAX_MODES
    damping_ratio: float = 0.0  # [-] modal damping ratio zeta
    geometric_stiffening: bool = True  # foreshortening (centrifugal stiffening) on

    def __post_init__(self) -> None:
        # Store plain Python numbers (np.float32 or np.int64 inputs are accepted).
        for name, (low, high, unit) in PARAMETER_RANGES.items():
            object.__setattr__(self, name, real(f"ArmParameters.{name}", getattr(self, name), low, high, unit=unit))
        object.__setattr__(self, "n_modes", integer("ArmParameters.n_modes", self.n_modes, 1, MAX_MODES))
        object.__setattr__(
            self, "geometric_stiffening", flag("ArmParameters.geometric_stiffening", self.geometric_stiffening)
        )

    @property
    def linear_density(self) -> float:
        """Mass per unit length rho*A [kg/m]."""
        return self.beam_mass / self.length

    @property
    def rigid_inertia(self) -> float:
        """Inertia about the joint of the rigid arm, J_h + M L^2/3 + M_p L^2 + J_p [kg m^2]."""
        L = self.length
        return self.hub_inertia + self.beam_mass * L**2 / 3 + self.payload_mass * L**2 + self.payload_inertia

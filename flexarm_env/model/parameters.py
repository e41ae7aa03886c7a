"""Physical parameters of the one-link flexible arm of Elbadawy and Mehrez (section 4).

The arm moves in the horizontal plane (no gravity): a hub of inertia ``J_h`` pinned to
the ground and driven by the joint torque, a uniform Euler-Bernoulli beam clamped to the
hub, and a payload (mass ``M_p``, rotary inertia ``J_p``) fixed to the beam tip.

Variants are made with :func:`dataclasses.replace`::

    heavy = dataclasses.replace(ArmParameters(), payload_mass=0.3)
"""

from __future__ import annotations

import dataclasses
import math

__all__ = ["ArmParameters", "MAX_MODES"]

#: Largest number of assumed modes the model accepts.
MAX_MODES = 8


def _check_positive(name: str, value: float, *, allow_zero: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"ArmParameters.{name} must be a real number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"ArmParameters.{name} must be finite, got {value!r}")
    if value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"ArmParameters.{name} must be {bound}, got {value!r}")


@dataclasses.dataclass(frozen=True)
class ArmParameters:
    """Parameters of the one-link flexible arm; defaults are the paper's example.

    Attributes are in SI units. ``n_modes`` clamped-mass assumed modes describe the beam
    deflection; ``damping_ratio`` adds modal viscous damping
    ``C_ff = diag(2 zeta omega_i m_i)`` in the clamped-mass modes (omega_i, m_i: natural
    frequency and modal mass of the beam clamped at the hub).
    ``geometric_stiffening`` keeps the axial foreshortening of the bent beam in the
    kinetic energy (centrifugal stiffening); ``False`` gives the paper's linear-elastic
    floating-frame model.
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
        _check_positive("beam_mass", self.beam_mass)
        _check_positive("length", self.length)
        _check_positive("flexural_rigidity", self.flexural_rigidity)
        _check_positive("payload_mass", self.payload_mass, allow_zero=True)
        _check_positive("payload_inertia", self.payload_inertia, allow_zero=True)
        _check_positive("hub_inertia", self.hub_inertia, allow_zero=True)
        _check_positive("damping_ratio", self.damping_ratio, allow_zero=True)
        if (
            isinstance(self.n_modes, bool)
            or not isinstance(self.n_modes, int)
            or not 1 <= self.n_modes <= MAX_MODES
        ):
            raise ValueError(
                f"ArmParameters.n_modes must be an integer in 1..{MAX_MODES}, got {self.n_modes!r}"
            )
        if not isinstance(self.geometric_stiffening, bool):
            raise ValueError(
                "ArmParameters.geometric_stiffening must be True or False, "
                f"got {self.geometric_stiffening!r}"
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

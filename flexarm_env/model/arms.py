"""The published arms, each one description of :class:`~flexarm_env.model.chain.ChainParameters`.

* :class:`ArmParameters`: the one-link arm of Elbadawy and Mehrez (section 4), the numerical
  example of the paper: a hub of inertia ``J_h`` pinned to the ground and driven by the joint
  torque, a uniform Euler-Bernoulli beam clamped to the hub, a payload (mass ``M_p``, rotary
  inertia ``J_p``) fixed to the beam tip, in the horizontal plane (no gravity);
  :meth:`ArmParameters.chain` gives its one-link chain. Variants are made with
  :func:`dataclasses.replace`: ``dataclasses.replace(ArmParameters(), payload_mass=0.3)``.
* :class:`TwoLinkParameters`: the two-link arm of De Luca and Siciliano (IEEE Trans. SMC 21(4),
  1991), in its paper's named fields; :meth:`TwoLinkParameters.chain` gives its chain. Its link
  frequencies, with the paper's bases, are 0.48 and 1.80 Hz (link 1), 2.18 and 15.91 Hz (link 2).
* :data:`THREE_LINK`: a three-link arm derived from it (no published three-link flexible arm
  gives every number this model needs): De Luca and Siciliano's first two links, joint-2 motor
  and payload, a third identical link (0.5 m, 0.2 kg/m, EI 1 N m^2) behind a wrist motor of
  half the elbow's mass and inertias (0.5 kg, rotor 0.05 kg m^2, stator 5e-3 kg m^2), and the
  elbow stator of FlexArm2-v0 (1e-2 kg m^2: the two-link arm's docs/two_link_stator.md).
"""

from __future__ import annotations

import dataclasses
import math

from ..validation import flag, integer, real
from .chain import ChainParameters
from .parameters import MAX_MODES, PARAMETER_RANGES

__all__ = ["ArmParameters", "TwoLinkParameters", "THREE_LINK"]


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

    def chain(self) -> ChainParameters:
        """The same arm as a one-link :class:`~flexarm_env.model.chain.ChainParameters` (the beam is
        link 1: its density ``beam_mass / length``)."""
        return ChainParameters(
            lengths=(self.length,), densities=(self.linear_density,), flexural_rigidities=(self.flexural_rigidity,),
            hub_inertia=self.hub_inertia, joint_masses=(), rotor_inertias=(), stator_inertias=(),
            payload_mass=self.payload_mass, payload_inertia=self.payload_inertia, n_modes=(self.n_modes,),
            geometric_stiffening=self.geometric_stiffening, damping_ratios=(self.damping_ratio,))


@dataclasses.dataclass(frozen=True)
class TwoLinkParameters:
    """The two-link arm (defaults: De Luca and Siciliano's), SI units; :meth:`chain` is its description."""

    link1_length: float = 0.5  # [m]
    link2_length: float = 0.5  # [m]
    link1_density: float = 0.2  # [kg/m] rho A
    link2_density: float = 0.2  # [kg/m]
    link1_flexural_rigidity: float = 1.0  # [N m^2] EI
    link2_flexural_rigidity: float = 1.0  # [N m^2]
    hub_inertia: float = 0.1  # [kg m^2] joint-1 rotor
    joint2_mass: float = 1.0  # [kg] joint-2 motor at link 1's tip
    rotor2_inertia: float = 0.1  # [kg m^2] joint-2 rotor, turning with link 2's base
    stator_inertia: float = 0.0  # [kg m^2] joint-2 stator, turning with link 1's tip (none in the paper)
    payload_mass: float = 0.1  # [kg]
    payload_inertia: float = 0.0005  # [kg m^2] about its centre, at link 2's tip
    n_modes: tuple[int, int] = (2, 2)  # clamped-mass modes of link 1 and link 2, each in [1, MAX_MODES]
    geometric_stiffening: bool = True

    def __post_init__(self):
        for f in dataclasses.fields(self):
            if f.name in ("n_modes", "geometric_stiffening"):
                continue
            v = getattr(self, f.name)
            positive = f.name.endswith(("length", "density", "rigidity"))
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or (v <= 0 if positive else v < 0):
                raise ValueError(f"{f.name} must be a {'positive' if positive else 'non-negative'} finite number, "
                                 f"got {v!r}")
            object.__setattr__(self, f.name, float(v))
        n = self.n_modes
        if isinstance(n, (str, bytes)) or not hasattr(n, "__len__") or len(n) != 2 or not all(
                isinstance(k, int) and not isinstance(k, bool) and 1 <= k <= MAX_MODES for k in n):
            raise ValueError(f"n_modes must be two integers in [1, {MAX_MODES}] (link 1, link 2), got {n!r}")
        object.__setattr__(self, "n_modes", (int(n[0]), int(n[1])))
        if not isinstance(self.geometric_stiffening, bool):
            raise ValueError(f"geometric_stiffening must be True or False, got {self.geometric_stiffening!r}")

    @property
    def link_masses(self) -> tuple[float, float]:
        """[kg]"""
        return self.link1_density * self.link1_length, self.link2_density * self.link2_length

    def chain(self) -> ChainParameters:
        """The same arm as a two-link :class:`~flexarm_env.model.chain.ChainParameters`."""
        return ChainParameters(
            lengths=(self.link1_length, self.link2_length), densities=(self.link1_density, self.link2_density),
            flexural_rigidities=(self.link1_flexural_rigidity, self.link2_flexural_rigidity),
            hub_inertia=self.hub_inertia, joint_masses=(self.joint2_mass,), rotor_inertias=(self.rotor2_inertia,),
            stator_inertias=(self.stator_inertia,), payload_mass=self.payload_mass,
            payload_inertia=self.payload_inertia, n_modes=self.n_modes,
            geometric_stiffening=self.geometric_stiffening)


#: The three-link arm of FlexArm3-v0 (module docstring), two clamped-mass modes per link.
THREE_LINK = ChainParameters(
    lengths=(0.5, 0.5, 0.5), densities=(0.2, 0.2, 0.2), flexural_rigidities=(1.0, 1.0, 1.0), hub_inertia=0.1,
    joint_masses=(1.0, 0.5), rotor_inertias=(0.1, 0.05), stator_inertias=(1e-2, 5e-3), payload_mass=0.1,
    payload_inertia=0.0005, n_modes=(2, 2, 2))

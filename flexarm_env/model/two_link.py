"""The two-link flexible arm of De Luca and Siciliano (IEEE Trans. SMC 21(4), 1991), assembled.

Horizontal plane, no gravity. Joint 1 (``shoulder``) turns hub 1, to which link 1 is clamped;
at link 1's tip sits joint 2: its stator (the 1 kg motor mass, and a stator inertia, which
the paper does not have: :attr:`TwoLinkParameters.stator_inertia`) welded to link 1, its
rotor (0.1 kg m^2) turning with link 2's base (``elbow``); the payload is welded to link 2's
tip. Every part is an existing body or joint of :mod:`flexarm_env.model`: no new physics.

Each link's assumed modes are its clamped-mass modes with, as tip body, what sits beyond
it lumped at its tip with the arm straight (:func:`link_tip_bodies`): for link 1 the
stator, the rotor, link 2 and the payload (1.2 kg and 0.133833 kg m^2 about link 1's tip
for the paper's arm, without a stator inertia); for link 2 the payload. Those bases give
the paper's link frequencies, 0.48 and 1.80 Hz (link 1) and 2.18 and 15.91 Hz (link 2).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np

from ..errors import ModeBasisWarning
from .assembly import Assembly
from .beam import BeamModes, clamped_mass_modes
from .bodies import FlexibleBeam, RigidBody
from .joints import GROUND, Revolute, Weld
from .parameters import MAX_MODES
from .system import MultibodySystem

__all__ = ["TwoLinkParameters", "link_tip_bodies", "link_mode_bases", "two_link_assembly", "two_link_arm",
           "two_link_readouts", "SHOULDER", "ELBOW", "LINKS", "READOUTS"]

#: The actuated joints and the flexible links, by name.
SHOULDER, ELBOW = "shoulder", "elbow"
LINKS = ("link1", "link2")


@dataclasses.dataclass(frozen=True)
class TwoLinkParameters:
    """The two-link arm (defaults: De Luca and Siciliano's), SI units."""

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


def link_tip_bodies(params: TwoLinkParameters) -> tuple[tuple[float, float], tuple[float, float]]:
    """((mass, inertia about the tip) beyond link 1, the same beyond link 2), the arm straight.

    Beyond link 1: the joint-2 stator and rotor (at the tip), link 2 (a uniform rod from the
    tip: m L^2 / 3) and the payload (m L^2 + J at L); beyond link 2: the payload.
    """
    _, m2 = params.link_masses
    L2 = params.link2_length
    mass1 = params.joint2_mass + m2 + params.payload_mass
    inertia1 = (params.stator_inertia + params.rotor2_inertia + m2 * L2**2 / 3
                + params.payload_mass * L2**2 + params.payload_inertia)
    return (mass1, inertia1), (params.payload_mass, params.payload_inertia)


def _warn_if_poor_basis(params: TwoLinkParameters) -> None:
    if params.stator_inertia == 0.0:
        warnings.warn("TwoLinkParameters.stator_inertia is 0: an elbow torque acts on link 1's bare tip slope and "
                      "excites every link-1 mode, which a truncated basis cannot carry (elbow-angle error 13 % with "
                      "2 link-1 modes, 2.4 % with 6); a stator inertia of 1e-3 kg m^2 converges in 3 modes "
                      "(docs/two_link_stator.md)", ModeBasisWarning, stacklevel=3)


def link_mode_bases(params: TwoLinkParameters) -> tuple[BeamModes, BeamModes]:
    """The clamped-mass modes of link 1 and link 2 with :func:`link_tip_bodies` as tip bodies.

    Warns (:class:`~flexarm_env.errors.ModeBasisWarning`) when the arm has no joint-2 stator
    inertia: an elbow torque then acts on link 1's bare tip slope and excites every link-1
    mode, so no truncated basis carries its response (docs/two_link_stator.md: the elbow
    angle's error falls like 1/n, 13 % with 2 modes, 2.4 % with 6).
    """
    _warn_if_poor_basis(params)
    (M1, J1), (M2, J2) = link_tip_bodies(params)
    return (clamped_mass_modes(params.link1_length, params.link1_density, params.link1_flexural_rigidity,
                               params.n_modes[0], M1, J1),
            clamped_mass_modes(params.link2_length, params.link2_density, params.link2_flexural_rigidity,
                               params.n_modes[1], M2, J2))


def two_link_assembly(params: TwoLinkParameters = TwoLinkParameters()) -> Assembly:
    """Hub 1 - link 1 - joint-2 stator | rotor - link 2 - payload (see the module docstring).

    Warns as :func:`link_mode_bases` does for an arm without a stator inertia.
    """
    _warn_if_poor_basis(params)
    (M1, J1), (M2, J2) = link_tip_bodies(params)
    m1, m2 = params.link_masses
    bodies = [
        RigidBody("hub1", 0.0, params.hub_inertia),
        FlexibleBeam(LINKS[0], params.link1_length, m1, params.link1_flexural_rigidity, n_modes=params.n_modes[0],
                     mode_tip_mass=M1, mode_tip_inertia=J1),
        RigidBody("stator2", params.joint2_mass, params.stator_inertia),
        RigidBody("rotor2", 0.0, params.rotor2_inertia),
        FlexibleBeam(LINKS[1], params.link2_length, m2, params.link2_flexural_rigidity, n_modes=params.n_modes[1],
                     mode_tip_mass=M2, mode_tip_inertia=J2),
        RigidBody("payload", params.payload_mass, params.payload_inertia),
    ]
    joints = [
        Revolute(SHOULDER, GROUND, "hub1"),
        Weld("clamp1", "hub1", LINKS[0], (0.0, 0.0), 0.0),
        Weld("mount2", LINKS[0], "stator2", params.link1_length, (0.0, 0.0)),
        Revolute(ELBOW, "stator2", "rotor2", (0.0, 0.0), (0.0, 0.0)),
        Weld("clamp2", "rotor2", LINKS[1], (0.0, 0.0), 0.0),
        Weld("tip", LINKS[1], "payload", params.link2_length, (0.0, 0.0)),
    ]
    return Assembly(bodies, joints)


def two_link_arm(params: TwoLinkParameters = TwoLinkParameters(), merge_welds: bool = True) -> MultibodySystem:
    """The assembled two-link arm (welded parts merged into their links by default)."""
    return two_link_assembly(params).build(params.geometric_stiffening, merge_welds)


#: The read-outs of :func:`two_link_readouts`, with their units.
READOUTS = {
    "shoulder_angle": "rad", "shoulder_rate": "rad/s", "elbow_angle": "rad", "elbow_rate": "rad/s",
    "link1_tip_deflection": "m", "link2_tip_deflection": "m", "tip_position": "m (x, y)",
}


def two_link_readouts(system: MultibodySystem) -> dict:
    """``{name: f(t, q, qd)}`` for :func:`~flexarm_env.simulation.simulate`'s ``readouts``: see :data:`READOUTS`.

    The joint angles and rates are the joints' relative angles (the elbow's: link 2's root
    against link 1's tip cross-section); each link's tip deflection is its transverse
    deflection phi(L)^T q in its own floating frame (clamped to its hub: the hub frame);
    the tip position is link 2's deformed tip, foreshortening included, in the plane [m].
    """
    for name in (SHOULDER, ELBOW):
        system.joint_index(name)  # a KeyError naming what this system lacks
    tips = []
    for link in LINKS:
        beam = system.beams.get(link)
        if beam is None:
            raise ValueError(f"{link!r} is not a flexible beam of this system: not a two-link arm")
        tips.append((system.modal_slice(link), system.point_data(link, beam.length).S.copy()))
    length2 = system.beams[LINKS[1]].length

    def joint(name, k):
        return lambda t, q, qd: system.joint_angle(name, q, qd)[k]

    def deflection(modal, shape):
        return lambda t, q, qd: float(shape @ q[modal])

    return {
        "shoulder_angle": joint(SHOULDER, 0), "shoulder_rate": joint(SHOULDER, 1),
        "elbow_angle": joint(ELBOW, 0), "elbow_rate": joint(ELBOW, 1),
        "link1_tip_deflection": deflection(*tips[0]), "link2_tip_deflection": deflection(*tips[1]),
        "tip_position": lambda t, q, qd: np.asarray(system.point_position(LINKS[1], length2, q)),
    }

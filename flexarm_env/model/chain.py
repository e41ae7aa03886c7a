"""A planar serial chain of flexible links, described by its parameters and assembled from bodies and joints.

Horizontal plane, no gravity. Link 1 is clamped to hub 1, which joint 1 (``shoulder``) turns
on the ground. At the tip of link k sits joint k+1: its stator (the motor's mass and a stator
inertia) welded to link k's tip, its rotor turning with link k+1's root, to which link k+1 is
clamped; the payload is welded to the last link's tip. Every part is an existing body or joint
of :mod:`flexarm_env.model`: no new physics, whatever the number of links.

Each link's assumed modes are its clamped-mass modes with, as tip body, what sits beyond it
lumped at its tip with the arm straight (:func:`link_tip_bodies`). The one description is
:class:`ChainParameters`; the published arms are instances of it
(:mod:`flexarm_env.model.arms`): De Luca and Siciliano's two-link arm, and a three-link arm.

Names, for an n-link chain: bodies ``hub1``, ``link1``, then per joint k = 2..n ``stator{k}``,
``rotor{k}``, ``link{k}``, then ``payload``; joints ``clamp1``, and per joint k ``mount{k}``
(stator on link k-1's tip), the revolute joint (:data:`JOINT_NAMES`: ``shoulder``, ``elbow``,
``wrist``, then ``joint4`` ...) and ``clamp{k}``, then ``tip``. The coordinates are the
assembly's (``link2.theta``, ``link1.q1`` ...).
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
from .parameters import MAX_MODES, PARAMETER_RANGES
from .system import MultibodySystem

__all__ = ["ChainParameters", "MAX_LINKS", "joint_names", "link_names", "link_tip_bodies", "link_mode_bases",
           "chain_assembly", "chain_arm", "chain_readouts"]

#: Most links a chain may have.
MAX_LINKS = 6
#: The revolute joints' names, from the ground out (``joint{k}`` beyond the third).
JOINT_NAMES = ("shoulder", "elbow", "wrist")
#: Largest modal damping ratio: ten times critical, as :data:`~flexarm_env.model.parameters.PARAMETER_RANGES`.
MAX_DAMPING_RATIO = PARAMETER_RANGES["damping_ratio"][1]
#: Ranges of the per-link and per-joint numbers: lengths, densities and rigidities positive.
_POSITIVE = ("lengths", "densities", "flexural_rigidities")
_PER_JOINT = ("joint_masses", "rotor_inertias", "stator_inertias")


def joint_names(n_links: int) -> tuple[str, ...]:
    """The names of an n-link chain's revolute joints, shoulder first."""
    return tuple(JOINT_NAMES[k] if k < len(JOINT_NAMES) else f"joint{k + 1}" for k in range(n_links))


def link_names(n_links: int) -> tuple[str, ...]:
    """``link1`` ... ``link{n}``."""
    return tuple(f"link{k + 1}" for k in range(n_links))


def _numbers(name: str, value, count: int, positive: bool) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != count:
        raise ValueError(f"{name} must be {count} numbers, got {value!r}")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not math.isfinite(v) or (v <= 0 if positive else v < 0):
            raise ValueError(f"{name}[{i}] must be a {'positive' if positive else 'non-negative'} finite number, "
                             f"got {v!r}")
        out.append(float(v))
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class ChainParameters:
    """A planar chain of n flexible links (SI units): per link, per joint beyond the shoulder, and the ends.

    ``joint_masses[k]``, ``stator_inertias[k]`` and ``rotor_inertias[k]`` are those of joint
    k+2, at link k+1's tip (so n-1 of each); ``n_modes[k]`` the clamped-mass modes of link k+1,
    each in [1, MAX_MODES]. A stator inertia of 0 leaves link k+1's tip slope bare under joint
    k+2's torque, which no truncated basis carries (:func:`link_mode_bases` warns).
    """

    lengths: tuple[float, ...]  # [m]
    densities: tuple[float, ...]  # [kg/m] rho A
    flexural_rigidities: tuple[float, ...]  # [N m^2] EI
    hub_inertia: float  # [kg m^2] joint-1 rotor
    joint_masses: tuple[float, ...]  # [kg] joint k+2's motor at link k+1's tip
    rotor_inertias: tuple[float, ...]  # [kg m^2] joint k+2's rotor, turning with link k+2's root
    stator_inertias: tuple[float, ...]  # [kg m^2] joint k+2's stator, turning with link k+1's tip
    payload_mass: float  # [kg]
    payload_inertia: float  # [kg m^2] about its centre, at the last link's tip
    n_modes: tuple[int, ...]  # clamped-mass modes per link
    geometric_stiffening: bool = True
    damping_ratios: tuple[float, ...] | None = None  # [-] modal damping ratio zeta per link; None: undamped

    def __post_init__(self):
        lengths = self.lengths
        if isinstance(lengths, (str, bytes)) or not hasattr(lengths, "__len__") or not 1 <= len(lengths) <= MAX_LINKS:
            raise ValueError(f"lengths must be 1 to {MAX_LINKS} link lengths [m], got {lengths!r}")
        n = len(lengths)
        for name in _POSITIVE:
            object.__setattr__(self, name, _numbers(name, getattr(self, name), n, True))
        for name in _PER_JOINT:
            object.__setattr__(self, name, _numbers(name, getattr(self, name), n - 1, False))
        for name in ("hub_inertia", "payload_mass", "payload_inertia"):
            object.__setattr__(self, name, _numbers(name, (getattr(self, name),), 1, False)[0])
        modes = self.n_modes
        if isinstance(modes, (str, bytes)) or not hasattr(modes, "__len__") or len(modes) != n or not all(
                isinstance(k, (int, np.integer)) and not isinstance(k, bool) and 1 <= k <= MAX_MODES for k in modes):
            raise ValueError(f"n_modes must be {n} integers in [1, {MAX_MODES}] (one per link), got {modes!r}")
        object.__setattr__(self, "n_modes", tuple(int(k) for k in modes))
        if not isinstance(self.geometric_stiffening, (bool, np.bool_)):
            raise ValueError(f"geometric_stiffening must be True or False, got {self.geometric_stiffening!r}")
        object.__setattr__(self, "geometric_stiffening", bool(self.geometric_stiffening))
        zeta = (0.0,) * n if self.damping_ratios is None else _numbers("damping_ratios", self.damping_ratios, n, False)
        if any(z > MAX_DAMPING_RATIO for z in zeta):
            raise ValueError(f"damping_ratios must each be at most {MAX_DAMPING_RATIO:g}, got {zeta!r}")
        object.__setattr__(self, "damping_ratios", zeta)

    @property
    def n_links(self) -> int:
        return len(self.lengths)

    @property
    def link_masses(self) -> tuple[float, ...]:
        """[kg]"""
        return tuple(rho * L for rho, L in zip(self.densities, self.lengths, strict=True))

    @property
    def joints(self) -> tuple[str, ...]:
        """The revolute joints' names (:func:`joint_names`)."""
        return joint_names(self.n_links)

    @property
    def links(self) -> tuple[str, ...]:
        return link_names(self.n_links)

    def chain(self) -> ChainParameters:
        """Itself (every arm description converts to its chain)."""
        return self


def as_chain(params) -> ChainParameters:
    """The :class:`ChainParameters` of an arm description (itself, or what its ``chain()`` gives)."""
    chain = params.chain() if hasattr(params, "chain") else None
    if not isinstance(chain, ChainParameters):
        raise ValueError(f"params must be a ChainParameters or an arm description with a chain(), got {params!r}")
    return chain


def link_tip_bodies(params) -> tuple[tuple[float, float], ...]:
    """Per link, (mass, inertia about its tip) of what lies beyond it, the arm straight.

    Beyond link k: joint k+1's stator and rotor at its tip, each further link (a uniform rod
    from distance d: m (d^2 + d L + L^2 / 3)), each further joint's motor and inertias, and the
    payload (m d^2 + J at its distance d); beyond the last link: the payload.
    """
    p = as_chain(params)
    n = p.n_links
    masses = p.link_masses
    out = []
    for k in range(n - 1):
        mass = p.joint_masses[k]
        inertia = p.stator_inertias[k] + p.rotor_inertias[k]
        d = 0.0  # distance from link k's tip to the root of link j
        for j in range(k + 1, n):
            m, L = masses[j], p.lengths[j]
            mass += m
            # (at d = 0 written as m L^2 / 3: the two-link arm's basis, to the last bit)
            inertia += m * (d * d + d * L + L**2 / 3) if d else m * L**2 / 3
            d += L
            if j < n - 1:
                mass += p.joint_masses[j]
                inertia += p.joint_masses[j] * d * d + p.stator_inertias[j] + p.rotor_inertias[j]
        mass += p.payload_mass
        inertia += p.payload_mass * d**2 + p.payload_inertia
        out.append((mass, inertia))
    out.append((p.payload_mass, p.payload_inertia))
    return tuple(out)


def _warn_if_poor_basis(p: ChainParameters) -> None:
    for k, J in enumerate(p.stator_inertias):
        if J == 0.0:
            warnings.warn(f"stator_inertias[{k}] is 0: joint {k + 2}'s torque acts on link {k + 1}'s bare tip slope "
                          "and "
                          f"excites every mode of link {k + 1}, which a truncated basis cannot carry (on the two-link "
                          "arm: elbow-angle error 13 % with 2 link-1 modes, 2.4 % with 6); a stator inertia of 1e-3 "
                          "kg m^2 converges in 3 modes (docs/two_link_stator.md)", ModeBasisWarning, stacklevel=3)


def link_mode_bases(params) -> tuple[BeamModes, ...]:
    """The clamped-mass modes of every link with :func:`link_tip_bodies` as tip bodies.

    Warns (:class:`~flexarm_env.errors.ModeBasisWarning`) for a joint without stator inertia.
    """
    p = as_chain(params)
    _warn_if_poor_basis(p)
    return tuple(clamped_mass_modes(L, rho, EI, n, M, J) for L, rho, EI, n, (M, J) in zip(
        p.lengths, p.densities, p.flexural_rigidities, p.n_modes, link_tip_bodies(p), strict=True))


def chain_assembly(params, basis=None, drivers: tuple[str, ...] = ()) -> Assembly:
    """Hub 1 - link 1 - (stator | rotor - link k)... - payload (see the module docstring).

    Each link's clamped-mass modes take as tip body :func:`link_tip_bodies` of ``basis`` (an
    arm description with as many links; default: ``params``): keeping one basis while the
    payload varies (domain randomisation, payload sweeps) keeps the modal coordinates
    comparable between payloads, and any admissible basis converges to the same physics as
    modes are added. ``drivers``: joints (of :func:`joint_names`) whose angle is prescribed (a
    driving constraint) instead of actuated. Warns as :func:`link_mode_bases` does for a joint
    without a stator inertia.
    """
    p = as_chain(params)
    b = p if basis is None else as_chain(basis)
    if b.n_links != p.n_links:
        raise ValueError(f"basis has {b.n_links} links; the arm has {p.n_links}")
    _warn_if_poor_basis(p)
    links, joints = p.links, p.joints
    bodies = [RigidBody("hub1", 0.0, p.hub_inertia)]
    connections = [Revolute(joints[0], GROUND, "hub1"), Weld("clamp1", "hub1", links[0], (0.0, 0.0), 0.0)]
    tip_bodies = link_tip_bodies(b)
    for k, link in enumerate(links):
        if k:
            stator, rotor = f"stator{k + 1}", f"rotor{k + 1}"
            bodies += [RigidBody(stator, p.joint_masses[k - 1], p.stator_inertias[k - 1]),
                       RigidBody(rotor, 0.0, p.rotor_inertias[k - 1])]
            connections += [Weld(f"mount{k + 1}", links[k - 1], stator, p.lengths[k - 1], (0.0, 0.0)),
                            Revolute(joints[k], stator, rotor, (0.0, 0.0), (0.0, 0.0)),
                            Weld(f"clamp{k + 1}", rotor, link, (0.0, 0.0), 0.0)]
        M, J = tip_bodies[k]
        bodies.append(FlexibleBeam(link, p.lengths[k], p.link_masses[k], p.flexural_rigidities[k],
                                   n_modes=p.n_modes[k], damping_ratio=p.damping_ratios[k], mode_tip_mass=M,
                                   mode_tip_inertia=J))
    bodies.append(RigidBody("payload", p.payload_mass, p.payload_inertia))
    connections.append(Weld("tip", links[-1], "payload", p.lengths[-1], (0.0, 0.0)))
    return Assembly(bodies, connections, drivers=tuple(drivers))


def chain_arm(params, merge_welds: bool = True, basis=None, drivers: tuple[str, ...] = ()) -> MultibodySystem:
    """The assembled chain (welded parts merged into their links by default); ``basis`` and
    ``drivers`` as :func:`chain_assembly`'s. The paper's one-link arm is ``chain_arm(ArmParameters())``:
    one body of 5 coordinates once merged (hub and payload lumped into the link)."""
    p = as_chain(params)
    return chain_assembly(p, basis, drivers).build(p.geometric_stiffening, merge_welds)


def readout_units(n_links: int) -> dict:
    """The read-outs of :func:`chain_readouts`, with their units."""
    units = {}
    for joint in joint_names(n_links):
        units[f"{joint}_angle"] = "rad"
        units[f"{joint}_rate"] = "rad/s"
    for link in link_names(n_links):
        units[f"{link}_tip_deflection"] = "m"
    units["tip_position"] = "m (x, y)"
    return units


def chain_readouts(system: MultibodySystem) -> dict:
    """``{name: f(t, q, qd)}`` for :func:`~flexarm_env.simulation.simulate`'s ``readouts``: see :func:`readout_units`.

    The joint angles and rates are the joints' relative angles (joint k's: link k's root
    against link k-1's tip cross-section); each link's tip deflection is its transverse
    deflection phi(L)^T q in its own floating frame; the tip position is the last link's
    deformed tip, foreshortening included, in the plane [m].
    """
    links = [b for b in system.beams if b.startswith("link")]
    n = len(links)
    if n == 0 or links != list(link_names(n)):
        raise ValueError(f"the system's beams {list(system.beams)} are not the links of a chain")
    joints = joint_names(n)
    for name in joints:
        system.joint_index(name)  # a KeyError naming what this system lacks
    tips = [(system.modal_slice(link), system.point_data(link, system.beams[link].length).S.copy()) for link in links]
    last_length = system.beams[links[-1]].length

    def joint(name, k):
        return lambda t, q, qd: system.joint_angle(name, q, qd)[k]

    def deflection(modal, shape):
        return lambda t, q, qd: float(shape @ q[modal])

    out = {}
    for name in joints:
        out[f"{name}_angle"] = joint(name, 0)
        out[f"{name}_rate"] = joint(name, 1)
    for link, tip in zip(links, tips, strict=True):
        out[f"{link}_tip_deflection"] = deflection(*tip)
    out["tip_position"] = lambda t, q, qd: np.asarray(system.point_position(links[-1], last_length, q))
    return out

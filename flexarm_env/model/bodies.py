r"""Bodies of a planar multibody system and their inertia shape integrals.

Each body has a body frame with reference coordinates :math:`(R_x, R_y, \theta)`; a flexible
beam adds modal coordinates :math:`q_f` (floating frame of reference, Shabana ch. 5). A
material point at :math:`x` on the beam axis sits, in the body frame, at

.. math::

    \bar u(x, q_f) = \begin{bmatrix} x - \tfrac12 q_f^T H(x) q_f \\ \phi(x)^T q_f \end{bmatrix},
    \qquad H(x) = \int_0^x \phi'(s) \phi'(s)^T ds,

where the axial term is the foreshortening of the inextensible bent beam (it carries the
geometric, centrifugal stiffening; it is zero when stiffening is off). Keeping the kinetic
energy to second order in :math:`(q_f, \dot q_f)` gives, for every body,

.. math::

    T = \tfrac12 m \dot R^T \dot R + \dot R^T A(\theta)\,[\dot\theta \tilde J c(q_f) + C_q(q_f) \dot q_f]
        + \tfrac12 \dot\theta^2 [J_0 + q_f^T (M_{tt} - G) q_f] + \dot\theta s^T \dot q_f
        + \tfrac12 \dot q_f^T M_{ff} \dot q_f,

with the first moment :math:`c = [c_{0x} - \frac12 q_f^T \bar H q_f,\; c_{0y} + \bar\phi^T q_f]`,
:math:`C_q = \partial c / \partial q_f`, :math:`\tilde J` the rotation by +90 degrees, and the
invariants collected in :class:`BodyInvariants`. A rigid body is the case with no modes.
Because :math:`T` is invariant under rigid rotations and time shifts, energy and angular
momentum are exact first integrals of the model, stiffening included.

Lumped attachments (a rigid body welded to the beam at its centre of mass) add a point mass
``m_a`` at ``x_a`` and a rotary inertia ``J_a`` turning with the cross-section,
:math:`\tfrac12 J_a (\dot\theta + \phi'(x_a)^T \dot q_f)^2`.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..validation import integer, real
from .beam import BeamModes, clamped_mass_modes, span_quadrature

__all__ = [
    "RigidBody",
    "FlexibleBeam",
    "Lumped",
    "BodyInvariants",
    "PointData",
]


def _check(body, owner: str, name: str, *, positive: bool = False, nonnegative: bool = False) -> None:
    """Check ``body.name`` (a Python or numpy number) and store it as a Python float."""
    low = 0.0 if positive or nonnegative else None
    object.__setattr__(body, name, real(f"{owner}.{name}", getattr(body, name), low, low_open=positive))


@dataclasses.dataclass(frozen=True)
class RigidBody:
    """A rigid body; its body frame has its origin at the centre of mass."""

    name: str
    mass: float  # [kg]
    inertia: float  # [kg m^2] about the centre of mass

    def __post_init__(self) -> None:
        _check(self, f"RigidBody({self.name!r})", "mass", nonnegative=True)
        _check(self, f"RigidBody({self.name!r})", "inertia", nonnegative=True)


@dataclasses.dataclass(frozen=True)
class FlexibleBeam:
    """A uniform Euler-Bernoulli beam; body frame at the root, x along the undeformed axis.

    ``mode_tip_mass`` and ``mode_tip_inertia`` are the tip body of the clamped-mass modes'
    boundary condition (the basis), not mass added to the beam: attach the payload itself
    as a body welded to the tip.
    """

    name: str
    length: float  # [m]
    mass: float  # [kg]
    flexural_rigidity: float  # [N m^2]
    n_modes: int = 2
    damping_ratio: float = 0.0  # [-] modal viscous damping
    mode_tip_mass: float = 0.0  # [kg]
    mode_tip_inertia: float = 0.0  # [kg m^2]

    def __post_init__(self) -> None:
        owner = f"FlexibleBeam({self.name!r})"
        for name in ("length", "mass", "flexural_rigidity"):
            _check(self, owner, name, positive=True)
        for name in ("damping_ratio", "mode_tip_mass", "mode_tip_inertia"):
            _check(self, owner, name, nonnegative=True)
        object.__setattr__(self, "n_modes", integer(f"{owner}.n_modes", self.n_modes, 1))

    @functools.cached_property
    def modes(self) -> BeamModes:
        return clamped_mass_modes(
            self.length,
            self.mass / self.length,
            self.flexural_rigidity,
            self.n_modes,
            self.mode_tip_mass,
            self.mode_tip_inertia,
        )

    def slope_integral(self, x: float) -> np.ndarray:
        """H(x) = int_0^x phi' phi'^T ds, shape (n, n)."""
        if x <= 0.0:
            return np.zeros((self.n_modes, self.n_modes))
        s, w = span_quadrature(0.0, x)
        d1 = self.modes.shape(s, 1)
        return (d1 * w) @ d1.T


@dataclasses.dataclass(frozen=True)
class Lumped:
    """A rigid attachment at ``x`` on a beam axis: point mass and rotary inertia."""

    x: float  # [m]
    mass: float  # [kg]
    inertia: float  # [kg m^2]


@dataclasses.dataclass(frozen=True)
class BodyInvariants:
    """Inertia shape integrals of one body (n = number of modes, 0 for a rigid body).

    mass: m; c0: first moment at q_f = 0 (2,); J0: rotary inertia about the frame origin;
    phibar = int phi dm; s = int x phi dm (+ J_a phi'); Hbar = int H(x) dm;
    M_tt = int phi phi^T dm (translation only); M_ff = M_tt + sum J_a phi' phi'^T (the
    rotary inertia of attachments turning with the cross-section, which adds to the modal
    mass but not to the distance from the frame origin); G = int x H(x) dm (geometric
    stiffening); K = int EI phi'' phi''^T dx; C = modal damping.
    """

    mass: float
    c0: np.ndarray
    J0: float
    phibar: np.ndarray
    s: np.ndarray
    Hbar: np.ndarray
    M_tt: np.ndarray
    M_ff: np.ndarray
    G: np.ndarray
    K: np.ndarray
    C: np.ndarray

    @property
    def n_modes(self) -> int:
        return len(self.phibar)

    @staticmethod
    def rigid(mass: float, first_moment, inertia_about_origin: float) -> BodyInvariants:
        z1, z2 = np.zeros(0), np.zeros((0, 0))
        return BodyInvariants(
            float(mass), np.asarray(first_moment, dtype=float), float(inertia_about_origin),
            z1, z1, z2, z2, z2, z2, z2, z2,
        )

    @staticmethod
    def beam(beam: FlexibleBeam, attachments=(), geometric_stiffening: bool = True) -> BodyInvariants:
        modes = beam.modes
        rho = beam.mass / beam.length
        L = beam.length
        x, w = span_quadrature(0.0, L)
        phi, d1, d2 = modes.shape(x, 0), modes.shape(x, 1), modes.shape(x, 2)
        mass = beam.mass
        c0x = rho * L**2 / 2
        J0 = rho * L**3 / 3
        phibar = phi @ (rho * w)
        s = phi @ (rho * w * x)
        M_tt = (phi * (rho * w)) @ phi.T
        rot = np.zeros_like(M_tt)
        K = (d2 * (beam.flexural_rigidity * w)) @ d2.T
        Hbar = (d1 * (rho * w * (L - x))) @ d1.T
        G = (d1 * (rho * w * (L**2 - x**2) / 2)) @ d1.T
        for att in attachments:
            p = modes.shape(att.x, 0)[:, 0]
            dp = modes.shape(att.x, 1)[:, 0]
            H = beam.slope_integral(att.x)
            mass += att.mass
            c0x += att.mass * att.x
            J0 += att.mass * att.x**2 + att.inertia
            phibar = phibar + att.mass * p
            s = s + att.mass * att.x * p + att.inertia * dp
            M_tt = M_tt + att.mass * np.outer(p, p)
            rot = rot + att.inertia * np.outer(dp, dp)
            Hbar = Hbar + att.mass * H
            G = G + att.mass * att.x * H
        if not geometric_stiffening:
            Hbar = np.zeros_like(Hbar)
            G = np.zeros_like(G)
        M_ff = M_tt + rot
        C = np.diag(2.0 * beam.damping_ratio * np.sqrt(np.diag(K) * np.diag(M_ff)))
        sym = lambda a: 0.5 * (a + a.T)  # noqa: E731 - remove quadrature round-off asymmetry
        return BodyInvariants(
            float(mass), np.array([c0x, 0.0]), float(J0), phibar, s,
            sym(Hbar), sym(M_tt), sym(M_ff), sym(G), sym(K), C,
        )


@dataclasses.dataclass(frozen=True)
class PointData:
    """Kinematics of a body point: u(q_f) = u0 + [-(1/2) q_f^T H q_f, S^T q_f], slope psi."""

    u0: np.ndarray  # (2,) undeformed position in the body frame [m]
    S: np.ndarray  # (n,) transverse displacement per modal coordinate, phi(x)
    H: np.ndarray  # (n, n) foreshortening, H(x) (zero without stiffening)
    psi: np.ndarray  # (n,) cross-section rotation per modal coordinate, phi'(x)

    @staticmethod
    def rigid(point) -> PointData:
        z1, z2 = np.zeros(0), np.zeros((0, 0))
        return PointData(np.asarray(point, dtype=float).reshape(2), z1, z2, z1)

    @staticmethod
    def on_beam(beam: FlexibleBeam, x: float, geometric_stiffening: bool) -> PointData:
        if not 0.0 <= x <= beam.length:
            raise ValueError(
                f"point x={x!r} is off FlexibleBeam({beam.name!r}), whose axis spans [0, {beam.length}]"
            )
        H = beam.slope_integral(x) if geometric_stiffening else np.zeros((beam.n_modes,) * 2)
        return PointData(
            np.array([x, 0.0]),
            beam.modes.shape(x, 0)[:, 0],
            H,
            beam.modes.shape(x, 1)[:, 0],
        )

r"""Euler-Bernoulli assumed modes of a beam clamped at its root and carrying a tip body.

The "clamped-mass" modes are the eigenfunctions of

.. math::

    EI \phi'''' = \rho A \omega^2 \phi, \qquad \phi(0) = \phi'(0) = 0,

    EI \phi''(L) = \omega^2 J_p \phi'(L), \qquad EI \phi'''(L) = -\omega^2 M_p \phi(L),

i.e. the beam clamped at the hub with the payload (mass ``M_p``, rotary inertia ``J_p``) at
its tip. With :math:`\lambda = \beta L`, :math:`\beta^4 = \rho A \omega^2 / EI`, the mode is
written in the numerically stable basis

.. math::

    \phi(\xi) = a_1 \cos\lambda\xi + a_2 \sin\lambda\xi + a_3 e^{-\lambda\xi}
              + a_4 e^{-\lambda(1-\xi)}, \qquad \xi = x / L,

whose terms are all bounded by one, so that the high modes lose no digits to the
cancellation of ``cosh`` and ``sinh``. The four boundary conditions give a 4x4 matrix
``B(lambda)``; its determinant is the frequency equation, whose roots are bracketed on a
fine grid and polished by Brent's method. Each mode is scaled to unit peak amplitude,
``max |phi_i| = 1`` over the span, with ``phi_i(L) > 0``: the modal coordinate ``q_i`` [m]
is the largest deflection carried by mode ``i`` (for the first mode, at the tip). Scaling
to unit tip displacement instead would blow up the higher modes of a beam with a heavy
tip body, whose tips barely move (mode 3 of the paper's arm peaks at 21x its tip value).

Integrals over the span use composite Gauss-Legendre quadrature (:func:`span_quadrature`);
the integrands are products of the smooth functions above, so the rule is exact to
rounding for the orders used here.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import optimize

__all__ = [
    "BeamModes",
    "clamped_mass_modes",
    "frequency_equation",
    "span_quadrature",
]


def _basis(lam: float, xi: np.ndarray, derivative: int) -> np.ndarray:
    """Stable basis (4, len(xi)) and its ``derivative``-th d/dxi, without the lambda^k factor."""
    c, s = np.cos(lam * xi), np.sin(lam * xi)
    e0, e1 = np.exp(-lam * xi), np.exp(-lam * (1.0 - xi))
    # d/d(lam xi) cycles cos -> -sin -> -cos -> sin and flips the sign of e0 each time.
    cycle = [(c, s), (-s, c), (-c, -s), (s, -c), (c, s)]
    trig = cycle[derivative % 4]
    sign0 = (-1.0) ** derivative
    return np.array([trig[0], trig[1], sign0 * e0, e1])


def _boundary_matrix(lam: float, mu: float, j: float) -> np.ndarray:
    """Rows: phi(0), phi'(0), moment and shear conditions at the tip, each scaled to O(1)."""
    one = np.array([1.0])
    zero = np.array([0.0])
    p0 = _basis(lam, one, 0)[:, 0]
    p1 = _basis(lam, one, 1)[:, 0]
    p2 = _basis(lam, one, 2)[:, 0]
    p3 = _basis(lam, one, 3)[:, 0]
    moment = (p2 - lam**3 * j * p1) / (1.0 + lam**3 * j)
    shear = (p3 + lam * mu * p0) / (1.0 + lam * mu)
    return np.array([_basis(lam, zero, 0)[:, 0], _basis(lam, zero, 1)[:, 0], moment, shear])


def frequency_equation(lam: float | np.ndarray, mu: float, j: float) -> np.ndarray:
    r"""Classical closed form of the frequency equation (for checks and documentation).

    .. math::

        1 + \cos\lambda\cosh\lambda + \lambda\mu(\cos\lambda\sinh\lambda - \sin\lambda\cosh\lambda)
        - \lambda^3 j (\cosh\lambda\sin\lambda + \sinh\lambda\cos\lambda)
        + \lambda^4 \mu j (1 - \cos\lambda\cosh\lambda) = 0

    with :math:`\mu = M_p / (\rho A L)` and :math:`j = J_p / (\rho A L^3)`.
    """
    lam = np.asarray(lam, dtype=float)
    c, s, ch, sh = np.cos(lam), np.sin(lam), np.cosh(lam), np.sinh(lam)
    return (
        1.0
        + c * ch
        + lam * mu * (c * sh - s * ch)
        - lam**3 * j * (ch * s + sh * c)
        + lam**4 * mu * j * (1.0 - c * ch)
    )


def span_quadrature(a: float, b: float, n_panels: int = 24, order: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss-Legendre nodes and weights on [a, b]."""
    nodes, weights = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(a, b, n_panels + 1)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[:-1] + edges[1:])
    x = (mid[:, None] + half[:, None] * nodes[None, :]).ravel()
    w = (half[:, None] * weights[None, :]).ravel()
    return x, w


@dataclasses.dataclass(frozen=True)
class BeamModes:
    """Clamped-mass modes of a uniform beam; see the module docstring for the definitions."""

    length: float  # [m]
    linear_density: float  # [kg/m] rho A
    flexural_rigidity: float  # [N m^2] EI
    tip_mass: float  # [kg] M_p used in the boundary condition
    tip_inertia: float  # [kg m^2] J_p used in the boundary condition
    eigenvalues: np.ndarray  # [-] lambda_i = beta_i L
    coefficients: np.ndarray  # (n, 4) stable-basis coefficients, scaled to max |phi_i| = 1

    @property
    def n_modes(self) -> int:
        return len(self.eigenvalues)

    @property
    def natural_frequencies(self) -> np.ndarray:
        """Clamped natural frequencies omega_i [rad/s]."""
        scale = np.sqrt(self.flexural_rigidity / (self.linear_density * self.length**4))
        return self.eigenvalues**2 * scale

    def shape(self, x: np.ndarray | float, derivative: int = 0) -> np.ndarray:
        """``d^k phi_i / dx^k`` at ``x`` [m]; array of shape (n_modes, len(x))."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        xi = x / self.length
        out = np.empty((self.n_modes, x.size))
        for i, (lam, a) in enumerate(zip(self.eigenvalues, self.coefficients, strict=True)):
            out[i] = (lam / self.length) ** derivative * (a @ _basis(lam, xi, derivative))
        return out


def _peak_amplitude(lam: float, a: np.ndarray) -> float:
    """max |phi| over xi in [0, 1]: grid search refined by a bounded scalar search."""
    xi = np.linspace(0.0, 1.0, 2049)
    values = np.abs(a @ _basis(lam, xi, 0))
    k = int(np.argmax(values))
    lo, hi = xi[max(k - 1, 0)], xi[min(k + 1, xi.size - 1)]
    res = optimize.minimize_scalar(
        lambda t: -abs(a @ _basis(lam, np.array([t]), 0)[:, 0]),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-12},
    )
    return max(float(values[k]), -float(res.fun))


def clamped_mass_modes(
    length: float,
    linear_density: float,
    flexural_rigidity: float,
    n_modes: int,
    tip_mass: float = 0.0,
    tip_inertia: float = 0.0,
) -> BeamModes:
    """First ``n_modes`` clamped-mass modes (see the module docstring)."""
    if n_modes < 1:
        raise ValueError(f"n_modes must be >= 1, got {n_modes!r}")
    mu = tip_mass / (linear_density * length)
    j = tip_inertia / (linear_density * length**3)

    def det(lam: float) -> float:
        return float(np.linalg.det(_boundary_matrix(lam, mu, j)))

    # Roots are spaced by about pi (they interlace the clamped-free and clamped-clamped
    # roots); a grid of pi/64 cannot step over one.
    step = np.pi / 64
    grid = np.arange(0.25, (n_modes + 2) * np.pi, step)
    # A tip body hundreds of times the beam's mass (mu > 767 or j > 255) moves the first
    # root below the grid: refuse it rather than silently return the next modes. The
    # closed form is accurate there (no cancellation at small lambda); it is 2 at lambda = 0,
    # and a geometric grid resolves the two low roots of a heavy and bulky tip body.
    low = np.concatenate([np.linspace(0.0, grid[0], 257), np.geomspace(1e-6, grid[0], 257)])
    if np.any(frequency_equation(low, mu, j) <= 0.0):
        raise ValueError(
            f"the tip body (payload) of the clamped-mass modes, mass {tip_mass!r} kg and inertia {tip_inertia!r} "
            f"kg m^2, is {mu:.3g} beam masses and {j:.3g} M L^2: its first mode has lambda < {grid[0]}, outside "
            "the mode solver, which takes up to 767 beam masses or 255 M L^2 (each alone)"
        )
    values = np.array([det(lam) for lam in grid])
    roots = []
    for k in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0):
        roots.append(optimize.brentq(det, grid[k], grid[k + 1], xtol=1e-15, rtol=1e-15, maxiter=200))
        if len(roots) == n_modes:
            break
    if len(roots) < n_modes:  # pragma: no cover - the grid covers n_modes + 2 roots
        raise RuntimeError(f"found only {len(roots)} of {n_modes} beam eigenvalues")

    coefficients = np.empty((n_modes, 4))
    for i, lam in enumerate(roots):
        _, _, vt = np.linalg.svd(_boundary_matrix(lam, mu, j))
        a = vt[-1]
        if a @ _basis(lam, np.array([1.0]), 0)[:, 0] < 0:
            a = -a
        coefficients[i] = a / _peak_amplitude(lam, a)
    return BeamModes(
        length=float(length),
        linear_density=float(linear_density),
        flexural_rigidity=float(flexural_rigidity),
        tip_mass=float(tip_mass),
        tip_inertia=float(tip_inertia),
        eigenvalues=np.array(roots),
        coefficients=coefficients,
    )

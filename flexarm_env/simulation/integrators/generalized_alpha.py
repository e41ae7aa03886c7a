r"""Newmark, HHT-alpha and generalized-alpha integration of index-3 mechanical DAEs.

The integrators know nothing about arms or bodies: they see a system

.. math::

    M(q)\,\ddot q + f(q, \dot q, \lambda, t) = 0, \qquad \varphi(q, t) = 0,

through an ``evaluate`` function (signature of :func:`flexarm_env.model.kernel.evaluate`)
that returns :math:`M, f, \varphi, \varphi_q, \gamma` and the tangents
:math:`\partial(M a)/\partial q`, :math:`\partial f/\partial q`, :math:`\partial f/\partial\dot q`.

One step from :math:`t_n` to :math:`t_{n+1} = t_n + h` solves, for
:math:`(\ddot q_{n+1}, \lambda_{n+1})`, with Newmark's formulas (eq. 21)

.. math::

    q_{n+1} = q_n + h\dot q_n + h^2[(\tfrac12 - \beta)\ddot q_n + \beta\ddot q_{n+1}], \qquad
    \dot q_{n+1} = \dot q_n + h[(1-\gamma)\ddot q_n + \gamma\ddot q_{n+1}],

the equations (eq. 22 generalized to the alpha family)

.. math::

    (1-\alpha_m) M_{n+1}\ddot q_{n+1} + \alpha_m M_n\ddot q_n
      + (1-\alpha_f) f_{n+1} + \alpha_f f_n = 0, \qquad \varphi(q_{n+1}, t_{n+1}) / (\beta h^2) = 0.

Newmark is :math:`\alpha_m = \alpha_f = 0`; HHT-alpha (Hilber, Hughes and Taylor 1977, the
form of Negrut et al. 2007 for index-3 DAEs) is :math:`\alpha_m = 0,\ \alpha_f = -\alpha`
with :math:`\alpha \in [-1/3, 0]`, :math:`\beta = (1-\alpha)^2/4`, :math:`\gamma = 1/2 - \alpha`;
generalized-alpha (Chung and Hulbert 1993) sets all four from the spectral radius at
infinity. The constraint rows are divided by :math:`\beta h^2` so the iteration matrix
(eq. 23)

.. math::

    J = \begin{bmatrix}
      (1-\alpha_m)(M + \beta h^2 \partial_q(M a)) + (1-\alpha_f)(\beta h^2 \partial_q f + \gamma h \partial_{\dot q} f)
      & (1-\alpha_f)\varphi_q^T \\
      \varphi_q & 0 \end{bmatrix}

has rows of comparable size for any step. Newton (eqs. 25-26) stops when the position
correction :math:`\beta h^2 \|\delta\ddot q\|_\infty` is at most ``tol``. The iteration matrix
is factored at the first iterate and reused while the corrections shrink by at least ten
times per iteration (modified Newton; it is refactored with fresh tangents otherwise), which
saves a factorization and the tangents in the usual second iteration; the forces
:math:`f_{n+1}` kept for the next step follow from the converged equation itself, so a
step costs one evaluation per iteration and nothing more.

The first step starts from accelerations and multipliers consistent with the state and
input (:func:`consistent_state`). A change of the held input between steps restarts from
accelerations consistent with the new input at :math:`t_n` (:func:`input_jump`), so that a
torque jump is not smeared over the next step by the old acceleration in eq. 21. The DAE
is linear in the input, the accelerations and the multipliers, so the jump is exactly

.. math::

    \begin{bmatrix} M & \varphi_q^T \\ \varphi_q & 0 \end{bmatrix}
    \begin{bmatrix} \delta\ddot q \\ \delta\lambda \end{bmatrix}
    = \begin{bmatrix} F(u_{new}) - F(u_{old}) \\ 0 \end{bmatrix},

added to the stored accelerations, multipliers and forces. For Newmark, whose stored
accelerations already satisfy the equations of motion, this is the same as re-solving
them from scratch. For HHT and generalized-alpha it keeps the method's algorithmic
acceleration history; re-solving from scratch at every input change would throw that
history away and make HHT first-order accurate when the input changes every step (we
measured a 1.2e-3 rad error halving only to 5.6e-4 with dt on a two-link arm).

:func:`consistent_state`, :func:`input_jump` and :func:`newton_step` are for compiled
callers only (they take ``evaluate`` and a :class:`~.arrays.Workspace`; no Python wrapper is built,
which saves compile time). They pass ``tangents`` to ``evaluate`` as ``bool(...)``, never
as a bare ``True``/``False``: numba would compile ``evaluate`` once more for each literal
(``Literal[bool](False)``, and ``Literal[bool](True)`` while it types the Newton loop),
three copies of the largest kernel on the first step instead of one.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..._jit import cached_njit

__all__ = [
    "GeneralizedAlpha",
    "newmark",
    "hht",
    "generalized_alpha",
    "newton_step",
    "consistent_state",
    "input_jump",
    "STATUS_MESSAGES",
]

OK, NOT_CONVERGED, SINGULAR, NOT_FINITE = 0, 1, 2, 3
STATUS_MESSAGES = {
    OK: "ok",
    NOT_CONVERGED: "Newton-Raphson did not converge",
    SINGULAR: "singular iteration matrix",
    NOT_FINITE: "non-finite state",
}


@dataclasses.dataclass(frozen=True)
class GeneralizedAlpha:
    """Coefficients of one member of the generalized-alpha family."""

    name: str
    alpha_m: float
    alpha_f: float
    beta: float
    gamma: float

    @property
    def coefficients(self) -> np.ndarray:
        return np.array([self.alpha_m, self.alpha_f, self.beta, self.gamma])


def newmark(beta: float = 0.25, gamma: float = 0.5) -> GeneralizedAlpha:
    """Newmark's method; the default (average acceleration) conserves energy, no damping."""
    for name, v in (("beta", beta), ("gamma", gamma)):
        if not (isinstance(v, (int, float)) and math.isfinite(v)) or v <= 0:
            raise ValueError(f"Newmark {name} must be a positive number, got {v!r}")
    if gamma < 0.5 or beta < 0.25 * (gamma + 0.5) ** 2 - 1e-15:
        raise ValueError(
            f"Newmark beta={beta!r}, gamma={gamma!r} is not unconditionally stable "
            "(needs gamma >= 1/2 and beta >= (gamma + 1/2)^2 / 4)"
        )
    return GeneralizedAlpha("newmark", 0.0, 0.0, float(beta), float(gamma))


def hht(alpha: float = -0.05) -> GeneralizedAlpha:
    """HHT-alpha, alpha in [-1/3, 0]: second order, dissipates the high frequencies."""
    if not (isinstance(alpha, (int, float)) and math.isfinite(alpha)) or not -1.0 / 3.0 <= alpha <= 0.0:
        raise ValueError(f"HHT alpha must be in [-1/3, 0], got {alpha!r}")
    return GeneralizedAlpha("hht", 0.0, -float(alpha), (1.0 - alpha) ** 2 / 4.0, 0.5 - alpha)


def generalized_alpha(rho_inf: float = 0.8) -> GeneralizedAlpha:
    """Chung-Hulbert generalized-alpha with spectral radius ``rho_inf`` in [0, 1] at h -> inf."""
    if not (isinstance(rho_inf, (int, float)) and math.isfinite(rho_inf)) or not 0.0 <= rho_inf <= 1.0:
        raise ValueError(f"generalized-alpha rho_inf must be in [0, 1], got {rho_inf!r}")
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    gamma = 0.5 - am + af
    return GeneralizedAlpha("generalized-alpha", am, af, 0.25 * (1.0 - am + af) ** 2, gamma)


@cached_njit
def lu_factor_inplace(A, piv):
    """LU factorization with partial pivoting, in place (L below the diagonal, unit).

    Returns False if a pivot is zero (singular matrix).
    """
    N = A.shape[0]
    for k in range(N):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, N):
            v = abs(A[i, k])
            if v > big:
                big = v
                p = i
        if not big > 1e-300:  # zero (or NaN) pivot
            return False
        piv[k] = p
        if p != k:
            for j in range(N):
                t = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = t
        inv = 1.0 / A[k, k]
        for i in range(k + 1, N):
            lik = A[i, k] * inv
            A[i, k] = lik
            if lik != 0.0:
                for j in range(k + 1, N):
                    A[i, j] -= lik * A[k, j]
    return True


@cached_njit
def lu_solve_factored(A, piv, b):
    """Solve with the factors of :func:`lu_factor_inplace`; x overwrites b."""
    N = A.shape[0]
    # The factorization swapped whole rows, multipliers included (as LAPACK does), so the
    # stored L belongs to the final permutation: apply every interchange first, then solve.
    for k in range(N):
        p = piv[k]
        if p != k:
            t = b[k]
            b[k] = b[p]
            b[p] = t
    for k in range(N):
        for i in range(k + 1, N):
            b[i] -= A[i, k] * b[k]
    for k in range(N - 1, -1, -1):
        acc = b[k]
        for j in range(k + 1, N):
            acc -= A[k, j] * b[j]
        b[k] = acc / A[k, k]


@cached_njit
def lu_solve_inplace(A, b, piv):
    """Solve A x = b (Gaussian elimination, partial pivoting); x overwrites b, A destroyed.

    Returns False if A is singular.
    """
    if not lu_factor_inplace(A, piv):
        return False
    lu_solve_factored(A, piv, b)
    return True


@cached_njit(no_cpython_wrapper=True)
def consistent_state(evaluate, model, state, u, drive, ws):
    """Accelerations and multipliers consistent with (q, v, u) at one time; history reset.

    Solves [M phi_q^T; phi_q 0] [a; lam] = [-f(q, v, 0); gamma] and sets the stored
    inertial and internal forces to i_n = M a, f_n = -M a. Returns a status code.
    """
    q, v, a, lam, i_n, f_n = state.q, state.qd, state.qdd, state.lam, state.inertial, state.internal
    M, f, phi, phiq, gamma, J, rhs, piv = ws.M, ws.f, ws.phi, ws.phiq, ws.gamma, ws.J, ws.rhs, ws.piv
    n = q.shape[0]
    m = lam.shape[0]
    lam[:] = 0.0
    a[:] = 0.0
    dMa, dfq, dfv, work = ws.dMa, ws.dfq, ws.dfv, ws.work
    evaluate(model, q, v, a, lam, u, drive, bool(False), M, f, dMa, dfq, dfv, phi, phiq, gamma, work)  # noqa: UP018 (not a literal)
    J[:, :] = 0.0
    for i in range(n):
        for j in range(n):
            J[i, j] = M[i, j]
        rhs[i] = -f[i]
    for r in range(m):
        for j in range(n):
            J[n + r, j] = phiq[r, j]
            J[j, n + r] = phiq[r, j]
        rhs[n + r] = gamma[r]
    if not lu_solve_inplace(J, rhs, piv):
        return SINGULAR
    for i in range(n):
        a[i] = rhs[i]
    for r in range(m):
        lam[r] = rhs[n + r]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += M[i, j] * a[j]
        i_n[i] = acc
        f_n[i] = -acc
        if not np.isfinite(acc):
            return NOT_FINITE
    return OK


@cached_njit(no_cpython_wrapper=True)
def input_jump(evaluate, input_force, model, state, u_old, u_new, drive, ws):
    """Add to the state's (qdd, lam, inertial, internal) the jump caused by changing the
    input from u_old to u_new.

    ``input_force(model, u, scale, out)`` adds scale * F(u) to out; F is linear in u.
    """
    q, v, a, lam, i_n, f_n = state.q, state.qd, state.qdd, state.lam, state.inertial, state.internal
    M, f, phi, phiq, gamma, J, rhs, piv = ws.M, ws.f, ws.phi, ws.phiq, ws.gamma, ws.J, ws.rhs, ws.piv
    n = q.shape[0]
    m = lam.shape[0]
    dMa, dfq, dfv, work = ws.dMa, ws.dfq, ws.dfv, ws.work
    evaluate(model, q, v, a, lam, u_new, drive, bool(False), M, f, dMa, dfq, dfv, phi, phiq, gamma, work)  # noqa: UP018 (not a literal)
    rhs[:] = 0.0
    input_force(model, u_new, 1.0, rhs)
    input_force(model, u_old, -1.0, rhs)  # rhs[:n] = F(u_new) - F(u_old)
    J[:, :] = 0.0
    for i in range(n):
        for j in range(n):
            J[i, j] = M[i, j]
    for r in range(m):
        for j in range(n):
            J[n + r, j] = phiq[r, j]
            J[j, n + r] = phiq[r, j]
    for i in range(n):
        f_n[i] -= rhs[i]  # f contains -F(u): f_n + f(u_new) - f(u_old)
    if not lu_solve_inplace(J, rhs, piv):
        return SINGULAR
    for i in range(n):
        a[i] += rhs[i]
    for r in range(m):
        lam[r] += rhs[n + r]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += M[i, j] * rhs[j]
        dlam = 0.0
        for r in range(m):
            dlam += phiq[r, i] * rhs[n + r]
        i_n[i] += acc
        f_n[i] += dlam
        if not np.isfinite(a[i]):
            return NOT_FINITE
    return OK


# -- newton_step and its parts, inlined into it (numba IR: no library of their own). A part takes
# the arrays it reads and writes, never ``ws`` or a state view (each would re-bind their arrays).
@cached_njit(inline="always")
def _newmark_update(q0, v0, a0, a1, h, beta, gam, q1, v1):
    """Newmark's formulas (eq. 21): q1 and v1 from the state at t_n and the accelerations a1."""
    bh2 = beta * h * h
    gh = gam * h
    for i in range(q0.shape[0]):
        q1[i] = q0[i] + h * v0[i] + h * h * (0.5 - beta) * a0[i] + bh2 * a1[i]
        v1[i] = v0[i] + h * (1.0 - gam) * a0[i] + gh * a1[i]


@cached_njit(inline="always")
def _step_residual(M, f, phi, a1, i0, f0, am, af, bh2, rhs):
    """The step equations at the iterate into ``rhs``: the alpha-weighted equations of motion
    (eq. 22), then phi / (beta h^2). Returns the largest |residual| of the equations of motion."""
    n = a1.shape[0]
    res = 0.0
    for i in range(n):
        acc = am * i0[i] + (1.0 - af) * f[i] + af * f0[i]
        for j in range(n):
            acc += (1.0 - am) * M[i, j] * a1[j]
        rhs[i] = acc
        if abs(acc) > res:
            res = abs(acc)
    for r in range(phi.shape[0]):
        rhs[n + r] = phi[r] / bh2
    return res


@cached_njit(inline="always")
def _iteration_matrix(M, dMa, dfq, dfv, phiq, am, af, bh2, gh, J):
    """The iteration matrix J of eq. 23 from the mass matrix and the tangents."""
    n = M.shape[0]
    m = phiq.shape[0]
    for i in range(n):
        for j in range(n):
            J[i, j] = (1.0 - am) * (M[i, j] + bh2 * dMa[i, j]) + (1.0 - af) * (bh2 * dfq[i, j] + gh * dfv[i, j])
    for r in range(m):
        for j in range(n):
            J[n + r, j] = phiq[r, j]
            J[j, n + r] = (1.0 - af) * phiq[r, j]
        for j in range(m):
            J[n + r, n + j] = 0.0


@cached_njit(inline="always")
def _apply_correction(rhs, bh2, a1, lam1):
    """Subtract the Newton correction in ``rhs`` from a1 and lam1; returns the position correction
    beta h^2 max |delta a|."""
    n = a1.shape[0]
    corr = 0.0
    for i in range(n):
        a1[i] -= rhs[i]
        d = abs(bh2 * rhs[i])
        if d > corr:
            corr = d
    for r in range(lam1.shape[0]):
        lam1[r] -= rhs[n + r]
    return corr


@cached_njit(inline="always")
def _step_forces(M, a1, i0, f0, am, af, i1, f1):
    """The forces kept for the next step: i1 = M a1 and, from the converged equation of motion,
    f1 (left as it is for alpha_f = 1)."""
    n = a1.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += M[i, j] * a1[j]
        i1[i] = acc
    if af != 1.0:
        for i in range(n):
            f1[i] = -((1.0 - am) * i1[i] + am * i0[i] + af * f0[i]) / (1.0 - af)


@cached_njit(no_cpython_wrapper=True)
def newton_step(evaluate, model, settings, u, drive, now, nxt, ws, info):
    """One generalized-alpha step from the state ``now`` (:class:`~.arrays.StateViews`) to ``nxt``.

    ``nxt.lam`` holds the initial guess of the multipliers on entry. ``info`` receives
    (iterations, last position correction, residual norm of the last evaluation).
    Returns a status code (0: converged).

    The loop of modified Newton; the arithmetic is in the inlined parts :func:`_newmark_update`,
    :func:`_step_residual`, :func:`_iteration_matrix`, :func:`_apply_correction` and
    :func:`_step_forces`.
    """
    q0, v0, a0, i0, f0 = now.q, now.qd, now.qdd, now.inertial, now.internal
    q1, v1, a1, lam1, i1, f1 = nxt.q, nxt.qd, nxt.qdd, nxt.lam, nxt.inertial, nxt.internal
    M, f, phi, phiq, gamma, J, rhs, piv = ws.M, ws.f, ws.phi, ws.phiq, ws.gamma, ws.J, ws.rhs, ws.piv
    dMa, dfq, dfv, work = ws.dMa, ws.dfq, ws.dfv, ws.work
    coeffs = settings.coefficients
    h = settings.h
    tol = settings.tol
    max_iter = settings.max_iterations
    am = coeffs[0]
    af = coeffs[1]
    beta = coeffs[2]
    gam = coeffs[3]
    bh2 = beta * h * h
    gh = gam * h
    for i in range(q0.shape[0]):
        a1[i] = a0[i]
    status = NOT_CONVERGED
    corr = np.inf
    prev = np.inf
    res = np.inf
    it = 0
    fresh = bool(True)  # noqa: UP018 (typed bool) -- the factorization in J belongs to the current tangents
    while it < max_iter:
        it += 1
        _newmark_update(q0, v0, a0, a1, h, beta, gam, q1, v1)
        evaluate(model, q1, v1, a1, lam1, u, drive, fresh, M, f, dMa, dfq, dfv, phi, phiq, gamma, work)
        res = _step_residual(M, f, phi, a1, i0, f0, am, af, bh2, rhs)
        if not np.isfinite(res):
            status = NOT_FINITE
            break
        if fresh:
            _iteration_matrix(M, dMa, dfq, dfv, phiq, am, af, bh2, gh, J)
            if not lu_factor_inplace(J, piv):
                status = SINGULAR
                break
        lu_solve_factored(J, piv, rhs)
        corr = _apply_correction(rhs, bh2, a1, lam1)
        if not np.isfinite(corr):
            status = NOT_FINITE
            break
        if corr <= tol:
            status = OK
            break
        # Modified Newton: keep the factorization while it contracts fast, else refresh it.
        fresh = corr > 0.1 * prev
        prev = corr
    _newmark_update(q0, v0, a0, a1, h, beta, gam, q1, v1)
    _step_forces(M, a1, i0, f0, am, af, i1, f1)
    info[0] = it
    info[1] = corr
    info[2] = res
    return status

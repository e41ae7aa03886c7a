r"""Linear-quadratic regulators with the textbook interface (python-control's ``lqr``).

``K, S, E = lqr(A, B, Q, R)``: the state feedback :math:`u = -K x` minimizes
:math:`\int_0^\infty (x^T Q x + u^T R u)\,dt` for :math:`\dot x = A x + B u`; ``S`` solves the
continuous algebraic Riccati equation :math:`A^T S + S A - S B R^{-1} B^T S + Q = 0`,
:math:`K = R^{-1} B^T S`, and ``E`` are the closed-loop eigenvalues of :math:`A - B K`.
``dlqr`` is the discrete-time counterpart, :math:`x_{k+1} = A x_k + B u_k`.

``sampled_lqr(A, B, Q, R, h)`` is the sampled-data regulator: the feedback
:math:`u_k = -K x(t_k)`, held over each period ``h`` (zero-order hold), that minimizes the
same continuous cost exactly. The plant and the cost over one period are discretized
together (Van Loan, IEEE TAC 1978): with :math:`F = [A\ B; 0\ 0]` and
:math:`W = \mathrm{diag}(Q, R)`, :math:`\int_0^h e^{F^T s} W e^{F s} ds` gives
:math:`Q_d, N_d, R_d` and :math:`e^{F h}` gives :math:`A_d, B_d`; then the discrete Riccati
equation with the cross term :math:`N_d`. As ``h`` goes to 0 it tends to :func:`lqr`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["lqr", "dlqr", "sampled_lqr"]


def _matrices(A, B, Q, R):
    A, B = np.atleast_2d(np.asarray(A, float)), np.atleast_2d(np.asarray(B, float))
    Q, R = np.atleast_2d(np.asarray(Q, float)), np.atleast_2d(np.asarray(R, float))
    n, m = B.shape
    if A.shape != (n, n) or Q.shape != (n, n) or R.shape != (m, m):
        raise ValueError(f"lqr: incompatible shapes A {A.shape}, B {B.shape}, Q {Q.shape}, R {R.shape}")
    return A, B, Q, R


def lqr(A, B, Q, R):
    """Continuous-time LQR: returns K, S, E (see the module docstring)."""
    A, B, Q, R = _matrices(A, B, Q, R)
    S = scipy.linalg.solve_continuous_are(A, B, Q, R)
    K = np.linalg.solve(R, B.T @ S)
    return K, S, np.linalg.eigvals(A - B @ K)


def dlqr(A, B, Q, R):
    """Discrete-time LQR: u_k = -K x_k; S solves the DARE, E are the eigenvalues of A - B K."""
    A, B, Q, R = _matrices(A, B, Q, R)
    S = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ S @ B, B.T @ S @ A)
    return K, S, np.linalg.eigvals(A - B @ K)


def sampled_lqr(A, B, Q, R, h: float):
    """Sampled-data LQR for period ``h``: K, S, E with E the eigenvalues of A_d - B_d K."""
    A, B, Q, R = _matrices(A, B, Q, R)
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"sampled_lqr: the period must be positive, got {h!r}")
    n, m = B.shape
    F = np.zeros((n + m, n + m))
    F[:n, :n] = A
    F[:n, n:] = B
    W = scipy.linalg.block_diag(Q, R)
    big = np.block([[-F.T, W], [np.zeros_like(F), F]]) * h
    E = scipy.linalg.expm(big)
    Phi = E[n + m :, n + m :]
    cost = Phi.T @ E[: n + m, n + m :]
    cost = 0.5 * (cost + cost.T)
    Qd, Nd, Rd = cost[:n, :n], cost[:n, n:], cost[n:, n:]
    Ad, Bd = Phi[:n, :n], Phi[:n, n:]
    S = scipy.linalg.solve_discrete_are(Ad, Bd, Qd, Rd, s=Nd)
    K = np.linalg.solve(Rd + Bd.T @ S @ Bd, Bd.T @ S @ Ad + Nd.T)
    return K, S, np.linalg.eigvals(Ad - Bd @ K)

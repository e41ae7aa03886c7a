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
    """A, B, Q, R as 2-D float arrays (scalars as 1 x 1), their shapes checked against B's (n, m)."""
    A, B = np.atleast_2d(np.asarray(A, float)), np.atleast_2d(np.asarray(B, float))
    Q, R = np.atleast_2d(np.asarray(Q, float)), np.atleast_2d(np.asarray(R, float))
    n, m = B.shape
    if A.shape != (n, n) or Q.shape != (n, n) or R.shape != (m, m):
        raise ValueError(f"lqr: incompatible shapes A {A.shape}, B {B.shape}, Q {Q.shape}, R {R.shape}")
    return A, B, Q, R


def lqr(A, B, Q, R):
    r"""Continuous-time linear-quadratic regulator.

    The state feedback

    .. math::

        u = -K x

    minimizes the quadratic cost

    .. math::

        J = \int_0^\infty \left(x^T Q x + u^T R u\right) dt

    for the linear system :math:`\dot x = A x + B u`. ``S`` is the stabilizing solution of
    the continuous algebraic Riccati equation (CARE)

    .. math::

        A^T S + S A - S B R^{-1} B^T S + Q = 0

    and the gain is

    .. math::

        K = R^{-1} B^T S.

    Parameters
    ----------
    A : (n, n) array_like
        State matrix [1/s]: :math:`\dot x = A x + B u`, the rate of each state per unit of
        each state.
    B : (n, m) array_like
        Input matrix [units of :math:`\dot x` per unit of u], e.g. [rad/s^2 per N m].
    Q : (n, n) array_like
        State weight, symmetric positive semidefinite [units of the cost rate per unit of
        :math:`x^2`].
    R : (m, m) array_like
        Input weight, symmetric positive definite [units of the cost rate per unit of
        :math:`u^2`]. A scalar is taken as a 1 x 1 matrix (so are A, B and Q).

    Returns
    -------
    K : (m, n) ndarray
        State-feedback gain [units of u per unit of x], :math:`u = -K x`.
    S : (n, n) ndarray
        Solution of the CARE, symmetric positive semidefinite: the optimal cost from
        :math:`x_0` is :math:`x_0^T S x_0` [units of J per unit of :math:`x^2`].
    E : (n,) ndarray
        Closed-loop eigenvalues, the eigenvalues of :math:`A - B K` [1/s] (complex; all in
        the open left half-plane).

    Raises
    ------
    ValueError
        If the shapes of A, B, Q and R do not agree.
    numpy.linalg.LinAlgError
        If the CARE has no stabilizing solution (raised by
        :func:`scipy.linalg.solve_continuous_are`), e.g. (A, B) not stabilizable.

    See Also
    --------
    dlqr : the discrete-time regulator.
    sampled_lqr : the regulator of the same continuous cost under a zero-order hold.

    Notes
    -----
    The interface of python-control's ``control.lqr(A, B, Q, R)`` (without its cross
    weight ``N``): it returns the same ``K, S, E``.
    """
    A, B, Q, R = _matrices(A, B, Q, R)
    S = scipy.linalg.solve_continuous_are(A, B, Q, R)
    K = np.linalg.solve(R, B.T @ S)
    return K, S, np.linalg.eigvals(A - B @ K)


def dlqr(A, B, Q, R):
    r"""Discrete-time linear-quadratic regulator.

    The state feedback

    .. math::

        u_k = -K x_k

    minimizes

    .. math::

        J = \sum_{k=0}^\infty \left(x_k^T Q x_k + u_k^T R u_k\right)

    for :math:`x_{k+1} = A x_k + B u_k`. ``S`` is the stabilizing solution of the discrete
    algebraic Riccati equation (DARE)

    .. math::

        A^T S A - S - A^T S B (R + B^T S B)^{-1} B^T S A + Q = 0

    and the gain is

    .. math::

        K = (R + B^T S B)^{-1} B^T S A.

    Parameters
    ----------
    A : (n, n) array_like
        State transition matrix over one step [-] (units of x per unit of x).
    B : (n, m) array_like
        Input matrix over one step [units of x per unit of u].
    Q : (n, n) array_like
        State weight, symmetric positive semidefinite [units of the cost per step per
        unit of :math:`x^2`].
    R : (m, m) array_like
        Input weight, symmetric positive definite [units of the cost per step per unit of
        :math:`u^2`]. Scalars are taken as 1 x 1 matrices.

    Returns
    -------
    K : (m, n) ndarray
        State-feedback gain [units of u per unit of x], :math:`u_k = -K x_k`.
    S : (n, n) ndarray
        Solution of the DARE: the optimal cost from :math:`x_0` is :math:`x_0^T S x_0`.
    E : (n,) ndarray
        Closed-loop eigenvalues, of :math:`A - B K` [-] (complex, z-plane; all inside the
        unit circle).

    Raises
    ------
    ValueError
        If the shapes of A, B, Q and R do not agree.
    numpy.linalg.LinAlgError
        If the DARE has no stabilizing solution (raised by
        :func:`scipy.linalg.solve_discrete_are`).

    See Also
    --------
    lqr : the continuous-time regulator.
    sampled_lqr : a continuous plant and cost, sampled with a zero-order hold.
    """
    A, B, Q, R = _matrices(A, B, Q, R)
    S = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ S @ B, B.T @ S @ A)
    return K, S, np.linalg.eigvals(A - B @ K)


def sampled_lqr(A, B, Q, R, h: float):
    r"""Sampled-data linear-quadratic regulator for the sampling period ``h``.

    The feedback :math:`u(t) = -K x(t_k)` for :math:`t_k \le t < t_k + h` (a zero-order
    hold) that minimizes the continuous cost of :func:`lqr` exactly,

    .. math::

        J = \int_0^\infty \left(x^T Q x + u^T R u\right) dt,
        \qquad \dot x = A x + B u.

    Plant and cost are discretized together over one period (Van Loan, IEEE TAC 1978):
    with

    .. math::

        F = \begin{bmatrix} A & B \\ 0 & 0 \end{bmatrix}, \qquad
        W = \begin{bmatrix} Q & 0 \\ 0 & R \end{bmatrix},

    :math:`e^{F h}` gives :math:`[A_d\ B_d]` (its top rows) and

    .. math::

        \int_0^h e^{F^T s} W e^{F s} ds =
        \begin{bmatrix} Q_d & N_d \\ N_d^T & R_d \end{bmatrix}

    the weights of :math:`x_k` and :math:`u_k` in the cost of one period. ``S`` solves the
    discrete Riccati equation with the cross weight :math:`N_d`,

    .. math::

        A_d^T S A_d - S - (A_d^T S B_d + N_d)(R_d + B_d^T S B_d)^{-1}(B_d^T S A_d + N_d^T)
        + Q_d = 0,

    and the gain is

    .. math::

        K = (R_d + B_d^T S B_d)^{-1} (B_d^T S A_d + N_d^T).

    As ``h`` goes to 0, ``K`` tends to the gain of :func:`lqr`.

    Parameters
    ----------
    A : (n, n) array_like
        Continuous state matrix [1/s].
    B : (n, m) array_like
        Continuous input matrix [units of :math:`\dot x` per unit of u].
    Q : (n, n) array_like
        State weight of the continuous cost, symmetric positive semidefinite.
    R : (m, m) array_like
        Input weight of the continuous cost, symmetric positive definite. Scalars are
        taken as 1 x 1 matrices.
    h : float
        Sampling (and hold) period [s], in the time unit of A; positive and finite.

    Returns
    -------
    K : (m, n) ndarray
        State-feedback gain [units of u per unit of x], :math:`u_k = -K x(t_k)`.
    S : (n, n) ndarray
        Solution of the discrete Riccati equation: the optimal cost from :math:`x(t_k)` is
        :math:`x(t_k)^T S x(t_k)` [units of J per unit of :math:`x^2`].
    E : (n,) ndarray
        Closed-loop eigenvalues over one period, of :math:`A_d - B_d K` [-] (complex,
        z-plane; all inside the unit circle).

    Raises
    ------
    ValueError
        If the shapes disagree or ``h`` is not a positive finite number.
    numpy.linalg.LinAlgError
        If the discrete Riccati equation has no stabilizing solution.

    See Also
    --------
    lqr : the continuous regulator, the limit ``h -> 0``.
    dlqr : the discrete regulator of a given discrete plant and cost.
    """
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

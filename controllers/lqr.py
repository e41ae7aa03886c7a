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

:func:`sampled_lqr_kernel` is the same regulator compiled, for gains solved many times (the
scheduled fast gains of :class:`~controllers.chain.ChainComposite`): the exponential by scaling
and squaring of the degree-13 Pade approximant (Higham, SIAM J. Matrix Anal. Appl. 2005, as
:func:`scipy.linalg.expm`), the cross term removed, and the discrete Riccati equation solved by the
structure-preserving doubling algorithm (Chu, Fan and Lin, Linear Algebra Appl. 2005), which
converges quadratically: with closed-loop poles of modulus :math:`\rho` after k doublings the error
is of order :math:`\rho^{2^k}` (12 to 14 doublings for the chains' fast subsystems, :math:`\rho \approx 0.997`).
It returns scipy's gain to 2e-12 relative (``tests/controllers/test_composite_kernel.py``) in a sixth
to a tenth of the time (0.1 to 0.3 ms for the chains' fast subsystems).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from flexarm_env.jit import cached_njit

__all__ = ["lqr", "dlqr", "sampled_lqr", "sampled_lqr_kernel", "PADE13", "DOUBLING_TOL", "MAX_DOUBLINGS"]

#: Coefficients b_0 ... b_13 of the degree-13 Pade approximant of exp (Higham 2005).
PADE13 = np.array([64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
                   129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
                   40840800.0, 960960.0, 16380.0, 182.0, 1.0])
#: Relative change of the Riccati solution between doublings at which :func:`sampled_lqr_kernel` stops.
DOUBLING_TOL = 1e-15
#: Most doublings :func:`sampled_lqr_kernel` tries (60 reach closed-loop poles of modulus 1 - 1e-17).
MAX_DOUBLINGS = 60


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




# -- the compiled regulator in plain loops: numba's np.linalg, matrix products, array expressions and
# slice assignments compile a wrapper or a loop nest each (30 s for this section written with them), and
# numba links and optimizes again every compiled callee into each caller: so three small leaves (matmul,
# solve, combine), compiled once, and the rest inlined into sampled_lqr_kernel (about 4 s in all). At these
# sizes (n <= 30) the loops, row by row and skipping zeros, are within a factor 2 of BLAS.
@cached_njit
def matmul(A, B, transpose_a):
    """A @ B, or A^T @ B if ``transpose_a``, as a new array (float64 matrices)."""
    n = A.shape[1] if transpose_a else A.shape[0]
    k = A.shape[0] if transpose_a else A.shape[1]
    out = np.zeros((n, B.shape[1]))
    for i in range(n):
        row = out[i]
        for p in range(k):
            a = A[p, i] if transpose_a else A[i, p]
            if a != 0.0:
                other = B[p]
                for j in range(row.shape[0]):
                    row[j] += a * other[j]
    return out


@cached_njit
def solve(A, B):
    """X with A X = B (A square, B a matrix): Gaussian elimination with partial pivoting on copies.
    A zero pivot gives infinities or NaN, never an exception (the caller checks the result)."""
    n = A.shape[0]
    LU = A.copy()
    X = B.copy()
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(LU[i, k]) > abs(LU[p, k]):
                p = i
        if p != k:
            for j in range(n):
                LU[k, j], LU[p, j] = LU[p, j], LU[k, j]
            for j in range(X.shape[1]):
                X[k, j], X[p, j] = X[p, j], X[k, j]
        pivot_row, pivot_x = LU[k], X[k]
        for i in range(k + 1, n):
            lik = LU[i, k] / LU[k, k]
            if lik != 0.0:
                row, x = LU[i], X[i]
                for j in range(k + 1, n):
                    row[j] -= lik * pivot_row[j]
                for j in range(x.shape[0]):
                    x[j] -= lik * pivot_x[j]
    for k in range(n - 1, -1, -1):
        x = X[k]
        for i in range(k + 1, n):
            c = LU[k, i]
            if c != 0.0:
                other = X[i]
                for j in range(x.shape[0]):
                    x[j] -= c * other[j]
        for j in range(x.shape[0]):
            x[j] /= LU[k, k]
    return X


@cached_njit
def combine(a, X, b, Y, d, transpose_x):
    """a X + b Y + d I, with X^T for X if ``transpose_x`` (so that a = b = 1/2 symmetrizes Y = X): a new
    array of Y's shape (square if d is not 0)."""
    n, m = Y.shape
    out = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            out[i, j] = a * (X[j, i] if transpose_x else X[i, j]) + b * Y[i, j]
    for i in range(min(n, m)):
        out[i, i] += d
    return out


@cached_njit(inline="always")
def matrix_exponential(X):
    """exp(X) of a square matrix: scaling and squaring of the degree-13 Pade approximant (Higham 2005),
    the scaling chosen by the 1-norm (theta_13 = 5.37)."""
    n = X.shape[0]
    norm = 0.0
    for j in range(n):
        column = 0.0
        for i in range(n):
            column += abs(X[i, j])
        norm = max(norm, column)
    squarings = 0
    if norm > 5.371920351148152:
        squarings = int(np.ceil(np.log2(norm / 5.371920351148152)))
    b = PADE13
    no = bool(False)  # noqa: UP018 (not a literal: numba would compile a copy of matmul for it)
    A = combine(0.5 ** squarings, X, 0.0, X, 0.0, no)
    A2 = matmul(A, A, no)
    A4 = matmul(A2, A2, no)
    A6 = matmul(A4, A2, no)
    odd_high, odd_low = np.empty((n, n)), np.empty((n, n))
    even_high, even_low = np.empty((n, n)), np.empty((n, n))
    for i in range(n):
        for j in range(n):
            odd_high[i, j] = b[13] * A6[i, j] + b[11] * A4[i, j] + b[9] * A2[i, j]
            odd_low[i, j] = b[7] * A6[i, j] + b[5] * A4[i, j] + b[3] * A2[i, j]
            even_high[i, j] = b[12] * A6[i, j] + b[10] * A4[i, j] + b[8] * A2[i, j]
            even_low[i, j] = b[6] * A6[i, j] + b[4] * A4[i, j] + b[2] * A2[i, j]
        odd_low[i, i] += b[1]
        even_low[i, i] += b[0]
    U = matmul(A, combine(1.0, matmul(A6, odd_high, no), 1.0, odd_low, 0.0, no), no)
    V = combine(1.0, matmul(A6, even_high, no), 1.0, even_low, 0.0, no)
    E = solve(combine(-1.0, U, 1.0, V, 0.0, no), combine(1.0, U, 1.0, V, 0.0, no))
    for _ in range(squarings):
        E = matmul(E, E, no)
    return E


@cached_njit(inline="always")
def doubling_dare(A, G, H):
    r"""The stabilizing solution of :math:`X = A^T X (I + G X)^{-1} A + H` by structure-preserving doubling:
    :math:`W = I + G_k H_k`, :math:`A_{k+1} = A_k W^{-1} A_k`, :math:`G_{k+1} = G_k + A_k W^{-1} G_k A_k^T`,
    :math:`H_{k+1} = H_k + A_k^T H_k W^{-1} A_k`; :math:`H_k \to X`. Returns (X, doublings), doublings -1
    if the change did not fall below :data:`DOUBLING_TOL` in :data:`MAX_DOUBLINGS` (or is not finite)."""
    n = A.shape[0]
    no, yes = bool(False), bool(True)  # noqa: UP018 (as above)
    G = G.copy()
    AG = np.empty((n, 2 * n))
    for k in range(MAX_DOUBLINGS):
        for i in range(n):
            for j in range(n):
                AG[i, j] = A[i, j]
                AG[i, n + j] = G[i, j]
        WiAG = solve(combine(0.0, G, 1.0, matmul(G, H, no), 1.0, no), AG)
        WiA = WiAG[:, :n].copy()
        AtHWiA = matmul(A, matmul(H, WiA, no), yes)
        AWiGAt = matmul(matmul(A, WiAG[:, n:].copy(), no), A.T.copy(), no)
        H1 = np.empty((n, n))
        change = 0.0
        size = 0.0
        for i in range(n):
            for j in range(n):
                H1[i, j] = H[i, j] + 0.5 * (AtHWiA[i, j] + AtHWiA[j, i])
                G[i, j] += 0.5 * (AWiGAt[i, j] + AWiGAt[j, i])
                change = max(change, abs(H1[i, j] - H[i, j]))
                size = max(size, abs(H1[i, j]))
        A = matmul(A, WiA, no)
        H = H1
        if change <= DOUBLING_TOL * size:
            return H, k + 1
        if not change < np.inf:
            break
    return H, -1


@cached_njit(inline="always")
def van_loan(A, B, Q, R, h):
    """exp([-F^T W; 0 F] h) of the module docstring, F = [A B; 0 0], W = diag(Q, R)."""
    n, m = B.shape
    N = n + m
    big = np.zeros((2 * N, 2 * N))
    for i in range(n):
        for j in range(n):
            big[i, j] = -A[j, i] * h
            big[N + i, N + j] = A[i, j] * h
            big[i, N + j] = Q[i, j] * h
        for j in range(m):
            big[n + j, i] = -B[i, j] * h
            big[N + i, N + n + j] = B[i, j] * h
    for i in range(m):
        for j in range(m):
            big[n + i, N + n + j] = R[i, j] * h
    return matrix_exponential(big)


@cached_njit
def sampled_lqr_kernel(A, B, Q, R, h):
    r""":func:`sampled_lqr` compiled (module docstring): (K (m, n), S (n, n), doublings) for the period ``h``.

    Van Loan's :math:`\exp([-F^T\ W;\ 0\ F]\,h)` gives :math:`A_d, B_d, Q_d, N_d, R_d`; with
    :math:`\hat A = A_d - B_d R_d^{-1} N_d^T`, :math:`\hat Q = Q_d - N_d R_d^{-1} N_d^T` and
    :math:`G = B_d R_d^{-1} B_d^T`, :func:`doubling_dare` gives S and
    :math:`K = (R_d + B_d^T S B_d)^{-1}(B_d^T S A_d + N_d^T)`. ``doublings`` is -1 if the doubling did not
    converge (then K is not to be used). The arguments are C-ordered float64 arrays (A (n, n), B (n, m),
    Q (n, n), R (m, m)) and the period h > 0.
    """
    n, m = B.shape
    N = n + m
    no, yes = bool(False), bool(True)  # noqa: UP018 (as above)
    E = van_loan(A, B, Q, R, h)
    Phi = E[N:, N:].copy()
    cost = matmul(Phi, E[:N, N:].copy(), yes)
    cost = combine(0.5, cost, 0.5, cost, 0.0, yes)
    Qd = cost[:n, :n].copy()
    Nd = cost[:n, n:].copy()
    Rd = cost[n:, n:].copy()
    Ad = Phi[:n, :n].copy()
    Bd = Phi[:n, n:].copy()
    RiNt = solve(Rd, Nd.T.copy())
    G = matmul(Bd, solve(Rd, Bd.T.copy()), no)
    Qh = combine(-1.0, matmul(Nd, RiNt, no), 1.0, Qd, 0.0, no)
    S, doublings = doubling_dare(combine(-1.0, matmul(Bd, RiNt, no), 1.0, Ad, 0.0, no),
                                 combine(0.5, G, 0.5, G, 0.0, yes), combine(0.5, Qh, 0.5, Qh, 0.0, yes))
    SB = matmul(S, Bd, no)
    K = solve(combine(1.0, Rd, 1.0, matmul(Bd, SB, yes), 0.0, no), combine(1.0, Nd, 1.0, matmul(SB, Ad, yes), 0.0, yes))
    return K, S, doublings

r"""Compiled evaluation of the multibody equations (eqs. 1-4 of the paper).

The DAE is written, for the integrators, as

.. math::

    M(q)\,\ddot q + f(q, \dot q, \lambda, t) = 0, \qquad \varphi(q, t) = 0,

    f = \varphi_q^T \lambda + K q + C \dot q - Q_v(q, \dot q) - F(u),

with the quadratic-velocity vector of eq. 4, :math:`Q_v = -\dot M \dot q + \frac12
\partial_q (\dot q^T M \dot q)^T`, worked out in closed form from the kinetic energy of
:mod:`flexarm_env.model.bodies`. Per body, with :math:`\omega = \dot\theta`,
:math:`w_R = [c_x\omega^2 + 2\omega\bar\phi^T\dot q_f + \dot q_f^T\bar H\dot q_f,\;
c_y\omega^2 + 2\omega q_f^T\bar H\dot q_f]`:

.. math::

    Q_{v,R} = A w_R, \qquad Q_{v,\theta} = -2\omega\, q_f^T (M_{tt} - G)\,\dot q_f, \qquad
    Q_{v,f} = \omega^2 (M_{tt} - G)\, q_f.

:func:`evaluate` also returns the exact derivatives the Newton iteration needs (the
Jacobian blocks of eqs. 23-24): :math:`\partial(M a)/\partial q` (T1),
:math:`\partial(\varphi_q^T\lambda)/\partial q` (T2), :math:`K` (T3),
:math:`\partial Q_v/\partial q`, :math:`\partial Q_v/\partial\dot q` (T4); the applied
joint torque does not depend on the state, so T5 = 0. All are analytic, exact derivatives
of the same expressions (checked against finite differences in the tests), which gives
Newton its quadratic convergence. :math:`\gamma` is the right-hand side of the
acceleration-level constraint :math:`\varphi_q \ddot q = \gamma`.

:func:`evaluate` is a sequence of compiled parts, inlined into it (numba IR): per body
:func:`_body_terms` (M, K q + C qd - Q_v) and :func:`_body_tangents` (T1, T3, T4); per
joint :func:`_joint_rows` (phi, phi_q, gamma, phi_q^T lambda and T2 of the position rows)
and :func:`_weld_row`; then :func:`_driver_rows`, and :func:`input_force` (a kernel of its
own) adds F. The kinematics of a body point, :math:`u = u_0 + [-\frac12 q_f^T H q_f,\;
S^T q_f]`, and its rate products are written once, in :func:`_point_kinematics`, for
:func:`evaluate`, :func:`point_position` and :func:`constraint_tangents` alike.

Conventions: the multiplier of a joint's position rows is the force the parent exerts on
the child, in the inertial frame [N]; of a weld's angle row and a driving constraint, the
torque on the child [N m].
"""

from __future__ import annotations

import numpy as np

from .._jit import cached_njit

__all__ = [
    "evaluate", "input_force", "constraint_residual", "joint_angle", "point_position", "momentum_and_energy",
    "work_size",
]

REVOLUTE, WELD = 0, 1


def work_size(model) -> tuple[int, int]:
    """Shape of the scratch array :func:`evaluate` needs."""
    return (6, model.phibar.shape[1])


# -- point kinematics: the one place u(q_f) and its rates are written ------------------
@cached_njit(inline="always")
def _point_kinematics(u0, S, H, q, qd, a, fo, k, Hq, Hv, Ha):
    r"""Body-frame position of a body point and its rate products.

    :math:`u = u_0 + [-\frac12 q_f^T H q_f,\; S^T q_f]` [m], where ``S`` (transverse) and ``H``
    (foreshortening, symmetric) are the point's shape data and ``fo``, ``k`` the body's first
    modal coordinate and number of modes; the body-frame Jacobian is
    :math:`\partial u/\partial q_f = [-(H q_f)^T; S^T]` and :math:`\dot u = [-(H q_f)^T\dot q_f,\;
    S^T\dot q_f]`. With a body's (c0, phibar, Hbar) for (u0, S, H), u is its first moment of
    mass c(q_f) [kg m].

    Returns :math:`(u_x,\; u_y,\; S^T\dot q_f,\; S^T a_f,\; (H q_f)^T\dot q_f,\; (H q_f)^T a_f,\;
    \dot q_f^T H\dot q_f,\; q_f^T H\dot q_f)` and fills ``Hq = H q_f``, ``Hv = H qd_f``,
    ``Ha = H a_f`` (each unless None). ``a`` is any vector of length n (accelerations, or a
    direction); the compiler drops what a caller leaves unused. The last product equals the
    fifth (H symmetric), summed in another order: the body terms use it.
    """
    ux = u0[0]
    uy = u0[1]
    Sv = 0.0
    Sa = 0.0
    Hqv = 0.0
    Hqa = 0.0
    vHv = 0.0
    qHv = 0.0
    for i in range(k):
        hq = 0.0
        hv = 0.0
        ha = 0.0
        for j in range(k):
            hq += H[i, j] * q[fo + j]
            hv += H[i, j] * qd[fo + j]
            ha += H[i, j] * a[fo + j]
        if Hq is not None:
            Hq[i] = hq
        if Hv is not None:
            Hv[i] = hv
        if Ha is not None:
            Ha[i] = ha
        qi = q[fo + i]
        vi = qd[fo + i]
        ai = a[fo + i]
        ux -= 0.5 * qi * hq
        uy += S[i] * qi
        Sv += S[i] * vi
        Sa += S[i] * ai
        Hqv += hq * vi
        Hqa += hq * ai
        vHv += vi * hv
        qHv += qi * hv
    return ux, uy, Sv, Sa, Hqv, Hqa, vHv, qHv


@cached_njit(inline="always")
def _point_acceleration_rest(w, ux, uy, Sv, Hqv, vHv):
    r"""Velocity-quadratic part of a point's acceleration, in the body frame [m/s^2].

    :math:`\ddot r = \ddot R + A\tilde J u\,\ddot\theta + A\,\partial_{q_f}u\,\ddot q_f + A v` with
    :math:`v = -u\omega^2 + 2\omega\tilde J\dot u + [-\dot q_f^T H\dot q_f, 0]`; a joint's
    position rows have :math:`\gamma = -\sigma A v`.
    """
    vx = -ux * w * w - 2.0 * w * Sv - vHv
    vy = -uy * w * w - 2.0 * w * Hqv
    return vx, vy


# -- the DAE terms ---------------------------------------------------------------------
@cached_njit
def evaluate(model, q, qd, a, lam, u, drive, tangents, M, f, dMa, dfq, dfv, phi, phiq, gamma, work):
    """Fill M, f, phi, phi_q, gamma (and the tangents if ``tangents``) at (q, qd, a, lam).

    ``u`` are the joint torques of the actuated joints, ``drive[d] = (theta_d, dtheta_d,
    ddtheta_d)`` the prescribed motion of each driving constraint at this time.
    """
    _zero_outputs(M, f, phi, phiq, gamma)
    if tangents:
        _zero_tangents(dMa, dfq, dfv)
    for b in range(model.mass.shape[0]):
        state = _body_terms(model, b, q, qd, a, M, f, work)
        if tangents:
            _body_tangents(model, b, a, state, dMa, dfq, dfv, work)
    for jt in range(model.jt_type.shape[0]):
        _joint_rows(model, jt, q, qd, lam, tangents, f, dfq, phi, phiq, gamma, work[5])
        if model.jt_type[jt] == WELD:
            _weld_row(model, jt, q, lam, phi, phiq, f)
    _driver_rows(model, q, lam, drive, phi, phiq, f, gamma)
    # Applied joint torques F: +tau on the child's cross-section, -tau on the parent's.
    input_force(model, u, -1.0, f)


# Why the parts look as they do (speed). numba counts the references to every array
# variable, an argument of an inlined part included, and its pruning of those counts gives
# up on an array last used inside a branch outside a loop; one count left over keeps all
# those around it, and their atomic updates then cost ten times the evaluation (2.2 us
# instead of 0.2 us on the one-link arm). So a part takes only arrays it uses
# unconditionally, and the branches on ``tangents`` and the joint type sit in the loops of
# evaluate and _joint_rows. To check a change, compile into an empty NUMBA_CACHE_DIR (a
# cached kernel cannot be inspected): ``evaluate.inspect_llvm(sig)`` should call
# NRT_incref/NRT_decref only in its Python wrapper.
@cached_njit(inline="always")
def _zero_outputs(M, f, phi, phiq, gamma):
    """Zero M, f, phi, phi_q and gamma."""
    M[:, :] = 0.0
    f[:] = 0.0
    phi[:] = 0.0
    phiq[:, :] = 0.0
    gamma[:] = 0.0


@cached_njit(inline="always")
def _zero_tangents(dMa, dfq, dfv):
    """Zero the tangents T1, df/dq and df/dqd."""
    dMa[:, :] = 0.0
    dfq[:, :] = 0.0
    dfv[:, :] = 0.0


# -- bodies: M, K q + C qd - Q_v and their tangents --------------------------------------
@cached_njit(inline="always")
def _body_terms(model, b, q, qd, a, M, f, work):
    r"""Body ``b``'s blocks of M and of f = K q + C qd - Q_v.

    ``work`` rows 0-4 receive Hbar q_f, Hbar qd_f, Hbar a_f, (M_tt - G) q_f, (M_tt - G) qd_f;
    returns the scalars :func:`_body_tangents` needs.
    """
    Hq = work[0]
    Hv = work[1]
    Ha = work[2]
    MGq = work[3]
    MGv = work[4]
    r = 3 * b
    th = q[r + 2]
    w = qd[r + 2]
    c = np.cos(th)
    s = np.sin(th)
    cx, cy, inertia, phib_v, phib_a, Hq_a, qHv, vHv, qMGv = _body_state(model, b, q, qd, a, Hq, Hv, Ha, MGq, MGv)
    _body_mass_matrix(model, b, c, s, cx, cy, inertia, Hq, M)
    # w_R of the module docstring: Q_v,R = A w_R
    wx = cx * w * w + 2.0 * w * phib_v + vHv
    wy = cy * w * w + 2.0 * w * qHv
    _body_forces(model, b, q, qd, w, c, s, wx, wy, qMGv, MGq, f)
    return c, s, w, cx, cy, phib_v, phib_a, Hq_a, qHv, qMGv, wx, wy


@cached_njit(inline="always")
def _body_tangents(model, b, a, state, dMa, dfq, dfv, work):
    """Body ``b``'s parts of T1, T3 and T4, from the ``state`` and ``work`` of :func:`_body_terms`."""
    c, s, w, cx, cy, phib_v, phib_a, Hq_a, qHv, qMGv, wx, wy = state
    Hq = work[0]
    Hv = work[1]
    Ha = work[2]
    MGq = work[3]
    MGv = work[4]
    _body_mass_tangent(model, b, a, c, s, cx, cy, phib_a, Hq_a, Hq, Ha, MGq, dMa)
    _body_force_tangent_q(model, b, w, c, s, wx, wy, Hq, Hv, MGv, dfq)
    _body_force_tangent_qd(model, b, w, c, s, cx, cy, phib_v, qHv, qMGv, Hq, Hv, MGq, dfv)


@cached_njit(inline="always")
def _body_state(model, b, q, qd, a, Hq, Hv, Ha, MGq, MGv):
    r"""Configuration-dependent inertia of body ``b`` and the rate products of its Q_v.

    Returns the first moment :math:`c(q_f)` [kg m] (:func:`_point_kinematics` with c0, phibar,
    Hbar), :math:`J = J_0 + q_f^T (M_{tt} - G) q_f` [kg m^2], :math:`\bar\phi^T\dot q_f`,
    :math:`\bar\phi^T a_f`, :math:`(\bar H q_f)^T a_f`, :math:`q_f^T\bar H\dot q_f`,
    :math:`\dot q_f^T\bar H\dot q_f` and :math:`q_f^T (M_{tt} - G)\dot q_f`; fills the
    five vectors of :func:`_body_terms`.
    """
    fo = model.body_f[b]
    k = model.body_nm[b]
    S = model.phibar[b]
    H = model.Hbar[b]
    cx, cy, phib_v, phib_a, _, Hq_a, vHv, qHv = _point_kinematics(model.c0[b], S, H, q, qd, a, fo, k, Hq, Hv, Ha)
    inertia = model.J0[b]
    qMGv = 0.0
    for i in range(k):
        mq = 0.0
        mv = 0.0
        for j in range(k):
            mq += model.MG[b, i, j] * q[fo + j]
            mv += model.MG[b, i, j] * qd[fo + j]
        MGq[i] = mq
        MGv[i] = mv
        inertia += q[fo + i] * mq
        qMGv += q[fo + i] * mv
    return cx, cy, inertia, phib_v, phib_a, Hq_a, qHv, vHv, qMGv


@cached_njit(inline="always")
def _body_mass_matrix(model, b, c, s, cx, cy, inertia, Hq, M):
    r"""Body ``b``'s block of the mass matrix M(q) (eq. 1) [kg, kg m, kg m^2].

    :math:`[m I,\; A\tilde J c,\; A C_q;\; .,\; J_0 + q_f^T (M_{tt} - G) q_f,\; s^T;\; .,\; .,\; M_{ff}]`,
    with :math:`C_q = \partial c/\partial q_f = [-\bar H q_f; \bar\phi^T]`.
    """
    r = 3 * b
    fo = model.body_f[b]
    k = model.body_nm[b]
    M[r, r] = model.mass[b]
    M[r + 1, r + 1] = model.mass[b]
    M[r, r + 2] = -c * cy - s * cx
    M[r + 1, r + 2] = -s * cy + c * cx
    M[r + 2, r] = M[r, r + 2]
    M[r + 2, r + 1] = M[r + 1, r + 2]
    M[r + 2, r + 2] = inertia
    for i in range(k):
        col = fo + i
        M[r, col] = -c * Hq[i] - s * model.phibar[b, i]
        M[r + 1, col] = -s * Hq[i] + c * model.phibar[b, i]
        M[r + 2, col] = model.s[b, i]
        M[col, r] = M[r, col]
        M[col, r + 1] = M[r + 1, col]
        M[col, r + 2] = M[r + 2, col]
        for j in range(k):
            M[col, fo + j] = model.M_ff[b, i, j]


@cached_njit(inline="always")
def _body_forces(model, b, q, qd, w, c, s, wx, wy, qMGv, MGq, f):
    r"""Body ``b``'s part of f: elastic and damping forces K q_f + C qd_f minus Q_v (eq. 4).

    :math:`Q_{v,R} = A w_R` [N], :math:`Q_{v,\theta} = -2\omega q_f^T (M_{tt} - G)\dot q_f`
    [N m], :math:`Q_{v,f} = \omega^2 (M_{tt} - G) q_f` [N]; ``(wx, wy)`` is
    :math:`w_R` [N], ``MGq`` is :math:`(M_{tt} - G) q_f` [kg m].
    """
    r = 3 * b
    fo = model.body_f[b]
    k = model.body_nm[b]
    f[r] -= c * wx - s * wy
    f[r + 1] -= s * wx + c * wy
    f[r + 2] += 2.0 * w * qMGv
    for i in range(k):
        acc = -w * w * MGq[i]
        for j in range(k):
            acc += model.K[b, i, j] * q[fo + j] + model.C[b, i, j] * qd[fo + j]
        f[fo + i] += acc


@cached_njit(inline="always")
def _body_mass_tangent(model, b, a, c, s, cx, cy, phib_a, Hq_a, Hq, Ha, MGq, dMa):
    r"""Body ``b``'s part of T1 = :math:`\partial(M a)/\partial q` at fixed a [kg m/s^2 per m or rad]."""
    r = 3 * b
    fo = model.body_f[b]
    k = model.body_nm[b]
    aRx = a[r]
    aRy = a[r + 1]
    ath = a[r + 2]
    rho0 = c * aRx + s * aRy  # A^T a_R
    rho1 = -s * aRx + c * aRy
    ex = -cx * ath - phib_a
    ey = -cy * ath - Hq_a
    dMa[r, r + 2] += c * ex - s * ey
    dMa[r + 1, r + 2] += s * ex + c * ey
    dMa[r + 2, r + 2] += -((c * cx - s * cy) * aRx + (s * cx + c * cy) * aRy)
    for i in range(k):
        col = fo + i
        ex = -model.phibar[b, i] * ath - Ha[i]
        ey = -Hq[i] * ath
        dMa[r, col] += c * ex - s * ey
        dMa[r + 1, col] += s * ex + c * ey
        dMa[r + 2, col] += -(rho0 * model.phibar[b, i] + rho1 * Hq[i]) + 2.0 * ath * MGq[i]
        dMa[col, r + 2] += -(Hq[i] * rho1 + model.phibar[b, i] * rho0)
        for j in range(k):
            dMa[col, fo + j] += -rho0 * model.Hbar[b, i, j]


@cached_njit(inline="always")
def _body_force_tangent_q(model, b, w, c, s, wx, wy, Hq, Hv, MGv, dfq):
    r"""Body ``b``'s part of :math:`\partial f/\partial q`: T3 = K minus :math:`\partial Q_v/\partial q` (T4)."""
    r = 3 * b
    fo = model.body_f[b]
    k = model.body_nm[b]
    dfq[r, r + 2] += c * wy + s * wx  # -A J w_R = A [w_y, -w_x]
    dfq[r + 1, r + 2] += s * wy - c * wx
    for i in range(k):
        col = fo + i
        ex = w * w * Hq[i]
        ey = -(w * w * model.phibar[b, i] + 2.0 * w * Hv[i])
        dfq[r, col] += c * ex - s * ey
        dfq[r + 1, col] += s * ex + c * ey
        dfq[r + 2, col] += 2.0 * w * MGv[i]
        for j in range(k):
            dfq[col, fo + j] += model.K[b, i, j] - w * w * model.MG[b, i, j]


@cached_njit(inline="always")
def _body_force_tangent_qd(model, b, w, c, s, cx, cy, phib_v, qHv, qMGv, Hq, Hv, MGq, dfv):
    r"""Body ``b``'s part of :math:`\partial f/\partial\dot q`: C minus :math:`\partial Q_v/\partial\dot q` (T4)."""
    r = 3 * b
    fo = model.body_f[b]
    k = model.body_nm[b]
    ex = -(2.0 * cx * w + 2.0 * phib_v)
    ey = -(2.0 * cy * w + 2.0 * qHv)
    dfv[r, r + 2] += c * ex - s * ey
    dfv[r + 1, r + 2] += s * ex + c * ey
    dfv[r + 2, r + 2] += 2.0 * qMGv
    for i in range(k):
        col = fo + i
        ex = -(2.0 * w * model.phibar[b, i] + 2.0 * Hv[i])
        ey = -2.0 * w * Hq[i]
        dfv[r, col] += c * ex - s * ey
        dfv[r + 1, col] += s * ex + c * ey
        dfv[r + 2, col] += 2.0 * w * MGq[i]
        dfv[col, r + 2] += -2.0 * w * MGq[i]
        for j in range(k):
            dfv[col, fo + j] += model.C[b, i, j]


# -- joints and drivers: phi, phi_q, gamma, phi_q^T lambda and T2 ------------------------
@cached_njit(inline="always")
def _joint_rows(model, jt, q, qd, lam, tangents, f, dfq, phi, phiq, gamma, HPq):
    r"""Joint ``jt``'s position rows and their reactions.

    :math:`\varphi = r_{parent} - r_{child}` [m] (sigma = +1, -1; a ground point is a
    constant), its :math:`\varphi_q`, :math:`\gamma` [m/s^2], the reaction
    :math:`\varphi_q^T\lambda` into f [N, N m] and (``tangents``) its derivative T2 into
    dfq. ``HPq`` is scratch for H q_f of each point.
    """
    row = model.jt_row[jt]
    lx = lam[row]
    ly = lam[row + 1]
    for side in range(2):
        sigma = 1.0 if side == 0 else -1.0
        b = model.jt_body[jt, side]
        if b < 0:
            phi[row] += sigma * model.jt_u0[jt, side, 0]
            phi[row + 1] += sigma * model.jt_u0[jt, side, 1]
        else:
            ux, uy, c, s = _joint_point(model, jt, side, b, sigma, row, q, qd, lx, ly, f, phi, phiq, gamma, HPq)
            if tangents:
                _joint_point_tangent(model, jt, side, b, sigma, c, s, lx, ly, ux, uy, HPq, dfq)


@cached_njit(inline="always")
def _joint_point(model, jt, side, b, sigma, row, q, qd, lx, ly, f, phi, phiq, gamma, HPq):
    r"""One side's point of joint ``jt`` on body ``b``, :math:`\sigma r(q)`, into the joint's rows.

    phi [m], :math:`\varphi_q` (:math:`\partial r/\partial(R, \theta, q_f) = [I,\; A\tilde J u,\;
    A\,\partial_{q_f}u]`), gamma [m/s^2] and :math:`\varphi_q^T\lambda` into f [N, N m]; fills
    ``HPq = H q_f`` and returns (u_x, u_y, cos theta, sin theta) for :func:`_joint_point_tangent`.
    """
    r = 3 * b
    fo = model.body_f[b]
    k = model.body_nm[b]
    th = q[r + 2]
    w = qd[r + 2]
    c = np.cos(th)
    s = np.sin(th)
    S = model.jt_S[jt, side]
    H = model.jt_H[jt, side]
    ux, uy, Sv, _, HPqv, _, vHPv, _ = _point_kinematics(model.jt_u0[jt, side], S, H, q, qd, qd, fo, k, HPq, None, None)
    # position and Jacobian
    phi[row] += sigma * (q[r] + c * ux - s * uy)
    phi[row + 1] += sigma * (q[r + 1] + s * ux + c * uy)
    phiq[row, r] += sigma
    phiq[row + 1, r + 1] += sigma
    phiq[row, r + 2] += sigma * (-c * uy - s * ux)
    phiq[row + 1, r + 2] += sigma * (-s * uy + c * ux)
    for i in range(k):
        dx = -HPq[i]
        dy = S[i]
        phiq[row, fo + i] += sigma * (c * dx - s * dy)
        phiq[row + 1, fo + i] += sigma * (s * dx + c * dy)
    # acceleration-level right-hand side
    vx, vy = _point_acceleration_rest(w, ux, uy, Sv, HPqv, vHPv)
    gamma[row] -= sigma * (c * vx - s * vy)
    gamma[row + 1] -= sigma * (s * vx + c * vy)
    # phi_q^T lambda
    l0 = c * lx + s * ly  # A^T lambda
    l1 = -s * lx + c * ly
    f[r] += sigma * lx
    f[r + 1] += sigma * ly
    f[r + 2] += sigma * (-l0 * uy + l1 * ux)
    for i in range(k):
        f[fo + i] += sigma * (-l0 * HPq[i] + l1 * S[i])
    return ux, uy, c, s


@cached_njit(inline="always")
def _joint_point_tangent(model, jt, side, b, sigma, c, s, lx, ly, ux, uy, Hq, dfq):
    r"""T2 of one joint point, :math:`\partial(\sigma\,r_q^T\lambda)/\partial q` at fixed lambda [N per m or rad].

    Nonzero in the (theta, q_f) block only: the point's Jacobian depends on theta and q_f.
    ``(ux, uy, c, s)`` and ``Hq`` are those of :func:`_joint_point`.
    """
    r = 3 * b
    fo = model.body_f[b]
    k = model.body_nm[b]
    S = model.jt_S[jt, side]
    H = model.jt_H[jt, side]
    l0 = c * lx + s * ly  # A^T lambda
    l1 = -s * lx + c * ly
    dfq[r + 2, r + 2] += -sigma * (l0 * ux + l1 * uy)
    for i in range(k):
        t = sigma * (-l0 * S[i] - l1 * Hq[i])
        dfq[r + 2, fo + i] += t
        dfq[fo + i, r + 2] += t
        for j in range(k):
            dfq[fo + i, fo + j] += -sigma * l0 * H[i, j]


@cached_njit(inline="always")
def _weld_row(model, jt, q, lam, phi, phiq, f):
    """A weld's angle row, relative angle minus the weld angle [rad], and its reaction torque [N m]."""
    row = model.jt_row[jt] + 2
    _angle_row(model, jt, row, q, lam[row], phi, phiq, f)
    phi[row] += model.jt_offset[jt] - model.jt_angle0[jt]


@cached_njit(inline="always")
def _driver_rows(model, q, lam, drive, phi, phiq, f, gamma):
    r"""Driving constraints :math:`\varphi = \theta_{rel}(q) - \theta_d(t)` [rad].

    Their :math:`\varphi_q`, :math:`\gamma = \ddot\theta_d` [rad/s^2] and the reaction
    torque :math:`\varphi_q^T\lambda` [N m] into f; linear in q, so no tangent.
    """
    for d in range(model.dr_joint.shape[0]):
        jt = model.dr_joint[d]
        row = model.dr_row[d]
        _angle_row(model, jt, row, q, lam[row], phi, phiq, f)
        phi[row] += model.jt_offset[jt] - drive[d, 0]
        gamma[row] += drive[d, 2]


@cached_njit
def input_force(model, u, scale, out):
    """Add ``scale`` times the generalized force F(u) of the joint torques to ``out``.

    +tau acts on the child's cross-section, -tau on the parent's; F does not depend on the
    state (the torque acts through the constant slopes psi of the joint points).
    """
    for i in range(model.act_joint.shape[0]):
        jt = model.act_joint[i]
        tau = scale * u[i]
        for side in range(2):
            b = model.jt_body[jt, side]
            if b < 0:
                continue
            sign = 1.0 if side == 1 else -1.0
            out[3 * b + 2] += sign * tau
            fo = model.body_f[b]
            for j in range(model.body_nm[b]):
                out[fo + j] += sign * tau * model.jt_psi[jt, side, j]


@cached_njit(inline="always")
def constraint_residual(model, q, drive):
    """max |phi(q, t)|: the position constraints only, without the rest of :func:`evaluate`.

    Inlined into its compiled callers with :func:`point_position` and :func:`joint_angle`
    (one library to compile on the first reset instead of four).
    """
    out = 0.0
    for jt in range(model.jt_type.shape[0]):
        px = 0.0
        py = 0.0
        for side in range(2):
            sigma = 1.0 if side == 0 else -1.0
            b = model.jt_body[jt, side]
            if b < 0:
                px += sigma * model.jt_u0[jt, side, 0]
                py += sigma * model.jt_u0[jt, side, 1]
                continue
            x, y = point_position(b, model.jt_u0[jt, side], model.jt_S[jt, side], model.jt_H[jt, side], q,
                                  model.body_f, model.body_nm)
            px += sigma * x
            py += sigma * y
        out = max(out, abs(px), abs(py))
        if model.jt_type[jt] == WELD:
            a, _ = joint_angle(model, jt, q, q)
            out = max(out, abs(a - model.jt_angle0[jt]))
    for d in range(model.dr_joint.shape[0]):
        a, _ = joint_angle(model, model.dr_joint[d], q, q)
        out = max(out, abs(a - drive[d, 0]))
    return out


@cached_njit(no_cpython_wrapper=True)
def _angle_row(model, jt, row, q, lam_row, phi, phiq, f):
    """Relative angle (child - parent cross-section) into one constraint row."""
    for side in range(2):
        b = model.jt_body[jt, side]
        if b < 0:
            continue
        sign = 1.0 if side == 1 else -1.0
        r = 3 * b
        fo = model.body_f[b]
        phi[row] += sign * q[r + 2]
        phiq[row, r + 2] += sign
        f[r + 2] += sign * lam_row
        for j in range(model.body_nm[b]):
            p = model.jt_psi[jt, side, j]
            phi[row] += sign * p * q[fo + j]
            phiq[row, fo + j] += sign * p
            f[fo + j] += sign * p * lam_row


@cached_njit(inline="always")
def joint_angle(model, jt, q, qd):
    """Relative angle and rate of joint ``jt`` (child cross-section minus parent's)."""
    angle = model.jt_offset[jt]
    rate = 0.0
    for side in range(2):
        b = model.jt_body[jt, side]
        if b < 0:
            continue
        sign = 1.0 if side == 1 else -1.0
        r = 3 * b
        fo = model.body_f[b]
        angle += sign * q[r + 2]
        rate += sign * qd[r + 2]
        for j in range(model.body_nm[b]):
            angle += sign * model.jt_psi[jt, side, j] * q[fo + j]
            rate += sign * model.jt_psi[jt, side, j] * qd[fo + j]
    return angle, rate


@cached_njit(inline="always")
def point_position(b, u0, S, H, q, body_f, body_nm):
    """Inertial position of a body point r = R + A(theta) u(q_f) (u: :func:`_point_kinematics`)."""
    r = 3 * b
    ux, uy, _, _, _, _, _, _ = _point_kinematics(u0, S, H, q, q, q, body_f[b], body_nm[b], None, None, None)
    c = np.cos(q[r + 2])
    s = np.sin(q[r + 2])
    return q[r] + c * ux - s * uy, q[r + 1] + s * ux + c * uy


@cached_njit
def momentum_and_energy(model, M, q, qd):
    """Angular momentum about the origin, kinetic and strain energy, given M(q).

    The angular momentum is the momentum conjugate to a rigid rotation of the whole system,
    sum_b (p_theta_b + R_b x p_R_b) with p = M qd.
    """
    n = model.n
    p = np.zeros(n)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += M[i, j] * qd[j]
        p[i] = acc
    kinetic = 0.0
    for i in range(n):
        kinetic += 0.5 * qd[i] * p[i]
    angular = 0.0
    strain = 0.0
    for b in range(model.mass.shape[0]):
        r = 3 * b
        angular += p[r + 2] + q[r] * p[r + 1] - q[r + 1] * p[r]
        fo = model.body_f[b]
        for i in range(model.body_nm[b]):
            for j in range(model.body_nm[b]):
                strain += 0.5 * q[fo + i] * model.K[b, i, j] * q[fo + j]
    return angular, kinetic, strain


@cached_njit
def constraint_tangents(model, q, qd, a, dPa, dgq, dgv, work):
    """Second derivatives of the position constraints, for linearization.

    dPa = d(phi_q a)/dq at fixed a, dgq = d gamma/dq, dgv = d gamma/dqd (all m x n). The
    angle rows and driving constraints are linear in q and add nothing.
    """
    dPa[:, :] = 0.0
    dgq[:, :] = 0.0
    dgv[:, :] = 0.0
    HPq = work[0]
    HPv = work[1]
    HPa = work[2]
    for jt in range(model.jt_type.shape[0]):
        row = model.jt_row[jt]
        for side in range(2):
            sigma = 1.0 if side == 0 else -1.0
            b = model.jt_body[jt, side]
            if b < 0:
                continue
            r = 3 * b
            fo = model.body_f[b]
            k = model.body_nm[b]
            c = np.cos(q[r + 2])
            s = np.sin(q[r + 2])
            w = qd[r + 2]
            ath = a[r + 2]
            S = model.jt_S[jt, side]
            H = model.jt_H[jt, side]
            ux, uy, Sv, Sa, HPqv, HPqa, vHPv, _ = _point_kinematics(model.jt_u0[jt, side], S, H, q, qd, a, fo, k,
                                                                   HPq, HPv, HPa)
            # phi_q a = sigma (a_R + A J u a_th + A D a_f), D a_f = [-HPq.a_f, S.a_f]
            ex = -ux * ath - Sa  # -u a_th + J D a_f, J D a_f = [-S.a_f, -HPq.a_f]
            ey = -uy * ath - HPqa
            dPa[row, r + 2] += sigma * (c * ex - s * ey)
            dPa[row + 1, r + 2] += sigma * (s * ex + c * ey)
            for i in range(k):
                ex = -S[i] * ath - HPa[i]  # J D_i a_th + d(D a_f)/dq_i
                ey = -HPq[i] * ath
                dPa[row, fo + i] += sigma * (c * ex - s * ey)
                dPa[row + 1, fo + i] += sigma * (s * ex + c * ey)
            # gamma = -sigma A vec, vec = [-ux w^2 - 2 w S.v - v.HP v, -uy w^2 - 2 w HPq.v]
            vx, vy = _point_acceleration_rest(w, ux, uy, Sv, HPqv, vHPv)
            dgq[row, r + 2] += -sigma * (-c * vy - s * vx)  # -sigma A J vec
            dgq[row + 1, r + 2] += -sigma * (-s * vy + c * vx)
            ex = -2.0 * ux * w - 2.0 * Sv
            ey = -2.0 * uy * w - 2.0 * HPqv
            dgv[row, r + 2] += -sigma * (c * ex - s * ey)
            dgv[row + 1, r + 2] += -sigma * (s * ex + c * ey)
            for i in range(k):
                ex = HPq[i] * w * w
                ey = -S[i] * w * w - 2.0 * w * HPv[i]
                dgq[row, fo + i] += -sigma * (c * ex - s * ey)
                dgq[row + 1, fo + i] += -sigma * (s * ex + c * ey)
                ex = -2.0 * w * S[i] - 2.0 * HPv[i]
                ey = -2.0 * w * HPq[i]
                dgv[row, fo + i] += -sigma * (c * ex - s * ey)
                dgv[row + 1, fo + i] += -sigma * (s * ex + c * ey)

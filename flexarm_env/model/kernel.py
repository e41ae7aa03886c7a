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


@cached_njit
def evaluate(model, q, qd, a, lam, u, drive, tangents, M, f, dMa, dfq, dfv, phi, phiq, gamma, work):
    """Fill M, f, phi, phi_q, gamma (and the tangents if ``tangents``) at (q, qd, a, lam).

    ``u`` are the joint torques of the actuated joints, ``drive[d] = (theta_d, dtheta_d,
    ddtheta_d)`` the prescribed motion of each driving constraint at this time.
    """
    nb = model.mass.shape[0]
    M[:, :] = 0.0
    f[:] = 0.0
    phi[:] = 0.0
    phiq[:, :] = 0.0
    gamma[:] = 0.0
    if tangents:
        dMa[:, :] = 0.0
        dfq[:, :] = 0.0
        dfv[:, :] = 0.0
    Hq = work[0]
    Hv = work[1]
    Ha = work[2]
    MGq = work[3]
    MGv = work[4]

    for b in range(nb):
        r = 3 * b
        fo = model.body_f[b]
        k = model.body_nm[b]
        th = q[r + 2]
        w = qd[r + 2]
        c = np.cos(th)
        s = np.sin(th)
        mass = model.mass[b]
        cx = model.c0[b, 0]
        cy = model.c0[b, 1]
        inertia = model.J0[b]
        phib_v = 0.0
        qHv = 0.0
        vHv = 0.0
        qMGv = 0.0
        for i in range(k):
            hq = 0.0
            hv = 0.0
            ha = 0.0
            mq = 0.0
            mv = 0.0
            for j in range(k):
                hq += model.Hbar[b, i, j] * q[fo + j]
                hv += model.Hbar[b, i, j] * qd[fo + j]
                ha += model.Hbar[b, i, j] * a[fo + j]
                mq += model.MG[b, i, j] * q[fo + j]
                mv += model.MG[b, i, j] * qd[fo + j]
            Hq[i] = hq
            Hv[i] = hv
            Ha[i] = ha
            MGq[i] = mq
            MGv[i] = mv
        for i in range(k):
            qi = q[fo + i]
            vi = qd[fo + i]
            cx -= 0.5 * qi * Hq[i]
            cy += model.phibar[b, i] * qi
            inertia += qi * MGq[i]
            phib_v += model.phibar[b, i] * vi
            qHv += qi * Hv[i]
            vHv += vi * Hv[i]
            qMGv += qi * MGv[i]

        # Mass matrix: [m I, A J c, A C_q; ., J0 + q^T (M_tt - G) q, s^T; ., ., M_ff]
        M[r, r] = mass
        M[r + 1, r + 1] = mass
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

        # f = K q + C qd - Q_v  (body part)
        wx = cx * w * w + 2.0 * w * phib_v + vHv
        wy = cy * w * w + 2.0 * w * qHv
        f[r] -= c * wx - s * wy
        f[r + 1] -= s * wx + c * wy
        f[r + 2] += 2.0 * w * qMGv
        for i in range(k):
            acc = -w * w * MGq[i]
            for j in range(k):
                acc += model.K[b, i, j] * q[fo + j] + model.C[b, i, j] * qd[fo + j]
            f[fo + i] += acc

        if tangents:
            aRx = a[r]
            aRy = a[r + 1]
            ath = a[r + 2]
            rho0 = c * aRx + s * aRy  # A^T a_R
            rho1 = -s * aRx + c * aRy
            phib_a = 0.0
            Hq_a = 0.0
            for i in range(k):
                phib_a += model.phibar[b, i] * a[fo + i]
                Hq_a += Hq[i] * a[fo + i]
            # d(M a)/dq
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
            # df/dq (body part): K - dQ_v/dq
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
            # df/dqd: C - dQ_v/dqd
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

    # Joints: position rows phi = r_parent - r_child, weld angle row.
    nj = model.jt_type.shape[0]
    HPq = work[5]
    for jt in range(nj):
        row = model.jt_row[jt]
        lx = lam[row]
        ly = lam[row + 1]
        for side in range(2):
            sigma = 1.0 if side == 0 else -1.0
            b = model.jt_body[jt, side]
            if b < 0:
                phi[row] += sigma * model.jt_u0[jt, side, 0]
                phi[row + 1] += sigma * model.jt_u0[jt, side, 1]
                continue
            r = 3 * b
            fo = model.body_f[b]
            k = model.body_nm[b]
            th = q[r + 2]
            w = qd[r + 2]
            c = np.cos(th)
            s = np.sin(th)
            ux = model.jt_u0[jt, side, 0]
            uy = model.jt_u0[jt, side, 1]
            Sv = 0.0
            HPqv = 0.0
            vHPv = 0.0
            for i in range(k):
                acc = 0.0
                accv = 0.0
                for j in range(k):
                    acc += model.jt_H[jt, side, i, j] * q[fo + j]
                    accv += model.jt_H[jt, side, i, j] * qd[fo + j]
                HPq[i] = acc
                vHPv += qd[fo + i] * accv
            for i in range(k):
                ux -= 0.5 * q[fo + i] * HPq[i]
                uy += model.jt_S[jt, side, i] * q[fo + i]
                Sv += model.jt_S[jt, side, i] * qd[fo + i]
                HPqv += HPq[i] * qd[fo + i]
            # position and Jacobian
            phi[row] += sigma * (q[r] + c * ux - s * uy)
            phi[row + 1] += sigma * (q[r + 1] + s * ux + c * uy)
            phiq[row, r] += sigma
            phiq[row + 1, r + 1] += sigma
            phiq[row, r + 2] += sigma * (-c * uy - s * ux)
            phiq[row + 1, r + 2] += sigma * (-s * uy + c * ux)
            for i in range(k):
                dx = -HPq[i]
                dy = model.jt_S[jt, side, i]
                phiq[row, fo + i] += sigma * (c * dx - s * dy)
                phiq[row + 1, fo + i] += sigma * (s * dx + c * dy)
            # acceleration-level right-hand side
            vx = -ux * w * w - 2.0 * w * Sv - vHPv
            vy = -uy * w * w - 2.0 * w * HPqv
            gamma[row] -= sigma * (c * vx - s * vy)
            gamma[row + 1] -= sigma * (s * vx + c * vy)
            # phi_q^T lambda
            l0 = c * lx + s * ly
            l1 = -s * lx + c * ly
            f[r] += sigma * lx
            f[r + 1] += sigma * ly
            f[r + 2] += sigma * (-l0 * uy + l1 * ux)
            for i in range(k):
                f[fo + i] += sigma * (-l0 * HPq[i] + l1 * model.jt_S[jt, side, i])
            if tangents:
                dfq[r + 2, r + 2] += -sigma * (l0 * ux + l1 * uy)
                for i in range(k):
                    t = sigma * (-l0 * model.jt_S[jt, side, i] - l1 * HPq[i])
                    dfq[r + 2, fo + i] += t
                    dfq[fo + i, r + 2] += t
                    for j in range(k):
                        dfq[fo + i, fo + j] += -sigma * l0 * model.jt_H[jt, side, i, j]
        if model.jt_type[jt] == WELD:
            _angle_row(model, jt, row + 2, q, lam[row + 2], phi, phiq, f)
            phi[row + 2] += model.jt_offset[jt] - model.jt_angle0[jt]

    for d in range(model.dr_joint.shape[0]):
        jt = model.dr_joint[d]
        row = model.dr_row[d]
        _angle_row(model, jt, row, q, lam[row], phi, phiq, f)
        phi[row] += model.jt_offset[jt] - drive[d, 0]
        gamma[row] += drive[d, 2]

    # Applied joint torques F: +tau on the child's cross-section, -tau on the parent's.
    input_force(model, u, -1.0, f)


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
    """Inertial position of a body point r = R + A(theta) u(q_f)."""
    r = 3 * b
    fo = body_f[b]
    k = body_nm[b]
    ux = u0[0]
    uy = u0[1]
    for i in range(k):
        hq = 0.0
        for j in range(k):
            hq += H[i, j] * q[fo + j]
        ux -= 0.5 * q[fo + i] * hq
        uy += S[i] * q[fo + i]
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
            ux = model.jt_u0[jt, side, 0]
            uy = model.jt_u0[jt, side, 1]
            Sv = 0.0
            Sa = 0.0
            HPqv = 0.0
            HPqa = 0.0
            vHPv = 0.0
            for i in range(k):
                hq = 0.0
                hv = 0.0
                ha = 0.0
                for j in range(k):
                    hq += model.jt_H[jt, side, i, j] * q[fo + j]
                    hv += model.jt_H[jt, side, i, j] * qd[fo + j]
                    ha += model.jt_H[jt, side, i, j] * a[fo + j]
                HPq[i] = hq
                HPv[i] = hv
                HPa[i] = ha
            for i in range(k):
                ux -= 0.5 * q[fo + i] * HPq[i]
                uy += model.jt_S[jt, side, i] * q[fo + i]
                Sv += model.jt_S[jt, side, i] * qd[fo + i]
                Sa += model.jt_S[jt, side, i] * a[fo + i]
                HPqv += HPq[i] * qd[fo + i]
                HPqa += HPq[i] * a[fo + i]
                vHPv += qd[fo + i] * HPv[i]
            # phi_q a = sigma (a_R + A J u a_th + A D a_f), D a_f = [-HPq.a_f, S.a_f]
            ex = -ux * ath - Sa  # -u a_th + J D a_f, J D a_f = [-S.a_f, -HPq.a_f]
            ey = -uy * ath - HPqa
            dPa[row, r + 2] += sigma * (c * ex - s * ey)
            dPa[row + 1, r + 2] += sigma * (s * ex + c * ey)
            for i in range(k):
                ex = -model.jt_S[jt, side, i] * ath - HPa[i]  # J D_i a_th + d(D a_f)/dq_i
                ey = -HPq[i] * ath
                dPa[row, fo + i] += sigma * (c * ex - s * ey)
                dPa[row + 1, fo + i] += sigma * (s * ex + c * ey)
            # gamma = -sigma A vec, vec = [-ux w^2 - 2 w S.v - v.HP v, -uy w^2 - 2 w HPq.v]
            vx = -ux * w * w - 2.0 * w * Sv - vHPv
            vy = -uy * w * w - 2.0 * w * HPqv
            dgq[row, r + 2] += -sigma * (-c * vy - s * vx)  # -sigma A J vec
            dgq[row + 1, r + 2] += -sigma * (-s * vy + c * vx)
            ex = -2.0 * ux * w - 2.0 * Sv
            ey = -2.0 * uy * w - 2.0 * HPqv
            dgv[row, r + 2] += -sigma * (c * ex - s * ey)
            dgv[row + 1, r + 2] += -sigma * (s * ex + c * ey)
            for i in range(k):
                ex = HPq[i] * w * w
                ey = -model.jt_S[jt, side, i] * w * w - 2.0 * w * HPv[i]
                dgq[row, fo + i] += -sigma * (c * ex - s * ey)
                dgq[row + 1, fo + i] += -sigma * (s * ex + c * ey)
                ex = -2.0 * w * model.jt_S[jt, side, i] - 2.0 * HPv[i]
                ey = -2.0 * w * HPq[i]
                dgv[row, fo + i] += -sigma * (c * ex - s * ey)
                dgv[row + 1, fo + i] += -sigma * (s * ex + c * ey)

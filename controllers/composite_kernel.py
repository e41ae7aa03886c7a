r"""Composite control compiled: the law of a ``predict`` call in one numba call.

The laws are those of :class:`~controllers.composite.CompositeControl` (one link, eqs. 9-20 of
Elbadawy and Mehrez) and :class:`~controllers.chain.ChainComposite` (a chain, Siciliano and Book),
whose :meth:`control` methods stay the documented reference; these kernels compute the same torques
(measured within 2e-12 relative, 1e-14 on one link; ``tests/controllers/test_composite_kernel.py``
asserts 1e-9) from the raw observation rows and precomputed arrays, 50 to 100 times faster.
Symbols: the reduced model at rest shape
(:math:`q_f = \dot q_f = 0`) :math:`M_L(\theta)\ddot z = \tau_z + h(\theta, \dot\theta)` in
:math:`z = (\theta, q_f)`, :math:`P = M_L^{-1}` with blocks :math:`P_{rr}, P_{rf}, P_{fr}, P_{ff}`
(joint rows r, modal rows f), the elastic forces :math:`\zeta = K_{ff} q_f`, :math:`\varepsilon = k^{-1/2}`
with :math:`k = \min_i K_{ii}`, the commanded joint accelerations
:math:`a = k_p(\theta_d - \theta) - k_v\dot\theta` (one link) or
:math:`\omega_c^2(\theta_d - \theta) - 2\omega_c\dot\theta` (a chain).

Per observation row, :func:`chain_composite_predict`:

1. decode: the observation times its scales; joint angles = target + error; the target is the row's
   (a new one, beyond ``np.allclose(atol=1e-6)`` of the controller's, replaces it, as
   :meth:`~controllers.chain.ChainController.predict` does);
2. ``slow_frame == "root"``: :math:`\theta_k \mathrel{+}= \phi_{k-1}'(L)^T q_{k-1}`, the same for the rates;
3. :math:`M_L, h` at :math:`q_f = 0`: the projection of the multibody model written as exact trigonometric
   series in the joint angles (:func:`~flexarm_env.model.chain_projection.rigid_series_terms`, a few hundred
   multiply-adds);
4. slow torque :math:`\bar\tau = M_{L,rr} s a - h_r` (the rigid arm's computed torque), with s = 1 or, under
   a torque margin, the largest s in [0, 1] that keeps it within the margin times the limits
   (:meth:`~controllers.chain.ChainComposite.feasible_scale`);
5. quasi-steady elastic forces :math:`\bar\zeta = P_{ff}^{-1}[P_{fr}(\bar\tau + h_r) + P_{ff} h_f]`. With
   the Schur complement, :math:`P_{ff}^{-1}P_{fr} = -M_{L,fr}M_{L,rr}^{-1}`, and
   :math:`\bar\tau + h_r = M_{L,rr} a`, so :math:`\bar\zeta = h_f - M_{L,fr}\,a`: no inverse at all (the
   modal rows of :math:`M_L\ddot z = \tau_z + h` with :math:`\ddot q_f = 0` and :math:`K q_f = \zeta`);
6. fast variables :math:`\eta_1 = K_{ff}q_f - \bar\zeta`, :math:`\eta_2 = \varepsilon K_{ff}\dot q_f`;
7. fast torque :math:`\tau_f = -K(\theta_{2..n})[\eta_1; \eta_2]`, the gain interpolated in the
   schedule (:func:`~controllers.gain_schedule.interpolated_gain`); a node missing from it stops the call,
   which returns the row and the nodes to Python: it solves them (the compiled sampled-data LQR,
   :func:`~controllers.lqr.sampled_lqr_kernel`), adds them to the schedule and calls again from that row;
8. :math:`\tau = \bar\tau + \tau_f`, saturated, divided by ``max_torque``: the action (float32).

One link (:func:`one_link_composite_predict`): the arm turns about a fixed joint, so at
:math:`q_f = 0` its model is the same at every angle (rotational symmetry) and its velocity terms
are quadratic in the joint rate: :math:`M_L` and P are constants and :math:`h = \dot\theta^2 h_1`. The
law of :class:`~controllers.composite.CompositeControl` (its slow torque by the multibody inverse
dynamics, eq. 16, and :math:`\bar\zeta` of eq. 14.b with the constrained compliance :math:`P_c`)
is then, exactly, :math:`\bar T = J a + c\,\dot\theta^2` and :math:`\bar\zeta = z_T \bar T + z_\omega\dot\theta^2`,
with J, c, :math:`z_T`, :math:`z_\omega` found once from the reference law
(:meth:`~controllers.composite.CompositeControl.compiled_constants`), and
:math:`T_f = -K[\eta_1; \eta_2]` with the constant gain. The kernel also advances the policy state as
:meth:`~controllers.one_link.OneLinkController.predict` does for a time-invariant law.
"""

from __future__ import annotations

import math

import numpy as np

from flexarm_env.jit import cached_njit
from flexarm_env.model.chain_projection import rigid_series_terms

from .gain_schedule import interpolated_gain

__all__ = ["pack_chain_law", "law_views", "chain_composite_predict", "one_link_composite_predict", "decode_chain_row",
           "chain_row_torques", "CHAIN_NOT_FINITE"]

#: :func:`chain_composite_predict`'s status when a scheduled angle is not finite (Python then runs the
#: reference law on that row, which raises).
CHAIN_NOT_FINITE = -1


def pack_chain_law(epsilon, scales, root_slopes, K_ff, index, slow_frame, nodes_per_turn, series, torque_margin=None):
    r"""Everything :func:`chain_composite_predict` reads but the state: (floats, ints), for :func:`law_views`
    (few arguments: numba checks each argument's type on every call).

    The law's floats: :math:`\varepsilon`, the observation's scales (dim), the root-frame slopes (n_joints,
    n_f: row k holds link k-1's tip slope on its modal columns), :math:`K_{ff}` (n_f, n_f), the torque margin (0:
    none; :meth:`~controllers.chain.ChainComposite.feasible_scale`); its ints: n_joints,
    n_f, dim, 1 if the slow frame is "root", the grid's nodes per turn, then the observation indices of the
    targets, the errors, the rates (n_joints each), the modal coordinates and the modal rates (n_f each).
    Then the arm's rest-shape terms, ``series`` a :class:`~flexarm_env.model.chain_projection.RigidChainSeries`:
    floats = the law's, the series'; ints = the four lengths, the law's, the series'.
    """
    i_target, i_error, i_rate, i_q, i_qd = (np.asarray(i, dtype=np.int64) for i in index)
    nj, nf = len(i_target), len(i_q)
    law_f = np.concatenate([[float(epsilon)], np.asarray(scales, dtype=float),
                            *(np.asarray(a, dtype=float).ravel() for a in (root_slopes, K_ff)),
                            [0.0 if torque_margin is None else float(torque_margin)]])
    law_i = np.concatenate([[nj, nf, len(scales), int(slow_frame == "root"), int(nodes_per_turn)],
                            i_target, i_error, i_rate, i_q, i_qd]).astype(np.int64)
    lengths = [len(law_f), len(series.floats), len(law_i), len(series.ints)]
    return (np.concatenate([law_f, series.floats]).astype(float),
            np.concatenate([lengths, law_i, series.ints]).astype(np.int64))


@cached_njit(no_cpython_wrapper=True)
def law_views(floats, ints):
    """(law floats, law ints, series floats, series ints): views of :func:`pack_chain_law`'s arrays."""
    return (floats[:ints[0]], ints[4:4 + ints[2]], floats[ints[0]:ints[0] + ints[1]],
            ints[4 + ints[2]:4 + ints[2] + ints[3]])


@cached_njit(no_cpython_wrapper=True)
def decode_chain_row(row, law_f, law_i, target, angles, rates, q_f, q_f_dot) -> bool:
    """Decode one observation row into the joint angles and rates (root-frame ones if so packed), the
    modal coordinates and rates; a new target replaces ``target``'s values (returns True)."""
    nj, nf, dim, root = law_i[0], law_i[1], law_i[2], law_i[3]
    scales = law_f[1:1 + dim]
    slopes = law_f[1 + dim:1 + dim + nj * nf]  # (nj, nf), row by row
    o = 5
    changed = False
    for j in range(nj):
        t = row[law_i[o + j]] * scales[law_i[o + j]]
        if not abs(t - target[j]) <= 1e-6 + 1e-5 * abs(target[j]):  # np.allclose(atol=1e-6)
            changed = True
    for j in range(nj):
        t = row[law_i[o + j]] * scales[law_i[o + j]]
        if changed:
            target[j] = t
        e = law_i[o + nj + j]
        angles[j] = t + row[e] * scales[e]
        r = law_i[o + 2 * nj + j]
        rates[j] = row[r] * scales[r]
    for i in range(nf):
        c = law_i[o + 3 * nj + i]
        q_f[i] = row[c] * scales[c]
        c = law_i[o + 3 * nj + nf + i]
        q_f_dot[i] = row[c] * scales[c]
    if root:
        for k in range(1, nj):
            for i in range(nf):
                angles[k] += slopes[k * nf + i] * q_f[i]
                rates[k] += slopes[k * nf + i] * q_f_dot[i]
    return changed


@cached_njit(no_cpython_wrapper=True)
def chain_row_torques(law_f, law_i, sf, si, target, omega_c, max_torque, angles, rates, q_f, q_f_dot, table, gains,
                      action, split, missing) -> int:
    """Steps 3-8 of the module docstring for one decoded row: the action (n_joints,) and ``split`` (slow and
    fast torques, (2, n_joints)); returns 0, or (nothing written) the number of schedule nodes missing (in
    ``missing``) or :data:`CHAIN_NOT_FINITE` (:func:`~controllers.gain_schedule.interpolated_gain`)."""
    nj, nf, dim = law_i[0], law_i[1], law_i[2]
    epsilon = law_f[0]
    K_ff = law_f[1 + dim + nj * nf:1 + dim + nj * nf + nf * nf]  # (nf, nf), row by row
    n = nj + nf
    K = np.empty((nj, 2 * nf))
    status = interpolated_gain(table, gains, law_i[4], angles[1:], K, missing)
    if status != 0:
        return status
    M_L = np.empty((n, n))
    h = np.empty(n)
    rigid_series_terms(sf, si, angles, rates, M_L, h)
    a = np.empty(nj)
    for j in range(nj):
        a[j] = omega_c * omega_c * (target[j] - angles[j]) - 2.0 * omega_c * rates[j]
    margin = law_f[1 + dim + nj * nf + nf * nf]
    if margin > 0.0:  # ChainComposite.feasible_scale
        s = 1.0
        for j in range(nj):
            t_a = 0.0
            for c in range(nj):
                t_a += M_L[j, c] * a[c]
            if abs(t_a) > 1e-15:
                limit = margin * max_torque[j] if t_a > 0.0 else -margin * max_torque[j]
                s = min(s, max((limit + h[j]) / t_a, 0.0))
        for j in range(nj):
            a[j] *= s
    eta = np.empty(2 * nf)
    for i in range(nf):
        zeta_bar = h[nj + i]  # h_f - M_fr a
        zeta = 0.0
        zeta_rate = 0.0
        for c in range(nj):
            zeta_bar -= M_L[nj + i, c] * a[c]
        for c in range(nf):
            zeta += K_ff[i * nf + c] * q_f[c]
            zeta_rate += K_ff[i * nf + c] * q_f_dot[c]
        eta[i] = zeta - zeta_bar
        eta[nf + i] = epsilon * zeta_rate
    for j in range(nj):
        slow = -h[j]
        for c in range(nj):
            slow += M_L[j, c] * a[c]
        fast = 0.0
        for c in range(2 * nf):
            fast -= K[j, c] * eta[c]
        tau = slow + fast
        if tau > max_torque[j]:
            tau = max_torque[j]
        elif tau < -max_torque[j]:
            tau = -max_torque[j]
        action[j] = tau / max_torque[j]
        split[0, j] = slow
        split[1, j] = fast
    return 0


@cached_njit
def chain_composite_predict(floats, ints, obs, first, target, omega_c, max_torque, table, gains, actions, split,
                            missing):
    """The actions (rows of ``actions``, float32) of the observation rows ``first``... (module docstring).

    ``floats``, ``ints``: :func:`pack_chain_law`; ``target`` (n_joints,) the controller's, updated in place by a new
    one; ``omega_c`` [rad/s] and ``max_torque`` (n_joints,) [N m] the controller's; ``table``, ``gains``: the
    :class:`~controllers.gain_schedule.GainSchedule`'s, to which the nodes solved on the way are added.
    Returns (the row reached, status, whether the target changed): status 0 when every row is done, else
    that of :func:`chain_row_torques` for that row (Python solves the missing nodes and calls again from it).
    """
    law_f, law_i, sf, si = law_views(floats, ints)
    nj, nf = law_i[0], law_i[1]
    angles = np.empty(nj)
    rates = np.empty(nj)
    q_f = np.empty(nf)
    q_f_dot = np.empty(nf)
    changed = False
    for r in range(first, obs.shape[0]):
        if decode_chain_row(obs[r], law_f, law_i, target, angles, rates, q_f, q_f_dot):
            changed = True
        status = chain_row_torques(law_f, law_i, sf, si, target, omega_c, max_torque, angles, rates, q_f, q_f_dot,
                                   table, gains, actions[r], split, missing)
        if status != 0:
            return r, status, changed
    return obs.shape[0], 0, changed


@cached_njit
def one_link_composite_predict(obs, scales, law, kp, kv, max_torque, control_dt, state, episode_start, split):
    r"""(actions (n_env, 1) float32, policy state (n_env, width)) of :class:`~controllers.composite.CompositeControl`
    on FlexArm-v0 observation rows (module docstring).

    ``law``: :math:`J, c, \varepsilon, z_T (m), z_\omega (m), K (2 m), K_{ff} (m, m)`
    (:meth:`~controllers.composite.CompositeControl.compiled_constants`); ``state``: the policy state passed
    (copied by the caller; a (0, width) array: none, every env starts an episode); ``episode_start``: (n_env,)
    or empty. ``split`` receives the last row's (slow, fast) torques [N m].
    """
    n_env, dim = obs.shape
    m = (dim - 4) // 2
    J, c, epsilon = law[0], law[1], law[2]
    z_T, z_w, K = law[3:3 + m], law[3 + m:3 + 2 * m], law[3 + 2 * m:3 + 4 * m]
    K_ff = law[3 + 4 * m:3 + 4 * m + m * m]  # (m, m), row by row
    none = state.shape[0] == 0
    out = np.zeros((n_env, state.shape[1])) if none else state
    actions = np.empty((n_env, 1), dtype=np.float32)
    for k in range(n_env):
        target = obs[k, 3 + 2 * m] * scales[3 + 2 * m]
        theta = obs[k, 0] * scales[0] + target
        rate = obs[k, 1] * scales[1]
        at_start = rate == 0 and obs[k, 2 + 2 * m] * scales[2 + 2 * m] == 0
        for i in range(2, 2 + 2 * m):
            at_start = at_start and obs[k, i] * scales[i] == 0
        if none or at_start or (episode_start.shape[0] > 0 and episode_start[k]):
            out[k, 0] = 0.0
            out[k, 1] = theta
            for j in range(2, out.shape[1]):
                out[k, j] = math.nan
        out[k, 0] += control_dt
        slow = J * (kp * (target - theta) - kv * rate) + c * rate * rate
        fast = 0.0
        for i in range(m):
            zeta = 0.0
            zeta_rate = 0.0
            for j in range(m):
                zeta += K_ff[i * m + j] * (obs[k, 2 + j] * scales[2 + j])
                zeta_rate += K_ff[i * m + j] * (obs[k, 2 + m + j] * scales[2 + m + j])
            fast -= K[i] * (zeta - (z_T[i] * slow + z_w[i] * rate * rate)) + K[m + i] * (epsilon * zeta_rate)
        torque = slow + fast
        if torque > max_torque:
            torque = max_torque
        elif torque < -max_torque:
            torque = -max_torque
        actions[k, 0] = torque / max_torque
        split[0] = slow
        split[1] = fast
    return actions, out

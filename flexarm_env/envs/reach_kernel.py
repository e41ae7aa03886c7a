"""The reach's per-step numbers, compiled: read-outs, observation, reward terms and state bounds of a chain,
and one env step in one call (the arm advanced, then the task evaluated).

What they are is written in :class:`~flexarm_env.envs.chain.ChainEnv`'s docstring; the task object
that uses them is :class:`~flexarm_env.envs.reach_task.ReachTask`, and the batched env
(:mod:`flexarm_env.envs.chain_vector`) calls :func:`evaluate_reach` on every arm.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._jit import cached_njit
from ..model.packing import unpack_model
from ..simulation.integrators.arrays import StepSettings, workspace_views
from ..simulation.layout import BAD_INPUT, OK, state_views
from ..simulation.simulator import advance_model, residual_model
from ..tasks.reach import JOINT_ANGLE_BOUND, RATE_BOUND, RATE_SCALE, TIP_BAND, TIP_BOUND

__all__ = ["ReachArrays", "evaluate_reach", "reach_advance", "readout_names", "REWARD_TERMS", "BOUND_NAMES",
           "INFO_KEYS"]

REWARD_TERMS = ("angle", "tip", "rate", "torque", "settle")
BOUND_NAMES = ("", "angle error", "joint rate", "modal coordinate", "modal rate", "tip deflection")
INFO_KEYS = ("time", "joint_angles", "joint_rates", "tip_deflections", "tip_position", "torques", "target",
             "multipliers", "constraint_residual", "settled", *(f"reward_{n}" for n in REWARD_TERMS),
             "reward_termination", "out_of_bounds", "simulation_error")


class ReachArrays(NamedTuple):
    """The constants :func:`evaluate_reach` reads (one arm of n_j joints; per-link rows padded to the most modes)."""

    theta_index: np.ndarray  # (n_j,) int: link k's theta in q
    last_origin: np.ndarray  # (2,) int: the last link's R_x, R_y in q
    modal_index: np.ndarray  # (n,) int: the modal coordinates in q, link by link
    link_first: np.ndarray  # (n_j + 1,) int: where each link's modes start in modal_index
    tip_shape: np.ndarray  # (n_j, nm) phi_k(L_k)
    tip_slope: np.ndarray  # (n_j, nm) phi_k'(L_k)
    last_tip_H: np.ndarray  # (nm, nm) H(L) of the last link (zero without stiffening)
    last_length: float  # [m]
    scales: np.ndarray  # (dim,) the state observation's
    bounds: np.ndarray  # (dim,) its bounds [observation units]
    q_bound: np.ndarray  # (n,) [m]
    qd_bound: np.ndarray  # (n,) [m/s]
    inv_torque: np.ndarray  # (n_j,) 1 / max_torque [1/(N m)]
    weights: np.ndarray  # (5,) the REWARD_TERMS' weights


@cached_njit
def _joints(q, qd, arrays, readout) -> None:
    """The read-out row: joint angles and rates (joint k's against link k-1's tip cross-section), the
    links' tip deflections, the last tip's position [m]."""
    nj = arrays.theta_index.shape[0]
    mi, first = arrays.modal_index, arrays.link_first
    for j in range(nj):
        tip = 0.0
        for k in range(first[j + 1] - first[j]):
            tip += arrays.tip_shape[j, k] * q[mi[first[j] + k]]
        readout[2 * nj + j] = tip
        th = arrays.theta_index[j]
        if j == 0:
            readout[0] = q[th]
            readout[nj] = qd[th]
            continue
        slope = 0.0
        slope_rate = 0.0
        for k in range(first[j] - first[j - 1]):
            slope += arrays.tip_slope[j - 1, k] * q[mi[first[j - 1] + k]]
            slope_rate += arrays.tip_slope[j - 1, k] * qd[mi[first[j - 1] + k]]
        prev = arrays.theta_index[j - 1]
        readout[j] = q[th] - q[prev] - slope
        readout[nj + j] = qd[th] - qd[prev] - slope_rate
    last = first[nj - 1]
    fore = 0.0
    for k in range(first[nj] - last):
        qk = q[mi[last + k]]
        for i in range(first[nj] - last):
            fore += arrays.last_tip_H[k, i] * qk * q[mi[last + i]]
    ux = arrays.last_length - 0.5 * fore
    tip = readout[3 * nj - 1]
    th = q[arrays.theta_index[nj - 1]]
    c = np.cos(th)
    s = np.sin(th)
    readout[3 * nj] = q[arrays.last_origin[0]] + c * ux - s * tip
    readout[3 * nj + 1] = q[arrays.last_origin[1]] + s * ux + c * tip


@cached_njit
def evaluate_reach(q, qd, arrays, torques, target, bands, obs, terms, readout) -> int:
    """From the arm's (q, qd): the state observation ``obs`` (observation units, clipped to its bounds), the reward-term
    rates ``terms`` [1/s] (weights applied), the ``readout`` row (:func:`readout_names`); returns the
    bound code (index in :data:`BOUND_NAMES`, 0: inside every bound). ``arrays``: a :class:`ReachArrays`
    or the plain tuple of its fields (what Python callers pass: numba dispatches a plain tuple faster)."""
    arrays = ReachArrays(*arrays)
    _joints(q, qd, arrays, readout)
    nj = arrays.theta_index.shape[0]
    mi = arrays.modal_index
    n = mi.shape[0]
    sc = arrays.scales
    code = 0
    angle_cost = 0.0
    rate_cost = 0.0
    tip_cost = 0.0
    torque_cost = 0.0
    settled = True
    for j in range(nj):
        e = readout[j] - target[j]
        rate = readout[nj + j]
        tip = readout[2 * nj + j]
        obs[j] = e / sc[j]
        obs[nj + j] = rate / sc[nj + j]
        obs[2 * nj + 2 * n + j] = tip / sc[2 * nj + 2 * n + j]
        obs[3 * nj + 2 * n + j] = target[j] / sc[3 * nj + 2 * n + j]
        angle_cost += abs(e) / bands[j]
        rate_cost += (rate / RATE_SCALE) ** 2
        tip_cost += abs(tip)
        u = torques[j] * arrays.inv_torque[j]
        torque_cost += u * u
        if abs(e) > bands[j] or abs(tip) > TIP_BAND:
            settled = False
        if code == 0 and abs(e) > JOINT_ANGLE_BOUND:
            code = 1
    for j in range(nj):
        if code == 0 and abs(readout[nj + j]) > RATE_BOUND:
            code = 2
    for k in range(n):
        x = q[mi[k]]
        obs[2 * nj + k] = x / sc[2 * nj + k]
        obs[2 * nj + n + k] = qd[mi[k]] / sc[2 * nj + n + k]
        if code == 0 and abs(x) > arrays.q_bound[k]:
            code = 3
    for k in range(n):
        if code == 0 and abs(qd[mi[k]]) > arrays.qd_bound[k]:
            code = 4
    for j in range(nj):
        if code == 0 and abs(readout[2 * nj + j]) > TIP_BOUND:
            code = 5
    bounds = arrays.bounds
    for k in range(obs.shape[0]):
        if obs[k] > bounds[k]:
            obs[k] = bounds[k]
        elif obs[k] < -bounds[k]:
            obs[k] = -bounds[k]
    w = arrays.weights
    terms[0] = w[0] * angle_cost
    terms[1] = w[1] * tip_cost / TIP_BAND
    terms[2] = w[2] * rate_cost
    terms[3] = w[3] * torque_cost
    terms[4] = 0.0 if settled else w[4]
    readout[3 * nj + 2] = 1.0 if settled else 0.0
    rate = 0.0
    for k in range(terms.shape[0]):
        rate += terms[k]
    readout[3 * nj + 3] = rate
    return code


@cached_njit
def reach_advance(fb, ib, settings, n_steps, u, restart, drives, x, wf, piv, info, arrays, target, bands, obs, terms,
                  readout):
    """One env step in one call (for :meth:`MBDSimulator.step_with`): advance the arm as
    :func:`~flexarm_env.simulation.simulator.advance_core` does, then, if that succeeded, evaluate the task
    (:func:`evaluate_reach`, ``u`` the torques) and the constraint residual. Returns (status, steps done,
    bound code, residual)."""
    for k in range(u.shape[0]):
        if not np.isfinite(u[k]):
            return BAD_INPUT, 0, 0, 0.0
    model = unpack_model(fb, ib)
    ws = workspace_views(wf, piv, model.n, model.m, model.phibar.shape[1])
    status, done = advance_model(model, ws, StepSettings(*settings), n_steps, u.reshape((1, u.shape[0])), restart,
                                 drives, x, info, None, 0, False)
    if status != OK:
        return status, done, 0, 0.0
    state = state_views(x, model.n, model.m)
    code = evaluate_reach(state.q, state.qd, arrays, u, target, bands, obs, terms, readout)
    return status, done, code, residual_model(model, x, drives[n_steps])


def readout_names(joints, links) -> tuple[str, ...]:
    """The read-out row :func:`evaluate_reach` writes: joint angles, joint rates, tip deflections, tip x, y,
    settled (1: every joint in its band and every tip within TIP_BAND, else 0) and the cost rate (the sum of
    the reward terms [1/s], the reward being -control_dt times it)."""
    return (tuple(f"{j}_angle" for j in joints) + tuple(f"{j}_rate" for j in joints)
            + tuple(f"{link}_tip_deflection" for link in links) + ("tip_x", "tip_y", "settled", "cost_rate"))

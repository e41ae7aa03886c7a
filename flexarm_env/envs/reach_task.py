"""The reach task on a flexible chain (FlexArm2-v0, FlexArm3-v0), as dm_control's ``Task``: bring every joint
to its target angle and hold the arm there.

:class:`ReachTask` is built from a :class:`~flexarm_env.envs.chain_config.ChainConfig` and the
assembled arm, for any number of joints. It says how an episode starts
(:meth:`ReachTask.episode_settings`), computes from the arm's state (compiled,
:func:`evaluate_reach`) the read-outs, the observation, the reward terms and the state bounds
(:meth:`ReachTask.evaluate`), what the terminal step pays and what ``info`` holds. The tables
are in :class:`~flexarm_env.envs.chain.ChainEnv`'s docstring.
"""

from __future__ import annotations

import collections.abc
from typing import NamedTuple

import numpy as np

from .._jit import cached_njit
from ..model.packing import unpack_model
from ..simulation.integrators.arrays import StepSettings, workspace_views
from ..simulation.layout import BAD_INPUT, OK, state_views
from ..simulation.simulator import advance_model, residual_model
from ..tasks.observation import ObservationSpec2, check_bounds
from ..tasks.reach import (
    ANGLE_BAND_FRACTION,
    ANGLE_SCALE,
    JOINT_ANGLE_BOUND,
    MIN_ANGLE_BAND,
    MODAL_RATE_FACTOR,
    RATE_BOUND,
    RATE_SCALE,
    TIP_BAND,
    TIP_BOUND,
    TIP_SCALE,
)
from .chain_config import RESET_OPTIONS, ChainConfig, check_joint_steps, joint_angles
from .sensors import (
    ACCEL_BOUND,
    ACCEL_NOISE,
    ACCEL_SCALE,
    ENCODER_ANGLE_NOISE,
    ENCODER_RATE_NOISE,
    GAUGE_HALF_THICKNESS,
    STRAIN_NOISE,
    STRAIN_SCALE,
)

__all__ = ["ReachTask", "ObservationSpec2", "ReachArrays", "evaluate_reach", "readout_names", "REWARD_TERMS",
           "BOUND_NAMES", "INFO_KEYS"]

REWARD_TERMS = ("angle", "tip", "rate", "torque", "settle")
BOUND_NAMES = ("", "angle error", "joint rate", "modal coordinate", "modal rate", "tip deflection")
# The scales, bounds and bands of the reach (RATE_SCALE, RATE_BOUND, TIP_BOUND, MODAL_RATE_FACTOR, ...) are
# defined in flexarm_env.tasks.reach; the observation's layout (ObservationSpec2) in flexarm_env.tasks.observation.
# The sensor channels and the read-out row are named per arm (ReachTask.sensor_spec.names, ReachTask.readout_names).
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


class ReachTask:
    """Reach the target joint angles and stop there, every link at rest (see :class:`~flexarm_env.envs.chain.ChainEnv`).

    Parameters
    ----------
    config : the env's configuration.
    system : the assembled arm (:func:`~flexarm_env.model.chain.chain_arm` of ``config.params``).
    """

    def __init__(self, config: ChainConfig, system):
        self.config = config
        self.system = system
        p = config.params
        self.joints, self.links = p.joints, p.links
        self.n_joints = p.n_links
        c = system.coordinate_index
        self.i_theta = tuple(c(f"{link}.theta") for link in self.links)
        self.i_origin = tuple((c(f"{link}.R_x"), c(f"{link}.R_y")) for link in self.links)
        self.modal = [system.modal_slice(link) for link in self.links]
        self.modal_index = np.r_[tuple(np.arange(s.start, s.stop) for s in self.modal)]
        self.lengths = p.lengths
        points = [system.point_data(link, L) for link, L in zip(self.links, self.lengths, strict=True)]
        self.tip_shape = [pd.S.copy() for pd in points]
        self.tip_H = [pd.H.copy() if pd.H.size else np.zeros((len(pd.S),) * 2) for pd in points]
        beams = [system.beams[link] for link in self.links]
        self.root_strain = [GAUGE_HALF_THICKNESS * b.modes.shape(0.0, 2)[:, 0] for b in beams]
        K = system.stiffness_matrix()
        omega = np.concatenate([b.modes.natural_frequencies for b in beams])
        # a mode's scale: the amplitude storing the strain energy of 1 cm of its link's first mode
        ratio = np.concatenate([np.sqrt(K[s.start, s.start] / np.diag(K)[s]) for s in self.modal])
        self.q_bound = TIP_BOUND * ratio
        # a mode's rate bound: ten times that of a harmonic swing at its bound (the rates take the
        # joints' accelerations too: a slew at the torque limits reaches the harmonic bound)
        self.qd_bound = MODAL_RATE_FACTOR * omega * self.q_bound
        self.n_modes = len(ratio)
        self.state_spec = self._state_spec(system, ratio, omega, f"{p!r}")
        self.sensor_spec, self.sensor_noise = self._sensor_spec(config.sensor_noise)
        self.observation_spec = self.state_spec if config.observation == "state" else self.sensor_spec
        w = config.weights
        self._w = np.array([w["angle_weight"], w["tip_weight"], w["rate_weight"], w["torque_weight"],
                            w["settle_weight"]])
        self._inv_torque = 1.0 / np.asarray(config.max_torque)
        self.readout_names = readout_names(self.joints, self.links)
        self.arrays = self._arrays(points)
        self._arrays_tuple = tuple(self.arrays)  # what evaluate_reach is called with (dispatched faster)

    def _state_spec(self, system, ratio, omega, inputs: str) -> ObservationSpec2:
        nj = self.n_joints
        modal = tuple(name for name in system.coordinate_names if ".q" in name)
        names = (tuple(f"{j}_error" for j in self.joints) + tuple(f"{j}_rate" for j in self.joints) + modal
                 + tuple(f"{name}_rate" for name in modal) + tuple(f"{link}_tip_deflection" for link in self.links)
                 + tuple(f"{j}_target" for j in self.joints))
        scales = np.concatenate([[ANGLE_SCALE] * nj, [RATE_SCALE] * nj, TIP_SCALE * ratio, omega * TIP_SCALE * ratio,
                                 [TIP_SCALE] * nj, [ANGLE_SCALE] * nj])
        bounds = np.concatenate([[JOINT_ANGLE_BOUND] * nj, [RATE_BOUND] * nj, self.q_bound, self.qd_bound,
                                 [TIP_BOUND] * nj, [JOINT_ANGLE_BOUND] * nj]) / scales
        check_bounds(bounds, names, inputs)
        return ObservationSpec2(names, scales, bounds)

    def _sensor_spec(self, sensor_noise: float) -> tuple[ObservationSpec2, np.ndarray]:
        nj = self.n_joints
        names = (tuple(f"{j}_error" for j in self.joints) + tuple(f"{j}_rate" for j in self.joints)
                 + tuple(f"{link}_root_strain" for link in self.links)
                 + tuple(f"{link}_tip_accel" for link in self.links)
                 + tuple(f"{j}_target" for j in self.joints))
        strain_bounds = [float(np.abs(s) @ self.q_bound[sl]) for s, sl in
                         zip(self.root_strain, self._link_slices(), strict=True)]
        bounds_si = np.array([JOINT_ANGLE_BOUND] * nj + [RATE_BOUND] * nj + strain_bounds + [ACCEL_BOUND] * nj
                             + [JOINT_ANGLE_BOUND] * nj)
        scales = np.array([ANGLE_SCALE] * nj + [RATE_SCALE] * nj + [STRAIN_SCALE] * nj + [ACCEL_SCALE] * nj
                          + [ANGLE_SCALE] * nj)
        noise = sensor_noise * np.array([ENCODER_ANGLE_NOISE] * nj + [ENCODER_RATE_NOISE] * nj + [STRAIN_NOISE] * nj
                                        + [ACCEL_NOISE] * nj + [0.0] * nj)
        return ObservationSpec2(names, scales, bounds_si / scales), noise

    def _arrays(self, points) -> ReachArrays:
        nj = self.n_joints
        nm = max(len(s) for s in self.tip_shape)
        shapes, slopes = np.zeros((nj, nm)), np.zeros((nj, nm))
        for k, pd in enumerate(points):
            shapes[k, :len(pd.S)] = pd.S
            slopes[k, :len(pd.psi)] = pd.psi  # joint k+1's stator turns with link k's tip slope
        H = np.zeros((nm, nm))
        last = self.tip_H[-1]
        H[:last.shape[0], :last.shape[1]] = last
        first = np.concatenate([[0], np.cumsum([s.stop - s.start for s in self.modal])]).astype(np.int64)
        return ReachArrays(
            np.array(self.i_theta, dtype=np.int64), np.array(self.i_origin[-1], dtype=np.int64),
            self.modal_index.astype(np.int64), first, shapes, slopes, H, float(self.lengths[-1]),
            self.state_spec.scales, self.state_spec.bounds, self.q_bound, self.qd_bound, self._inv_torque,
            self._w.copy())

    def _link_slices(self):
        first = np.concatenate([[0], np.cumsum([s.stop - s.start for s in self.modal])])
        return [slice(int(a), int(b)) for a, b in zip(first[:-1], first[1:], strict=True)]

    # -- episode start ----------------------------------------------------------------
    def episode_options(self, options) -> dict:
        """Checked reset options (before anything changes): ``target``, ``initial``; draws nothing.

        As on FlexArm-v0, a joint step over 2 pi is refused: from the pinned initial angles
        (or the configured ones, or any of ``initial_range``) to the pinned target (or the
        configured one, or any of ``target_range``), so that no draw can make it.
        """
        if options is None:
            return {}
        if not isinstance(options, collections.abc.Mapping):
            raise ValueError(f"options must be a dict, got {options!r}")
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown, key=str)}; use {RESET_OPTIONS}")
        out = {k: joint_angles(f"options[{k!r}]", v, self.joints) for k, v in options.items()}
        if out:
            c = self.config
            ends = {}
            for key, drawn in (("target", c.target_range), ("initial", c.initial_range)):
                if key in out:
                    ends[key] = (tuple((a, a) for a in out[key]), f"options[{key!r}]")
                elif drawn is not None:
                    ends[key] = (drawn, f"{key}_range")
                else:
                    ends[key] = (tuple((a, a) for a in getattr(c, key)), key)
            (target, target_name), (initial, initial_name) = ends["target"], ends["initial"]
            check_joint_steps(target, initial, self.joints, target_name, initial_name)
        return out

    def episode_settings(self, options: dict, rng) -> tuple[np.ndarray, np.ndarray]:
        """(target, initial) joint angles [rad]: drawn (initial first, then target) where the config
        says so, then replaced by what ``options`` names."""
        c = self.config
        initial = np.array(c.initial)
        target = np.array(c.target)
        if c.initial_range is not None:
            initial = np.array([rng.uniform(lo, hi) for lo, hi in c.initial_range])
        if c.target_range is not None:
            target = np.array([rng.uniform(lo, hi) for lo, hi in c.target_range])
        if "initial" in options:
            initial = np.array(options["initial"])
        if "target" in options:
            target = np.array(options["target"])
        check_joint_steps(tuple((t, t) for t in target.tolist()), tuple((a, a) for a in initial.tolist()),
                          self.joints)
        return target, initial

    def initial_state(self, initial) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of the arm at rest, undeformed, at joint angles ``initial``."""
        q = np.zeros(self.system.n_coordinates)
        alpha = 0.0
        origin = np.zeros(2)
        for k, angle in enumerate(initial):
            if k:
                origin = origin + self.lengths[k - 1] * np.array([np.cos(alpha), np.sin(alpha)])
                q[self.i_origin[k][0]], q[self.i_origin[k][1]] = origin
            alpha = alpha + angle if k else angle
            q[self.i_theta[k]] = alpha
        return q, np.zeros_like(q)

    @staticmethod
    def angle_bands(target, initial) -> np.ndarray:
        """Settling bands of the joints [rad]: 2 % of each commanded step, at least 1e-3 rad."""
        return np.maximum(ANGLE_BAND_FRACTION * np.abs(np.asarray(target) - initial), MIN_ANGLE_BAND)

    # -- observation, reward, bounds (compiled: evaluate_reach), sensors ---------------
    def evaluate(self, q, qd, torques, target, bands, obs, terms, readout) -> int:
        """Fill ``obs``, ``terms`` and ``readout`` (see :func:`evaluate_reach`); returns the bound code."""
        return evaluate_reach(q, qd, self._arrays_tuple, torques, target, bands, obs, terms, readout)

    def advance(self, simulator, torques, n_steps, target, bands, obs, terms, readout) -> tuple[int, float]:
        """Step ``simulator`` ``n_steps`` with ``torques`` held and evaluate as :meth:`evaluate` does, in one
        compiled call (:func:`reach_advance`); returns (bound code, constraint residual). Errors as
        :meth:`MBDSimulator.step` (then nothing is evaluated)."""
        return simulator.step_with(reach_advance, torques, n_steps, self._arrays_tuple, target, bands, obs, terms,
                                   readout)

    def _tip_acceleration(self, k, q, qd, qdd) -> float:
        """Link k's tip acceleration across the link, in its frame [m/s^2] (exact for the model's kinematics)."""
        th = self.i_theta[k]
        m = self.modal[k]
        S, H = self.tip_shape[k], self.tip_H[k]
        qk, vk, ak = q[m], qd[m], qdd[m]
        theta, w, a = q[th], qd[th], qdd[th]
        ux = self.lengths[k] - 0.5 * qk @ H @ qk
        uy = S @ qk
        ux_rate = -(qk @ H @ vk)
        if k == 0:
            across = 0.0  # link 1's frame is pinned at the origin
        else:
            ax, ay = qdd[self.i_origin[k][0]], qdd[self.i_origin[k][1]]
            across = -np.sin(theta) * ax + np.cos(theta) * ay
        return float(across + a * ux + S @ ak - w * w * uy + 2.0 * w * ux_rate)

    def sensors(self, readout, q, qd, qdd, target, noise: np.ndarray) -> np.ndarray:
        """The sensor channels (``sensor_spec.names``) in observation units, noisy, clipped to their bounds;
        ``readout`` the row of :func:`evaluate_reach`, ``noise`` 5 n_joints standard normal draws (or zeros)."""
        nj = self.n_joints
        strains = [self.root_strain[k] @ q[m] for k, m in enumerate(self.modal)]
        accelerations = [self._tip_acceleration(k, q, qd, qdd) for k in range(nj)]
        si = np.concatenate([readout[0:nj] - target, readout[nj:2 * nj], strains, accelerations, target])
        si += self.sensor_noise * noise
        b = self.sensor_spec.bounds
        return np.clip(si / self.sensor_spec.scales, -b, b)

    def cost_rate_at_bounds(self, bands) -> float:
        """The reward-term rate [1/s] at the state bounds, every term at its worst."""
        w = self._w
        nj = self.n_joints
        return float(w[0] * np.sum(JOINT_ANGLE_BOUND / bands) + w[1] * nj * TIP_BOUND / TIP_BAND
                     + w[2] * nj * (RATE_BOUND / RATE_SCALE) ** 2 + w[3] * float(nj) + w[4])

    def termination_penalty(self, steps: int, bands) -> float:
        """-(time left) x (the cost rate at the state bounds): ending early never pays."""
        left = max(self.config.horizon_steps - steps, 0) * self.config.control_dt
        return -left * self.cost_rate_at_bounds(bands)


def readout_names(joints, links) -> tuple[str, ...]:
    """The read-out row :func:`evaluate_reach` writes: joint angles, joint rates, tip deflections, tip x, y,
    settled (1: every joint in its band and every tip within TIP_BAND, else 0) and the cost rate (the sum of
    the reward terms [1/s], the reward being -control_dt times it)."""
    return (tuple(f"{j}_angle" for j in joints) + tuple(f"{j}_rate" for j in joints)
            + tuple(f"{link}_tip_deflection" for link in links) + ("tip_x", "tip_y", "settled", "cost_rate"))

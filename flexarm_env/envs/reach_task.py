"""The task of FlexArm2-v0, as dm_control's ``Task``: bring the two-link arm to a target configuration and hold it.

:class:`ReachTask` is built from a :class:`~flexarm_env.envs.two_link_config.FlexArm2Config`
and the assembled arm. It says how an episode starts (:meth:`ReachTask.episode_settings`),
computes from the arm's state (compiled, :func:`evaluate_reach`) the read-outs,
the observation, the reward terms and the state bounds (:meth:`ReachTask.evaluate`), what
the terminal step pays and what ``info`` holds. The tables are in
:class:`~flexarm_env.envs.two_link.FlexArm2Env`'s docstring.
"""

from __future__ import annotations

import collections.abc
from typing import NamedTuple

import numpy as np

from .._jit import cached_njit
from ..model.two_link import LINKS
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
from .two_link_config import RESET_OPTIONS, FlexArm2Config, check_joint_steps, joint_pair

__all__ = ["ReachTask", "ObservationSpec2", "ReachArrays", "evaluate_reach", "REWARD_TERMS", "BOUND_NAMES",
           "INFO_KEYS", "SENSOR_NAMES", "READOUT"]

REWARD_TERMS = ("angle", "tip", "rate", "torque", "settle")
BOUND_NAMES = ("", "angle error", "joint rate", "modal coordinate", "modal rate", "tip deflection")
# The scales, bounds and bands of the reach (RATE_SCALE, RATE_BOUND, TIP_BOUND, MODAL_RATE_FACTOR, ...) are
# defined in flexarm_env.tasks.reach; the observation's layout (ObservationSpec2) in flexarm_env.tasks.observation.
SENSOR_NAMES = ("shoulder_error", "elbow_error", "shoulder_rate", "elbow_rate", "link1_root_strain",
                "link2_root_strain", "link1_tip_accel", "link2_tip_accel", "shoulder_target", "elbow_target")
#: The entries of the read-out row :func:`evaluate_reach` writes.
READOUT = ("shoulder_angle", "elbow_angle", "shoulder_rate", "elbow_rate", "link1_tip_deflection",
           "link2_tip_deflection", "tip_x", "tip_y")
INFO_KEYS = ("time", "joint_angles", "joint_rates", "tip_deflections", "tip_position", "torques", "target",
             "multipliers", "constraint_residual", "settled", *(f"reward_{n}" for n in REWARD_TERMS),
             "reward_termination", "out_of_bounds", "simulation_error")


class ReachArrays(NamedTuple):
    """The constants :func:`evaluate_reach` reads (one arm)."""

    index: np.ndarray  # (4,) int: link1.theta, link2.theta, link2.R_x, link2.R_y in q
    modal_index: np.ndarray  # (n,) int: the modal coordinates in q, link 1's then link 2's
    n1: int  # link 1's modes
    tip_shape1: np.ndarray  # (n1,) phi_1(L_1)
    tip_shape2: np.ndarray  # (n2,)
    tip_H2: np.ndarray  # (n2, n2) H_2(L_2) (zero without stiffening)
    elbow_slope: np.ndarray  # (n1,) phi_1'(L_1)
    length2: float  # [m]
    scales: np.ndarray  # (dim,) the state observation's
    bounds: np.ndarray  # (dim,) its bounds [observation units]
    q_bound: np.ndarray  # (n,) [m]
    qd_bound: np.ndarray  # (n,) [m/s]
    inv_torque: np.ndarray  # (2,) 1 / max_torque [1/(N m)]
    weights: np.ndarray  # (5,) the REWARD_TERMS' weights


@cached_njit
def evaluate_reach(q, qd, arrays, torques, target, bands, obs, terms, readout) -> int:
    """From the arm's (q, qd): the state observation ``obs`` (observation units, clipped to its bounds), the reward-term
    rates ``terms`` [1/s] (weights applied), the ``readout`` row (:data:`READOUT`); returns the
    bound code (index in :data:`BOUND_NAMES`, 0: inside every bound)."""
    i1, i2, rx, ry = arrays.index[0], arrays.index[1], arrays.index[2], arrays.index[3]
    n1 = arrays.n1
    mi = arrays.modal_index
    n = mi.shape[0]
    slope = 0.0
    slope_rate = 0.0
    tip1 = 0.0
    for k in range(n1):
        slope += arrays.elbow_slope[k] * q[mi[k]]
        slope_rate += arrays.elbow_slope[k] * qd[mi[k]]
        tip1 += arrays.tip_shape1[k] * q[mi[k]]
    tip2 = 0.0
    fore = 0.0
    for k in range(n - n1):
        qk = q[mi[n1 + k]]
        tip2 += arrays.tip_shape2[k] * qk
        for j in range(n - n1):
            fore += arrays.tip_H2[k, j] * qk * q[mi[n1 + j]]
    angles = (q[i1], q[i2] - q[i1] - slope)
    rates = (qd[i1], qd[i2] - qd[i1] - slope_rate)
    ux = arrays.length2 - 0.5 * fore
    c = np.cos(q[i2])
    s = np.sin(q[i2])
    readout[0] = angles[0]
    readout[1] = angles[1]
    readout[2] = rates[0]
    readout[3] = rates[1]
    readout[4] = tip1
    readout[5] = tip2
    readout[6] = q[rx] + c * ux - s * tip2
    readout[7] = q[ry] + s * ux + c * tip2
    sc = arrays.scales
    code = 0
    angle_cost = 0.0
    rate_cost = 0.0
    settled = True
    for j in range(2):
        e = angles[j] - target[j]
        obs[j] = e / sc[j]
        obs[2 + j] = rates[j] / sc[2 + j]
        obs[4 + 2 * n + j] = readout[4 + j] / sc[4 + 2 * n + j]
        obs[6 + 2 * n + j] = target[j] / sc[6 + 2 * n + j]
        angle_cost += abs(e) / bands[j]
        rate_cost += (rates[j] / RATE_SCALE) ** 2
        if abs(e) > bands[j] or abs(readout[4 + j]) > TIP_BAND:
            settled = False
        if code == 0 and abs(e) > JOINT_ANGLE_BOUND:
            code = 1
    for j in range(2):
        if code == 0 and abs(rates[j]) > RATE_BOUND:
            code = 2
    for k in range(n):
        x = q[mi[k]]
        v = qd[mi[k]]
        obs[4 + k] = x / sc[4 + k]
        obs[4 + n + k] = v / sc[4 + n + k]
        if code == 0 and abs(x) > arrays.q_bound[k]:
            code = 3
    for k in range(n):
        if code == 0 and abs(qd[mi[k]]) > arrays.qd_bound[k]:
            code = 4
    if code == 0 and (abs(tip1) > TIP_BOUND or abs(tip2) > TIP_BOUND):
        code = 5
    bounds = arrays.bounds
    for k in range(obs.shape[0]):
        if obs[k] > bounds[k]:
            obs[k] = bounds[k]
        elif obs[k] < -bounds[k]:
            obs[k] = -bounds[k]
    u0 = torques[0] * arrays.inv_torque[0]
    u1 = torques[1] * arrays.inv_torque[1]
    w = arrays.weights
    terms[0] = w[0] * angle_cost
    terms[1] = w[1] * (abs(tip1) + abs(tip2)) / TIP_BAND
    terms[2] = w[2] * rate_cost
    terms[3] = w[3] * (u0 * u0 + u1 * u1)
    terms[4] = 0.0 if settled else w[4]
    return code


class ReachTask:
    """Reach the target joint angles and stop there, both links at rest (see FlexArm2Env).

    Parameters
    ----------
    config : the env's configuration.
    system : the assembled arm (:func:`~flexarm_env.model.two_link.two_link_arm` of ``config.params``).
    """

    def __init__(self, config: FlexArm2Config, system):
        self.config = config
        self.system = system
        p = config.params
        c = system.coordinate_index
        self.i_theta = (c("link1.theta"), c("link2.theta"))
        self.i_R2 = (c("link2.R_x"), c("link2.R_y"))
        self.modal = [system.modal_slice(link) for link in LINKS]
        self.modal_index = np.r_[tuple(np.arange(s.start, s.stop) for s in self.modal)]
        lengths = (p.link1_length, p.link2_length)
        points = [system.point_data(link, L) for link, L in zip(LINKS, lengths, strict=True)]
        self.tip_shape = [pd.S.copy() for pd in points]
        self.tip_H = [pd.H.copy() for pd in points]
        self.elbow_slope = points[0].psi.copy()  # the stator turns with link 1's tip slope
        self.lengths = lengths
        beams = [system.beams[link] for link in LINKS]
        self.root_strain = [GAUGE_HALF_THICKNESS * b.modes.shape(0.0, 2)[:, 0] for b in beams]
        K = [system.stiffness_matrix()[np.ix_(np.arange(s.start, s.stop), np.arange(s.start, s.stop))]
             for s in self.modal]
        omega = np.concatenate([b.modes.natural_frequencies for b in beams])
        # a mode's scale: the amplitude storing the strain energy of 1 cm of its link's first mode
        ratio = np.concatenate([np.sqrt(k[0, 0] / np.diag(k)) for k in K])
        self.q_bound = TIP_BOUND * ratio
        # a mode's rate bound: ten times that of a harmonic swing at its bound (the rates take the
        # joints' accelerations too: a slew at the torque limits reaches the harmonic bound)
        self.qd_bound = MODAL_RATE_FACTOR * omega * self.q_bound
        n = len(ratio)
        names = (("shoulder_error", "elbow_error", "shoulder_rate", "elbow_rate")
                 + tuple(f"{sys_name}" for sys_name in system.coordinate_names if ".q" in sys_name)
                 + tuple(f"{sys_name}_rate" for sys_name in system.coordinate_names if ".q" in sys_name)
                 + ("link1_tip_deflection", "link2_tip_deflection", "shoulder_target", "elbow_target"))
        scales = np.concatenate([[ANGLE_SCALE] * 2, [RATE_SCALE] * 2, TIP_SCALE * ratio, omega * TIP_SCALE * ratio,
                                 [TIP_SCALE] * 2, [ANGLE_SCALE] * 2])
        bounds = np.concatenate([[JOINT_ANGLE_BOUND] * 2, [RATE_BOUND] * 2, self.q_bound, self.qd_bound,
                                 [TIP_BOUND] * 2, [JOINT_ANGLE_BOUND] * 2]) / scales
        check_bounds(bounds, names, f"{p!r}")
        self.state_spec = ObservationSpec2(names, scales, bounds)
        self.n_modes = n
        sensor_bounds_si = np.array([JOINT_ANGLE_BOUND, JOINT_ANGLE_BOUND, RATE_BOUND, RATE_BOUND,
                                     *(float(np.abs(s) @ self.q_bound[sl]) for s, sl in
                                       zip(self.root_strain, self._link_slices(), strict=True)),
                                     ACCEL_BOUND, ACCEL_BOUND, JOINT_ANGLE_BOUND, JOINT_ANGLE_BOUND])
        sensor_scales = np.array([ANGLE_SCALE, ANGLE_SCALE, RATE_SCALE, RATE_SCALE, STRAIN_SCALE, STRAIN_SCALE,
                                  ACCEL_SCALE, ACCEL_SCALE, ANGLE_SCALE, ANGLE_SCALE])
        self.sensor_spec = ObservationSpec2(SENSOR_NAMES, sensor_scales, sensor_bounds_si / sensor_scales)
        self.sensor_noise = config.sensor_noise * np.array(
            [ENCODER_ANGLE_NOISE, ENCODER_ANGLE_NOISE, ENCODER_RATE_NOISE, ENCODER_RATE_NOISE, STRAIN_NOISE,
             STRAIN_NOISE, ACCEL_NOISE, ACCEL_NOISE, 0.0, 0.0])
        self.observation_spec = self.state_spec if config.observation == "state" else self.sensor_spec
        w = config.weights
        self._w = np.array([w["angle_weight"], w["tip_weight"], w["rate_weight"], w["torque_weight"],
                            w["settle_weight"]])
        self._inv_torque = 1.0 / np.asarray(config.max_torque)
        H2 = self.tip_H[1] if self.tip_H[1].size else np.zeros((len(self.tip_shape[1]),) * 2)
        self.arrays = ReachArrays(
            np.array([*self.i_theta, *self.i_R2], dtype=np.int64), self.modal_index.astype(np.int64),
            int(self.modal[0].stop - self.modal[0].start), self.tip_shape[0], self.tip_shape[1],
            np.ascontiguousarray(H2), self.elbow_slope, float(p.link2_length), self.state_spec.scales,
            self.state_spec.bounds,
            self.q_bound, self.qd_bound, self._inv_torque, self._w.copy())

    def _link_slices(self):
        n1 = self.modal[0].stop - self.modal[0].start
        return slice(0, n1), slice(n1, self.n_modes)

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
        out = {k: joint_pair(f"options[{k!r}]", v) for k, v in options.items()}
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
            check_joint_steps(target, initial, target_name, initial_name)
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
        check_joint_steps(tuple((t, t) for t in target.tolist()), tuple((a, a) for a in initial.tolist()))
        return target, initial

    def initial_state(self, initial) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) of the arm at rest, undeformed, at joint angles ``initial``."""
        q = np.zeros(self.system.n_coordinates)
        th1, th2 = initial
        q[self.i_theta[0]] = th1
        q[self.i_theta[1]] = th1 + th2
        q[self.i_R2[0]] = self.lengths[0] * np.cos(th1)
        q[self.i_R2[1]] = self.lengths[0] * np.sin(th1)
        return q, np.zeros_like(q)

    @staticmethod
    def angle_bands(target, initial) -> np.ndarray:
        """Settling bands of the joints [rad]: 2 % of each commanded step, at least 1e-3 rad."""
        return np.maximum(ANGLE_BAND_FRACTION * np.abs(np.asarray(target) - initial), MIN_ANGLE_BAND)

    # -- observation, reward, bounds (compiled: evaluate_reach), sensors ---------------
    def evaluate(self, q, qd, torques, target, bands, obs, terms, readout) -> int:
        """Fill ``obs``, ``terms`` and ``readout`` (see :func:`evaluate_reach`); returns the bound code."""
        return evaluate_reach(q, qd, self.arrays, torques, target, bands, obs, terms, readout)

    def _tip_acceleration(self, k, q, qd, qdd) -> float:
        """Link k's tip acceleration across the link, in its frame [m/s^2] (exact for the model's kinematics)."""
        th = self.system.coordinate_index(f"{LINKS[k]}.theta")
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
            ax, ay = qdd[self.i_R2[0]], qdd[self.i_R2[1]]
            across = -np.sin(theta) * ax + np.cos(theta) * ay
        return float(across + a * ux + S @ ak - w * w * uy + 2.0 * w * ux_rate)

    def sensors(self, readout, q, qd, qdd, target, noise: np.ndarray) -> np.ndarray:
        """The sensor channels (SENSOR_NAMES) in observation units, noisy, clipped to their bounds;
        ``readout`` the row of :func:`evaluate_reach`, ``noise`` 10 standard normal draws (or zeros)."""
        m1, m2 = self.modal
        strains = (self.root_strain[0] @ q[m1], self.root_strain[1] @ q[m2])
        accelerations = [self._tip_acceleration(k, q, qd, qdd) for k in range(2)]
        si = np.concatenate([readout[0:2] - target, readout[2:4], strains, accelerations, target])
        si += self.sensor_noise * noise
        b = self.sensor_spec.bounds
        return np.clip(si / self.sensor_spec.scales, -b, b)

    def cost_rate_at_bounds(self, bands) -> float:
        """The reward-term rate [1/s] at the state bounds, every term at its worst."""
        w = self._w
        return float(w[0] * np.sum(JOINT_ANGLE_BOUND / bands) + w[1] * 2 * TIP_BOUND / TIP_BAND
                     + w[2] * 2 * (RATE_BOUND / RATE_SCALE) ** 2 + w[3] * 2.0 + w[4])

    def termination_penalty(self, steps: int, bands) -> float:
        """-(time left) x (the cost rate at the state bounds): ending early never pays."""
        left = max(self.config.horizon_steps - steps, 0) * self.config.control_dt
        return -left * self.cost_rate_at_bounds(bands)

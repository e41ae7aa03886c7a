"""Fixed-step simulation of an assembled multibody system (the fast path).

:class:`MBDSimulator` owns the state arrays of one system and advances them with a
generalized-alpha integrator. The input (joint torques) is held constant over each call
to :meth:`MBDSimulator.step` (zero-order hold, any number of substeps); a change of input
restarts the integrator from accelerations and multipliers consistent with the new input.
The whole substep loop runs compiled, on arrays allocated once.

A torque change adds to the stored accelerations and multipliers exactly the jump the new
torque causes at t_n (see :mod:`flexarm_env.simulation.integrators.generalized_alpha`).
"""

from __future__ import annotations

import numpy as np

from .._jit import cached_njit
from ..errors import SimulationError
from ..model import kernel
from ..model.packing import pack_model, unpack_model
from ..model.system import MultibodySystem
from ..validation import integer, real, time_step
from .integrators import STATUS_MESSAGES, GeneralizedAlpha, make_integrator
from .integrators.generalized_alpha import OK, consistent_state, input_jump, newton_step

__all__ = ["MBDSimulator", "advance_core", "advance_model", "workspace_views", "MAX_NEWTON_TOL", "MAX_ITERATIONS"]

BAD_INPUT = -1
#: Loosest Newton tolerance [m or rad]: a position correction of 1 mm is no solution.
MAX_NEWTON_TOL = 1e-3
#: Most Newton iterations per step: a converging step takes 2 or 3; more only burns time.
MAX_ITERATIONS = 1000


@cached_njit(no_cpython_wrapper=True)
def workspace_views(wf, piv, n, m, nm):
    """View the flat scratch buffer as the integrator's workspace tuple."""
    N = n + m
    o = 0
    M = wf[o:o + n * n].reshape((n, n))
    o += n * n
    f = wf[o:o + n]
    o += n
    dMa = wf[o:o + n * n].reshape((n, n))
    o += n * n
    dfq = wf[o:o + n * n].reshape((n, n))
    o += n * n
    dfv = wf[o:o + n * n].reshape((n, n))
    o += n * n
    phi = wf[o:o + m]
    o += m
    phiq = wf[o:o + m * n].reshape((m, n))
    o += m * n
    gamma = wf[o:o + m]
    o += m
    work = wf[o:o + 6 * nm].reshape((6, nm))
    o += 6 * nm
    J = wf[o:o + N * N].reshape((N, N))
    o += N * N
    rhs = wf[o:o + N]
    return (M, f, dMa, dfq, dfv, phi, phiq, gamma, work, J, rhs, piv)


def workspace_size(n: int, m: int, nm: int) -> int:
    return 4 * n * n + n + 2 * m + m * n + 6 * nm + (n + m) ** 2 + (n + m)


def state_size(n: int, m: int, na: int) -> int:
    """Per state: q, qd, qdd, M qdd, f (n each), lambda (m); then the held input (na)."""
    return 2 * (5 * n + m) + na


@cached_njit
def advance_core(fb, ib, settings, n_steps, u, restart, drives, x, wf, piv, info):
    """Advance one system ``n_steps`` with ``u`` held; returns (status, steps done).

    ``settings`` = (alpha_m, alpha_f, beta, gamma, h, tol, max_iter). ``x`` holds the
    current state (q, qd, qdd, i = M qdd, f, lambda), the next state in the same layout,
    and the input held over the last step. A non-finite ``u`` returns BAD_INPUT before
    anything changes. Shared by the single simulator and the batched one, so that both
    compute the same numbers.
    """
    for k in range(u.shape[0]):
        if not np.isfinite(u[k]):
            return BAD_INPUT, 0
    model = unpack_model(fb, ib)
    ws = workspace_views(wf, piv, model.n, model.m, model.phibar.shape[1])
    return advance_model(model, ws, settings, n_steps, u, restart, drives, x, info)


@cached_njit(inline="always")
def advance_model(model, ws, settings, n_steps, u, restart, drives, x, info):
    """:func:`advance_core` on an unpacked model and workspace (the batched kernel's entry).

    Inlined into its two callers (numba IR): compiled on its own, its library would link the
    whole integrator and kernel, and each caller would optimize all of it once more.
    """
    coeffs = settings[0:4]
    h = settings[4]
    tol = settings[5]
    max_iter = int(settings[6])
    n = model.n
    m = model.m
    size = 5 * n + m
    q, v, a, i_n, f_n = x[0:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:4 * n], x[4 * n:5 * n]
    lam = x[5 * n:size]
    y = x[size:2 * size]
    q1, v1, a1, i1, f1 = y[0:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:4 * n], y[4 * n:5 * n]
    lam1 = y[5 * n:size]
    held = x[2 * size:]
    changed = False
    for k in range(u.shape[0]):
        if u[k] != held[k]:
            changed = True
    status = OK
    if restart:
        status = consistent_state(kernel.evaluate, model, q, v, u, drives[0], a, lam, i_n, f_n, ws)
    elif changed:
        status = input_jump(kernel.evaluate, kernel.input_force, model, q, v, held, u, drives[0], a, lam, i_n, f_n, ws)
    if status != OK:
        return status, 0
    for k in range(u.shape[0]):
        held[k] = u[k]
    for step in range(n_steps):
        for r in range(m):
            lam1[r] = lam[r]
        status = newton_step(
            kernel.evaluate, model, h, coeffs, tol, max_iter, u, drives[step + 1],
            q, v, a, i_n, f_n, q1, v1, a1, lam1, i1, f1, ws, info,
        )
        if status != OK:
            return status, step
        for k in range(size):
            x[k] = y[k]
    return OK, n_steps


@cached_njit
def residual_core(fb, ib, x, drive):
    """max |phi(q, t)| at the state held in ``x``."""
    model = unpack_model(fb, ib)
    return kernel.constraint_residual(model, x[0:model.n], drive)


class MBDSimulator:
    """Integrates a :class:`MultibodySystem` at a fixed step ``dt``.

    Parameters
    ----------
    system : the assembled system.
    integrator : ``"hht"`` (default, alpha = -0.05), ``"newmark"``, ``"generalized-alpha"``
        or a :class:`~flexarm_env.simulation.integrators.GeneralizedAlpha`.
    dt : step [s], in [MIN_STEP, MAX_STEP] of :mod:`flexarm_env.validation`.
    newton_tol : Newton stops when the position correction beta h^2 |delta qdd|_inf is at
        most this [m or rad], in (0, MAX_NEWTON_TOL].
    max_iterations : Newton iterations before a :class:`SimulationError`, 1..MAX_ITERATIONS.
    drive : for systems with driving constraints, ``drive(t) -> (n_drivers, 3)`` array of
        (theta_d, dtheta_d/dt, d^2theta_d/dt^2).
    """

    def __init__(
        self,
        system: MultibodySystem,
        integrator: str | GeneralizedAlpha = "hht",
        dt: float = 1e-3,
        newton_tol: float = 1e-10,
        max_iterations: int = 25,
        drive=None,
    ):
        self.system = system
        self.integrator = make_integrator(integrator)
        self.dt = time_step(dt)
        newton_tol = real("newton_tol", newton_tol, 0.0, MAX_NEWTON_TOL, low_open=True, unit="m or rad")
        max_iterations = integer("max_iterations", max_iterations, 1, MAX_ITERATIONS)
        if system.n_drivers and drive is None:
            raise ValueError(f"the system has driving constraints {system.driver_names}: pass drive=callable(t)")
        self.newton_tol = float(newton_tol)
        self.max_iterations = int(max_iterations)
        self.drive = drive
        self._settings = np.concatenate(
            [self.integrator.coefficients, [self.dt, self.newton_tol, self.max_iterations]]
        )
        n, m, na = system.n_coordinates, system.n_constraints, system.n_inputs
        self._fb, self._ib = pack_model(system.model)
        self._x = np.zeros(state_size(n, m, na))
        self._last_good = np.zeros_like(self._x)  # the state before a step, put back if it fails
        self._wf = np.zeros(workspace_size(n, m, system.model.phibar.shape[1]))
        self._piv = np.zeros(n + m, dtype=np.int64)
        self._info = np.zeros(3)
        self._bind_views()
        self._no_drive = {}
        self.newton_iterations = 0
        self.reset()

    def _bind_views(self) -> None:
        """Views of the state buffer (rebuilt after unpickling, which would copy them)."""
        n, m = self.system.n_coordinates, self.system.n_constraints
        size = 5 * n + m
        self._q, self._qd, self._qdd = self._x[0:n], self._x[n : 2 * n], self._x[2 * n : 3 * n]
        self._lam = self._x[5 * n : size]
        self._held = self._x[2 * size :]

    def __getstate__(self):
        state = self.__dict__.copy()
        for k in ("_q", "_qd", "_qdd", "_lam", "_held"):
            del state[k]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.__dict__.setdefault("_last_good", np.zeros_like(self._x))
        self._bind_views()

    # -- state ----------------------------------------------------------------------
    def reset(self, q=None, qd=None, t: float = 0.0, independent=None) -> None:
        """Set the state at time ``t``; the next step starts from consistent accelerations.

        The dependent coordinates and velocities are solved from the constraints
        (:meth:`MultibodySystem.assemble`), keeping the ``independent`` ones as given
        (default: chosen by a pivoted QR of phi_q).
        """
        n = self.system.n_coordinates
        try:
            q = np.zeros(n) if q is None else np.array(q, dtype=float).reshape(n)
            qd = np.zeros(n) if qd is None else np.array(qd, dtype=float).reshape(n)
        except (TypeError, ValueError):
            raise ValueError(f"initial q and qd must be {n} numbers each, got q={q!r}, qd={qd!r}") from None
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise ValueError("initial q and qd must be finite")
        self._t0 = real("t", t)
        self._steps = 0
        drive = self._drives(0)[0] if self.system.n_drivers else None
        q, qd = self.system.assemble(q, qd, independent, drive)
        self._x[:] = 0.0
        self._q[:] = q
        self._qd[:] = qd
        self._restart = True
        self.newton_iterations = 0

    @property
    def t(self) -> float:
        return self._t0 + self._steps * self.dt

    @property
    def q(self) -> np.ndarray:
        return self._q

    @property
    def qd(self) -> np.ndarray:
        return self._qd

    @property
    def qdd(self) -> np.ndarray:
        return self._qdd

    @property
    def lam(self) -> np.ndarray:
        """Lagrange multipliers lambda of the last step."""
        return self._lam

    @property
    def input(self) -> np.ndarray:
        """The joint torques held over the last step."""
        return self._held

    def _drives(self, n_steps: int) -> np.ndarray:
        nd = self.system.n_drivers
        if nd == 0:
            arr = self._no_drive.get(n_steps)
            if arr is None:
                arr = self._no_drive[n_steps] = np.zeros((n_steps + 1, 0, 3))
            return arr
        out = np.empty((n_steps + 1, nd, 3))
        for k in range(n_steps + 1):
            out[k] = np.asarray(self.drive(self._t0 + (self._steps + k) * self.dt), dtype=float).reshape(nd, 3)
        if not np.all(np.isfinite(out)):
            raise ValueError("drive(t) returned a non-finite value")
        return out

    def step(self, u, n_steps: int = 1) -> None:
        """Advance ``n_steps`` steps of ``dt`` with the joint torques ``u`` held [N m].

        Raises ValueError for a bad ``u`` or ``n_steps`` (state untouched) and
        SimulationError if the integrator fails: the state (q, qd, qdd, lambda, the held
        input) and ``t`` are then left at the last good step.
        """
        if type(n_steps) is not int or n_steps < 0:
            n_steps = integer("n_steps", n_steps, 0)
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.shape[0] != self.system.n_inputs:
            raise ValueError(
                f"expected {self.system.n_inputs} joint torque(s) {self.system.input_names}, got {u.shape[0]}"
            )
        drives = self._drives(n_steps)
        np.copyto(self._last_good, self._x)
        status, done = advance_core(
            self._fb, self._ib, self._settings, n_steps, u, self._restart, drives,
            self._x, self._wf, self._piv, self._info,
        )
        if status == BAD_INPUT:
            raise ValueError(f"joint torque must be finite, got {u.tolist()}")
        self._steps += done
        self._restart = False
        self.newton_iterations = int(self._info[0])
        if status != OK:
            if done == 0:  # a failed restart, jump or first step: put back what they changed
                np.copyto(self._x, self._last_good)
            self._restart = True
            raise SimulationError(
                STATUS_MESSAGES[status], self.t + self.dt, int(self._info[0]), float(self._info[1])
            )

    # -- read-outs ------------------------------------------------------------------
    def constraint_residual(self) -> float:
        """max |phi(q, t)| at the current state."""
        return residual_core(self._fb, self._ib, self._x, self._drives(0)[0])

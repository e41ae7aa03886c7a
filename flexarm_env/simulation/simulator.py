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

from typing import NamedTuple

import numpy as np

from .._jit import cached_njit
from ..errors import SimulationError
from ..model import kernel
from ..model.packing import pack_model, unpack_model
from ..model.system import MultibodySystem
from ..validation import integer, real, time_step
from .integrators import GeneralizedAlpha, make_integrator
from .integrators.arrays import StepSettings, workspace_size, workspace_views
from .integrators.generalized_alpha import consistent_state, input_jump, newton_step
from .layout import (
    BAD_INPUT,
    OK,
    STATUS_MESSAGES,
    StateLayout,
    block_starts,
    held_input_view,
    next_state_views,
    state_views,
    step_settings,
)

__all__ = ["MBDSimulator", "Recording", "advance_core", "advance_model", "MAX_NEWTON_TOL", "MAX_ITERATIONS"]

class Recording(NamedTuple):
    """Time series of a run, one row per recorded step (see :meth:`MBDSimulator.advance_recorded`)."""

    q: np.ndarray  # (rows, n) generalized coordinates
    qd: np.ndarray  # (rows, n) velocities
    qdd: np.ndarray  # (rows, n) accelerations
    lam: np.ndarray  # (rows, m) Lagrange multipliers
    residual: np.ndarray  # (rows,) max |phi(q, t)|

    @staticmethod
    def allocate(rows: int, n: int, m: int) -> Recording:
        return Recording(np.empty((rows, n)), np.empty((rows, n)), np.empty((rows, n)), np.empty((rows, m)),
                         np.empty(rows))


#: Loosest Newton tolerance [m or rad]: a position correction of 1 mm is no solution.
MAX_NEWTON_TOL = 1e-3
#: Most Newton iterations per step: a converging step takes 2 or 3; more only burns time.
MAX_ITERATIONS = 1000


@cached_njit
def advance_core(fb, ib, settings, n_steps, u, restart, drives, x, wf, piv, info):
    """Advance one system ``n_steps`` with ``u`` held; returns (status, steps done).

    ``fb``, ``ib`` are the packed model (:mod:`flexarm_env.model.packing`), ``settings`` a
    :class:`~flexarm_env.simulation.layout.StepSettings` or the plain tuple of its fields
    (what Python callers pass: numba dispatches a plain tuple three times faster), ``x`` the state vector
    (:class:`~flexarm_env.simulation.layout.StateLayout`), ``wf`` and ``piv`` the flat
    workspace, ``drives[k]`` the driving constraints' values at step k. A non-finite ``u``
    returns BAD_INPUT before anything changes. Shared by the single simulator and the
    batched one (:mod:`flexarm_env.simulation.batch`), so that both compute the same numbers.
    """
    for k in range(u.shape[0]):
        if not np.isfinite(u[k]):
            return BAD_INPUT, 0
    model = unpack_model(fb, ib)
    ws = workspace_views(wf, piv, model.n, model.m, model.phibar.shape[1])
    return advance_model(model, ws, StepSettings(*settings), n_steps, u.reshape((1, u.shape[0])), restart, drives, x,
                         info, None, 0, False)


@cached_njit(inline="always")
def advance_model(model, ws, settings, n_steps, inputs, restart, drives, x, info, recording, first_row, linear):
    """The one step loop: :func:`advance_core`, the batched kernel's members and
    :func:`advance_recorded` all run it, so that they compute the same numbers.

    Step j holds the input row ``inputs[min(j, len(inputs) - 1)]`` (one row: held over all
    steps); a restart, or a row that differs from the held input, first makes the
    accelerations and multipliers consistent with it. With ``linear``, ``inputs`` holds a
    sample per step boundary instead (``n_steps + 1`` rows): row 0 is the input at the
    start, and step j ends on row j + 1 with no jump, so the step equation at
    :math:`t_{j+1}` sees the input sampled there (the input is in effect linear over the
    step: second order for a smooth input, where holding it is first order). ``recording`` is None or
    the plain tuple of a :class:`Recording`'s arrays: row ``first_row + j`` then receives the
    state at the start of step j, after the input jump. Returns (status, steps done).

    Inlined into its callers (numba IR): compiled on its own, its library would link the
    whole integrator and kernel, and each caller would optimize all of it once more. For the
    same reason nothing inside the loop is an inlined call taking ``model`` or ``ws``: each
    would re-bind their 36 arrays, about 1 us of reference counting per step.
    """
    n = model.n
    m = model.m
    now = state_views(x, n, m)
    nxt = next_state_views(x, n, m)
    held = held_input_view(x, n, m)
    # Local names for everything written: inlined into a parallel loop (the batched env),
    # numba would drop a write made through a tuple's attribute (see simulation.batch).
    q, qd, qdd, lam_now, lam_next = now.q, now.qd, now.qdd, now.lam, nxt.lam
    size = block_starts(n, m)[5]  # the current state's length; the next state follows it
    last = inputs.shape[0] - 1
    # Start on the first input row: consistent accelerations and multipliers after a reset,
    # else the jump a changed input causes (written out here, see above).
    u = inputs[0]
    status = OK
    if restart:
        status = consistent_state(kernel.evaluate, model, now, u, drives[0], ws)
    elif input_changed(u, held):
        status = input_jump(kernel.evaluate, kernel.input_force, model, now, held, u, drives[0], ws)
    if status != OK:
        return status, 0
    for k in range(u.shape[0]):
        held[k] = u[k]
    offset = 1 if linear else 0
    for step in range(n_steps):
        u = inputs[min(step + offset, last)]
        if linear:
            for k in range(u.shape[0]):
                held[k] = u[k]
        elif step > 0 and last > 0 and input_changed(u, held):
            status = input_jump(kernel.evaluate, kernel.input_force, model, now, held, u, drives[step], ws)
            if status != OK:
                return status, step
            for k in range(u.shape[0]):
                held[k] = u[k]
        if recording is not None:
            row = first_row + step
            rec_q, rec_qd, rec_qdd, rec_lam, rec_residual = recording
            rec_q[row] = q
            rec_qd[row] = qd
            rec_qdd[row] = qdd
            rec_lam[row] = lam_now
            rec_residual[row] = kernel.constraint_residual(model, q, drives[step])
        for r in range(m):
            lam_next[r] = lam_now[r]  # the initial guess of the multipliers
        status = newton_step(kernel.evaluate, model, settings, u, drives[step + 1], now, nxt, ws, info)
        if status != OK:
            return status, step
        for k in range(size):
            x[k] = x[size + k]
    return OK, n_steps


@cached_njit(inline="always")
def input_changed(u, held) -> bool:
    """True if the input row ``u`` differs from the ``held`` one."""
    for k in range(u.shape[0]):
        if u[k] != held[k]:
            return True
    return False


@cached_njit
def advance_recorded(fb, ib, settings, inputs, restart, drives, x, wf, piv, info, recording, first_row, linear):
    """Advance ``len(inputs)`` steps, input row j held over step j, recording every step's start
    (``linear``: ``len(inputs) - 1`` steps, the inputs sampled at the step boundaries, see
    :func:`advance_model`).

    Row ``first_row + j`` of ``recording`` (the plain tuple of a :class:`Recording`'s
    arrays) receives the state at the start of step j, after the input jump (so its
    multipliers are consistent with input j). Returns (status, steps done); on a failure the
    state is left as by :func:`advance_core`.
    """
    model = unpack_model(fb, ib)
    ws = workspace_views(wf, piv, model.n, model.m, model.phibar.shape[1])
    n_steps = inputs.shape[0] - 1 if linear else inputs.shape[0]
    return advance_model(model, ws, StepSettings(*settings), n_steps, inputs, restart, drives, x, info,
                         recording, first_row, linear)


@cached_njit(inline="always")
def residual_model(model, x, drive):
    """max |phi(q, t)| at the state held in ``x`` (compiled callers)."""
    return kernel.constraint_residual(model, state_views(x, model.n, model.m).q, drive)


@cached_njit
def residual_core(fb, ib, x, drive):
    """max |phi(q, t)| at the state held in ``x``."""
    return residual_model(unpack_model(fb, ib), x, drive)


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

    Attributes
    ----------
    layout : the :class:`~flexarm_env.simulation.layout.StateLayout` of the state vector.
    settings : the :class:`~flexarm_env.simulation.layout.StepSettings` of the compiled step.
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
        self.settings = step_settings(self.integrator, self.dt, self.newton_tol, self.max_iterations)
        self._settings = tuple(self.settings)  # what the compiled step takes (a plain tuple dispatches faster)
        self.layout = StateLayout.of(system)
        n, m = system.n_coordinates, system.n_constraints
        self._fb, self._ib = pack_model(system.model)
        self._x = np.zeros(self.layout.size)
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
        lay = self.layout
        x = self._x
        self._q, self._qd, self._qdd = x[lay.positions], x[lay.velocities], x[lay.accelerations]
        self._lam = x[lay.multipliers]
        self._held = x[lay.held_input]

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
        self._finish(status, done, u)

    def step_with(self, kernel, u, n_steps: int, *args):
        """:meth:`step` through a compiled ``kernel`` that advances the arm as :func:`advance_core` does
        and computes more in the same call (an env's task: one dispatch per env step instead of three).

        ``kernel(fb, ib, settings, n_steps, u, restart, drives, x, wf, piv, info, *args)`` returns
        ``(status, steps done, *results)`` and must advance with :func:`advance_model`, so that it
        computes :meth:`step`'s numbers; ``u`` must be a float64 array of ``n_inputs`` torques.
        Returns ``results``; errors as :meth:`step` (after a failure nothing of ``results`` is returned).
        """
        if type(n_steps) is not int or n_steps < 0:
            n_steps = integer("n_steps", n_steps, 0)
        if u.shape != (self.system.n_inputs,) or u.dtype != np.float64:
            raise ValueError(f"expected {self.system.n_inputs} joint torque(s) as float64, got {u!r}")
        drives = self._drives(n_steps)
        np.copyto(self._last_good, self._x)
        result = kernel(self._fb, self._ib, self._settings, n_steps, u, self._restart, drives, self._x, self._wf,
                        self._piv, self._info, *args)
        self._finish(result[0], result[1], u)
        return result[2:]

    def _finish(self, status: int, done: int, u: np.ndarray) -> None:
        """The bookkeeping after a compiled step: steps done, restart flag, Newton count; a bad input or a
        failure raises (the state put back to the last good step)."""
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

    def advance_recorded(self, inputs, recording: Recording, first_row: int = 0) -> None:
        """Advance ``len(inputs)`` steps, input row j [N m] held over step j, and record the
        state at the start of each step (after the input jump) in row ``first_row + j`` of
        ``recording``; errors as :meth:`step` (the rows before the failure are recorded)."""
        inputs = np.asarray(inputs, dtype=float)
        if inputs.ndim != 2 or inputs.shape[1] != self.system.n_inputs:
            raise ValueError(f"inputs must have shape (steps, {self.system.n_inputs}), got {inputs.shape}")
        if not np.all(np.isfinite(inputs)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(inputs), axis=1))[0])
            raise ValueError(f"joint torque must be finite, got {inputs[bad].tolist()} at step {bad}")
        n_steps = inputs.shape[0]
        if first_row < 0 or first_row + n_steps > recording.q.shape[0]:
            raise ValueError(f"rows {first_row}..{first_row + n_steps - 1} are outside the recording")
        self.advance_recorded_checked(inputs, recording, first_row)

    def advance_recorded_checked(self, inputs: np.ndarray, recording: Recording, first_row: int,
                                 linear: bool = False) -> None:
        """:meth:`advance_recorded` on inputs already checked (finite, (steps, n_inputs) floats);
        ``linear``: the inputs are samples at the step boundaries (one row more than steps)."""
        n_steps = inputs.shape[0] - 1 if linear else inputs.shape[0]
        drives = self._drives(n_steps)
        np.copyto(self._last_good, self._x)
        status, done = advance_recorded(
            self._fb, self._ib, self._settings, inputs, self._restart, drives, self._x, self._wf, self._piv,
            self._info, tuple(recording), first_row, linear,
        )
        self._steps += done
        self._restart = False
        self.newton_iterations = int(self._info[0])
        if status != OK:
            if done == 0:
                np.copyto(self._x, self._last_good)
            self._restart = True
            raise SimulationError(
                STATUS_MESSAGES[status], self.t + self.dt, int(self._info[0]), float(self._info[1])
            )

    # -- read-outs ------------------------------------------------------------------
    def constraint_residual(self) -> float:
        """max |phi(q, t)| at the current state."""
        return residual_core(self._fb, self._ib, self._x, self._drives(0)[0])

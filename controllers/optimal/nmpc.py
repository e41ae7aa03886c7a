r"""Nonlinear model-predictive control of the slew on the arm's own model.

Every control period, from the measured state :math:`x_0`, solve

.. math::

    \min_{u_0..u_{H-1}} \sum_{k=0}^{H-1} \|x_k - x^*_{i+k}\|_Q^2 + R (u_k - u^*_{i+k})^2
        + \|x_H - x^*_{i+H}\|_{P_{i+H}}^2 + \rho \sum_k s_k

subject to :math:`x_{k+1} = F(x_k, u_k)` (the RK4 map of the Lagrange model over the
control period, of the payload the tracker identified), :math:`|u_k| \le T_{max}` and
:math:`|w_{tip}(x_k)| \le w_{max} + s_k`,
:math:`s_k \ge 0` (a soft tip bound: a state the bound cannot be met from still has a
solution), and apply :math:`u_0`. The reference :math:`(x^*, u^*)` is the sampled
minimum-time slew of :class:`~.tracking.TimeOptimalTracking` (index :math:`i` = periods
since the start, the target at rest beyond its end; the plan of the payload the tracker
identifies after 25 ms), :math:`P` its time-varying LQR cost-to-go, so the horizon's tail is
priced as the tracker would finish it. Multiple shooting, warm-started from the previous
solution shifted by one period; IPOPT to convergence, or (``solver="sqp"``) one qpOASES QP
per period, the real-time iteration, which runs in real time here with a 5-period horizon.

A solve that fails (IPOPT not converged, a non-finite result, an exception) falls back to
the tracker's TV-LQR torque, documented as the safe torque (and with no plan at all, the
stationary LQR toward the target), and is reported in
:attr:`NonlinearMPC.last_info` (``nmpc_status``, ``nmpc_fallback``, ``nmpc_solve_time``),
which ``flexarm evaluate`` adds to its rows; it never raises inside an episode.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time

import numpy as np

from .casadi_import import casadi
from .reproduce import state_scales
from .time_optimal import sampled_substeps
from .tracking import TimeOptimalTracking

__all__ = ["NonlinearMPC"]


@contextlib.contextmanager
def _quiet_stdout(quiet: bool):
    """Silence the C-level stdout (qpOASES prints its licence banner on first use)."""
    if not quiet:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class NonlinearMPC(TimeOptimalTracking):
    """Receding-horizon control about the minimum-time slew (see the module docstring).

    Parameters
    ----------
    *args, **kwargs
        Those of :class:`~.tracking.TimeOptimalTracking` (the plan, weights, torque margin).
    horizon : int, optional
        Control periods predicted (default 10: 50 ms at 5 ms; 20 and 40 settle the same and
        cost 2x and 5x the solve time, ``benchmarks/optimal_control.py``).
    tip_limit : float or None, optional
        Soft bound on |tip deflection| over the horizon [m] (default 0.06).
    slack_weight : float, optional
        Cost per metre of tip-bound violation at each node, summed over the horizon (default
        1e6, in the cost's units: 1 mm over the bound costs 1e3, against 0.04 for a 1 mm
        tip-tracking error, so the bound holds wherever it can be held).
    max_iterations : int, optional
        Iterations per solve (default 30 for IPOPT, 2 for SQP).
    solver : {"ipopt", "sqp"}, optional
        ``"ipopt"`` (default): interior point, to convergence; ``"sqp"``: CasADi's SQP
        with the qpOASES active-set QP solver, warm-started, ``max_iterations`` QPs per period
        (the real-time iteration of Diehl et al. with 1).
    """

    name = "NMPC"

    def __init__(self, *args, horizon: int = 10, tip_limit: float | None = 0.06, slack_weight: float = 1e6,
                 max_iterations: int | None = None, solver: str = "ipopt", **kwargs):
        super().__init__(*args, **kwargs)
        if solver not in ("ipopt", "sqp"):
            raise ValueError(f"unknown NMPC solver {solver!r}; choose 'ipopt' or 'sqp'")
        self.solver = solver
        if max_iterations is None:
            max_iterations = 30 if solver == "ipopt" else 2
        if isinstance(horizon, bool) or not isinstance(horizon, int) or not 1 <= horizon <= 2000:
            raise ValueError(f"horizon must be an integer in [1, 2000], got {horizon!r}")
        if tip_limit is not None and not (math.isfinite(tip_limit) and tip_limit > 0):
            raise ValueError(f"tip_limit must be None or positive, got {tip_limit!r}")
        if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
            raise ValueError(f"max_iterations must be a positive integer, got {max_iterations!r}")
        self.horizon = horizon
        self.tip_limit = tip_limit
        self.slack_weight = float(slack_weight)
        self.max_iterations = max_iterations
        self._solvers = {}
        self._warm = None  # (plan, index, w, lam_x, lam_g) of the last solve
        self.last_info = {}
        self.solve_times = []

    # -- the NLP, built once -----------------------------------------------------------------------
    def _build(self, candidate=None):
        """The NLP on the candidate payload's model (None: the nominal model)."""
        ca = casadi()
        model = self._models[candidate]
        nx, H = model.n_states, self.horizon
        sub = sampled_substeps(model, self.control_dt)
        F = model.step(sub)
        scale = state_scales(model.lagrange, model.rigid_inertia, 1.0, self.max_torque)
        scale[0] = 1.0
        S = ca.DM(scale)
        Xs = ca.MX.sym("X", nx, H + 1)
        U = ca.MX.sym("U", 1, H)
        slack = ca.MX.sym("s", 1, H + 1)
        x0 = ca.MX.sym("x0", nx)
        Xr = ca.MX.sym("Xr", nx, H + 1)
        Ur = ca.MX.sym("Ur", 1, H)
        Pt = ca.MX.sym("P", nx, nx)
        X = ca.diag(S) @ Xs
        Xn, tips = F.map(H)(X[:, :H], self.max_torque * U, self.control_dt)
        Q, R = ca.DM(self.Q), float(self.R[0, 0])
        cost = 0
        for k in range(H):
            e = X[:, k] - Xr[:, k]
            cost += ca.bilin(Q, e, e) + R * (self.max_torque * U[k] - Ur[k]) ** 2
        e = X[:, H] - Xr[:, H]
        cost += ca.bilin(Pt, e, e)
        g = [ca.vec(Xs[:, 1:] - ca.diag(1 / S) @ Xn), (Xs[:, 0] - x0 / S)]
        lbg = [np.zeros(nx * H), np.zeros(nx)]
        ubg = [np.zeros(nx * H), np.zeros(nx)]
        if self.tip_limit is not None:
            tip_nodes = ca.horzcat(*[model.tip(X[:, k]) for k in range(H + 1)])
            cost += self.slack_weight * ca.sum2(slack)
            g += [ca.vec(tip_nodes - slack), ca.vec(tip_nodes + slack)]
            lbg += [-np.inf * np.ones(H + 1), -self.tip_limit * np.ones(H + 1)]
            ubg += [self.tip_limit * np.ones(H + 1), np.inf * np.ones(H + 1)]
        w = ca.vertcat(ca.vec(Xs), ca.vec(U), ca.vec(slack))
        p = ca.vertcat(x0, ca.vec(Xr), ca.vec(Ur), ca.vec(Pt))
        nlp = {"x": w, "p": p, "f": cost, "g": ca.vertcat(*g)}
        if self.solver == "sqp":
            opts = {"expand": True, "print_time": False, "print_header": False, "print_iteration": False,
                    "print_status": False, "max_iter": self.max_iterations, "qpsol": "qpoases",
                    "qpsol_options": {"printLevel": "none", "error_on_fail": False}, "error_on_fail": False,
                    "tol_pr": 1e-6, "tol_du": 1e-6}
            with _quiet_stdout(True):
                solver = ca.nlpsol("nmpc", "sqpmethod", nlp, opts)
        opts = {"expand": True, "print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                "ipopt.max_iter": self.max_iterations, "ipopt.tol": 1e-6, "ipopt.acceptable_tol": 1e-4,
                "ipopt.acceptable_iter": 2, "ipopt.warm_start_init_point": "yes",
                "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_mult_bound_push": 1e-6,
                "ipopt.mu_init": 1e-4, "ipopt.linear_solver": "mumps"}
        if self.solver == "ipopt":
            solver = ca.nlpsol("nmpc", "ipopt", nlp, opts)
        lbw = np.concatenate([-np.inf * np.ones(nx * (H + 1)), -np.ones(H), np.zeros(H + 1)])
        ubw = np.concatenate([np.inf * np.ones(nx * (H + 1)), np.ones(H), np.inf * np.ones(H + 1)])
        self._solvers[candidate] = (solver, lbw, ubw, np.concatenate(lbg), np.concatenate(ubg), scale)

    def _references(self, plan, index):
        """Reference states (nx, H+1), torques (H,) and the terminal P for the window at ``index``."""
        states, torques, costs = plan.states, plan.torques, plan.costs
        N, H = torques.size, self.horizon
        idx = np.minimum(np.arange(index, index + H + 1), N)
        Xr = states[idx].T
        Ur = np.where(np.arange(index, index + H) < N, torques[np.minimum(np.arange(index, index + H), N - 1)], 0.0)
        P = costs[min(index + H, N)]
        return Xr, Ur, P

    def _solve(self, x, plan, index, candidate=None):
        if candidate not in self._solvers:
            self._build(candidate)
        solver, lbw, ubw, lbg, ubg, scale = self._solvers[candidate]
        nx, H = self.ocp.n_states, self.horizon
        Xr, Ur, P = self._references(plan, index)
        p = np.concatenate([x, Xr.T.ravel(), Ur, P.T.ravel()])
        warm = self._warm
        if warm is not None and warm[0] is plan and warm[1] == index - 1:
            w0 = warm[2].copy()
            Xw = w0[: nx * (H + 1)].reshape(H + 1, nx)
            Xw[:-1] = Xw[1:].copy()
            Uw = w0[nx * (H + 1) : nx * (H + 1) + H]
            Uw[:-1] = Uw[1:].copy()
            lam_x, lam_g = warm[3], warm[4]
        else:
            Xw = (Xr.T / scale)
            w0 = np.concatenate([Xw.ravel(), np.clip(Ur / self.max_torque, -1, 1), np.zeros(H + 1)])
            lam_x = lam_g = None
        w0[:nx] = x / scale
        args = {"x0": w0, "p": p, "lbx": lbw, "ubx": ubw, "lbg": lbg, "ubg": ubg}
        if lam_x is not None:
            args["lam_x0"], args["lam_g0"] = lam_x, lam_g
        with _quiet_stdout(self.solver == "sqp"):
            sol = solver(**args)
        status = solver.stats()["return_status"]
        w = np.asarray(sol["x"]).ravel()
        # a real-time iteration stops at its iteration budget by design: its iterate is the answer
        accepted = {"Solved_To_Acceptable_Level"} | ({"Maximum_Iterations_Exceeded"} if self.solver == "sqp" else set())
        ok = bool(solver.stats()["success"]) or status in accepted
        u = float(w[nx * (H + 1)]) * self.max_torque
        if ok and math.isfinite(u):
            self._warm = (plan, index, w, np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel())
        else:
            self._warm = None
        return u, ok and math.isfinite(u), status

    def control(self, t, theta, theta_dot, q, q_dot, target, initial_angle) -> float:
        """Joint torque [N m]: the first move of the horizon's solution, or the TV-LQR fallback."""
        step = target - initial_angle
        if step == 0.0:
            return super().control(t, theta, theta_dot, q, q_dot, target, initial_angle)
        sign = math.copysign(1.0, step)
        x = sign * np.concatenate([[theta - initial_angle], q, [theta_dot], q_dot])
        k = self.period(t)
        try:
            plan, j, xhat = self.estimate(abs(step), x, k)
        except Exception as e:  # a plan that cannot be solved: no reference, the tracker's safe torque
            u = self.without_plan(x, abs(step), e)
            self.last_info |= {"nmpc_status": self.last_info["plan_status"], "nmpc_fallback": True,
                               "nmpc_solve_time": 0.0}
            return sign * u
        if self.payloads and k < self.identify_index:  # the tracker's open-loop opening
            u = self.tracking_torque(plan, k, j, xhat)
            self.last_info = {"nmpc_status": "opening", "nmpc_fallback": False, "nmpc_solve_time": 0.0}
        else:
            # the prediction model: the grid candidate nearest the identified payload (one NLP each)
            grid = None if j is None else int(round(float(self.memory[0])))
            try:  # the solver of a newly identified candidate is built outside the timed solve
                if grid not in self._solvers:
                    self._build(grid)
            except Exception:  # pragma: no cover - reported by the solve below
                pass
            start = time.perf_counter()
            try:
                u, ok, status = self._solve(xhat, plan, k, grid)
            except Exception as e:  # never raise inside an episode: fall back, and say so
                u, ok, status = math.nan, False, f"{type(e).__name__}: {e}"
            elapsed = time.perf_counter() - start
            self.solve_times.append(elapsed)
            if not ok:  # the documented safe torque: the tracker's TV-LQR on the same plan
                u = self.tracking_torque(plan, k, j, xhat)
            self.last_info = {"nmpc_status": status, "nmpc_fallback": not ok, "nmpc_solve_time": elapsed}
        self.record(u)
        return sign * u

r"""Minimum-time rest-to-rest slews of the flexible arm, on its own (Lagrange) model.

The problem: from rest at :math:`\theta = 0` to rest at :math:`\theta = \Delta\theta`, every
mode undeformed and at rest at :math:`t_f`, with :math:`|\tau| \le T_{max}` and optionally
:math:`|w_{tip}(t)| \le w_{max}`, minimize :math:`t_f`. Three stages:

1. **Direct multiple shooting** (:func:`_direct`): ``n_intervals`` equal intervals of the
   free duration :math:`t_f / N`, the torque constant on each, RK4 with enough substeps to
   resolve the fastest mode (:mod:`.model`) between the nodes, continuity as constraints,
   the tip bound at every substep; IPOPT from the rigid bang-bang. Multiple shooting rather
   than collocation: the modes are lightly damped oscillators, which shooting integrates
   accurately with few variables (two per mode per node) and whose stiffness (the
   4-mode arm's 156 Hz mode in a 0.5 s slew) a low-order collocation would need a fine
   mesh for.
2. **Switching-time refinement** (:func:`_refine`), when the tip bound is not active: the
   optimal torque of a control-affine system with a bounded scalar input and no active
   state constraint is bang-bang, so the direct solution's sign pattern fixes the arcs and
   their durations become the unknowns; the terminal conditions (2 (1 + n) equations) then
   fix them (2n + 1 switches for the linear model with n modes, as Singh, Kabamba and
   McClamroch 1989 prove). The refined :math:`t_f` and switches are exact to the RK4
   model's accuracy, not to the mesh's.
3. **The sampled problem** (``control_dt``): the torque held over periods of ``control_dt``
   (the env's zero-order hold), the fewest periods for which the terminal conditions can
   be met, the least-squares torque among those; what a controller on FlexArm-v0 can apply.

Every solution is checked independently: its piecewise-constant torque is integrated by
:func:`scipy.integrate.solve_ivp` (DOP853, rtol 1e-11) on the numpy
:class:`~flexarm_env.model.lagrange.LagrangeModel`, and the terminal error recorded
(``final_error``). Solutions are cached on disk (:mod:`.cache`), keyed on everything that
determines them.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings

import numpy as np
from scipy.integrate import solve_ivp

from flexarm_env.model import ArmParameters
from flexarm_env.model.lagrange import LagrangeModel
from flexarm_env.tasks.slew import DEFAULT_MAX_TORQUE
from flexarm_env.validation import real, time_step

from . import cache as solution_cache
from .casadi_import import casadi
from .model import REFINE_SUBSTEPS_PER_PERIOD, OptimalControlModel
from .options import SolverOptions, solver_options
from .reproduce import check_reproduces, state_scales

__all__ = ["TimeOptimalSlew", "InfeasibleSlewError", "SolveError", "solve_time_optimal", "rigid_bound",
           "SOLVER_VERSION"]

#: Bumped whenever a change of the algorithm changes its solutions (part of the cache key).
SOLVER_VERSION = 5
#: Most pieces (periods, arcs or intervals) of a slew read from the cache.
MAX_PIECES = 100_000
_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class SolveError(RuntimeError):
    """The optimizer did not converge; ``status`` is IPOPT's return status."""

    def __init__(self, message: str, status: str = ""):
        super().__init__(message)
        self.status = status


class InfeasibleSlewError(ValueError):
    """No slew within the time limit meets the bounds (a tip bound too small)."""


@dataclasses.dataclass(frozen=True)
class TimeOptimalSlew:
    """A minimum-time slew: a piecewise-constant torque and the states it passes through.

    Attributes
    ----------
    step : float
        Slew angle [rad] (signed), from rest at 0 to rest at ``step``.
    max_torque : float
        Torque bound [N m].
    tip_bound : float or None
        Bound on the tip deflection [m], if any.
    control_dt : float or None
        The hold period [s] of a sampled solution (None: continuous time).
    method : str
        ``"bang-bang"`` (refined switching times), ``"direct"`` (multiple shooting: a tip
        bound active, or refinement off) or ``"sampled"`` (held over ``control_dt``).
    edges : (K + 1,) ndarray
        Times [s] between which the torque is constant; ``edges[-1]`` is ``t_final``.
    torques : (K,) ndarray
        Torque on each piece [N m].
    states : (K + 1, 2 (1 + n)) ndarray
        Model state at ``edges``: angle [rad], modal coordinates [m], rates.
    peak_tip : float
        Largest |tip deflection| [m] on the solver's substeps.
    final_error : float
        Independent check: the largest terminal error of the state integrated by
        ``solve_ivp`` on the numpy Lagrange model from the torque, each component relative
        to its scale (angle: the step; each mode: its quasi-static deflection under the
        full torque, 49 mm and 0.12 mm for the paper's first two; rates alike).
    solve_time : float
        Wall time of the solve that produced the solution [s] (a cached solution keeps it).
    """

    step: float
    max_torque: float
    tip_bound: float | None
    control_dt: float | None
    n_modes: int
    linear: bool
    method: str
    edges: np.ndarray
    torques: np.ndarray
    states: np.ndarray
    peak_tip: float
    final_error: float
    solve_time: float

    @property
    def t_final(self) -> float:
        """Duration of the slew [s]."""
        return float(self.edges[-1])

    @property
    def switching_times(self) -> np.ndarray:
        """Times [s] where the torque changes sign (bang-bang: its switches)."""
        if self.method == "bang-bang":
            return self.edges[1:-1].copy()
        s = np.sign(self.torques)
        return self.edges[1:-1][s[1:] != s[:-1]]

    def torque(self, t: float) -> float:
        """The torque [N m] at time ``t`` [s] (0 before the slew and after ``t_final``)."""
        if t < 0 or t >= self.edges[-1]:
            return 0.0
        return float(self.torques[np.searchsorted(self.edges, t, side="right") - 1])

    def average_torque(self, t0: float, t1: float) -> float:
        """The mean torque [N m] over [t0, t1]: what a hold of that interval applies to
        keep the impulse of every piece (switches between samples included)."""
        if not t1 > t0:
            raise ValueError(f"average_torque needs t1 > t0, got {t0!r}, {t1!r}")
        lo = np.clip(self.edges[:-1], t0, t1)
        hi = np.clip(self.edges[1:], t0, t1)
        return float(np.sum(self.torques * (hi - lo)) / (t1 - t0))

    @classmethod
    def array_names(cls) -> list[str]:
        """The names of :meth:`to_arrays` (what a cache entry holds)."""
        return [f.name for f in dataclasses.fields(cls)]

    def to_arrays(self) -> dict:
        return {f.name: np.asarray(getattr(self, f.name) if getattr(self, f.name) is not None else np.nan)
                for f in dataclasses.fields(self)}

    @classmethod
    def from_arrays(cls, arrays: dict) -> TimeOptimalSlew:
        kw = {}
        for f in dataclasses.fields(cls):
            v = arrays[f.name]
            if f.name in ("edges", "torques", "states"):
                kw[f.name] = np.array(v, dtype=float)
            elif f.name == "method":
                kw[f.name] = str(v)
            elif f.name in ("n_modes",):
                kw[f.name] = int(v)
            elif f.name == "linear":
                kw[f.name] = bool(v)
            else:
                x = float(v)
                kw[f.name] = None if (f.name in ("tip_bound", "control_dt") and math.isnan(x)) else x
        slew = cls(**kw)
        slew._check()
        return slew

    def _check(self) -> None:
        """Shapes and values consistent (a cache entry is untrusted input)."""
        K = self.torques.shape[0] if self.torques.ndim == 1 else -1
        nx = 2 * (1 + self.n_modes)
        ok = (K >= 1 and self.edges.shape == (K + 1,) and self.states.shape == (K + 1, nx)
              and np.all(np.isfinite(self.edges)) and np.all(np.isfinite(self.torques))
              and np.all(np.isfinite(self.states)) and self.edges[0] == 0.0 and np.all(np.diff(self.edges) >= 0)
              and np.all(np.abs(self.torques) <= self.max_torque * (1 + 1e-6))
              and self.method in ("bang-bang", "direct", "sampled"))
        if not ok:
            raise ValueError("inconsistent time-optimal solution (shapes, values or method)")


def rigid_bound(step: float, max_torque: float, inertia: float) -> float:
    r"""Minimum rest-to-rest time of the rigid arm, :math:`2\sqrt{|\Delta\theta| J / T_{max}}` [s]."""
    return 2.0 * math.sqrt(abs(step) * inertia / max_torque)


def solve_time_optimal(step: float = math.pi / 2, max_torque: float = DEFAULT_MAX_TORQUE,
                       params: ArmParameters = ArmParameters(), tip_bound: float | None = None,
                       control_dt: float | None = None, linear: bool = False, options=None,
                       cache: bool = True, cache_dir=None, basis: ArmParameters | None = None,
                       opening=()) -> TimeOptimalSlew:
    """The minimum-time rest-to-rest slew by ``step`` (see the module docstring).

    Parameters
    ----------
    step : float
        Slew angle [rad], nonzero, at most 2 pi in size.
    max_torque : float
        Torque bound [N m], positive.
    params : ArmParameters
        The model: its modes, payload, stiffening, damping.
    tip_bound : float, optional
        Bound on |tip deflection| [m] along the whole slew (substeps included).
    control_dt : float, optional
        Hold the torque over periods of ``control_dt`` [s] (the env's zero-order hold).
    linear : bool, optional
        Solve on the model linearized at rest.
    options : SolverOptions or dict, optional
        Solver settings; unknown names are refused.
    cache : bool, optional
        Read and write the on-disk solution cache (default True).
    cache_dir : path, optional
        The cache's folder (default ``$XDG_CACHE_HOME/flexarm/optimal``).
    basis : ArmParameters, optional
        The arm whose payload defines the modes (default ``params``; see
        :class:`~.model.OptimalControlModel`).
    opening : sequence of float, optional
        With ``control_dt``: the torques [N m] of the first periods, fixed (the slew that
        continues a given start; the tracker's payload identification plans every
        candidate after one common opening).

    Raises
    ------
    ValueError
        A zero or non-finite step, a non-positive bound, an unknown option.
    InfeasibleSlewError
        No slew of at most ``max_time_factor`` rigid bounds meets the tip bound.
    SolveError
        IPOPT failed on a problem that is feasible.
    """
    if not isinstance(params, ArmParameters):
        raise ValueError(f"params must be ArmParameters, got {params!r}")
    step = real("step", step, -2 * math.pi, 2 * math.pi, unit="rad")
    if step == 0.0:
        raise ValueError("step must be nonzero: the target equals the initial angle, there is no slew to plan")
    max_torque = real("max_torque", max_torque, 0.0, 1e6, low_open=True, unit="N m")
    if tip_bound is not None:
        tip_bound = real("tip_bound", tip_bound, 0.0, 10.0 * params.length, low_open=True, unit="m")
    if control_dt is not None:
        control_dt = time_step(control_dt, "control_dt")
    basis = params if basis is None else basis
    if not isinstance(basis, ArmParameters) or basis.n_modes != params.n_modes:
        raise ValueError(f"basis must be ArmParameters with params' n_modes, got {basis!r}")
    opts = solver_options(options)
    opening = tuple(real(f"opening[{k}]", u, -max_torque, max_torque, unit="N m") for k, u in enumerate(opening))
    if opening and control_dt is None:
        raise ValueError("opening torques are periods of control_dt: give control_dt")
    sign = math.copysign(1.0, step)
    opening = tuple(sign * u for u in opening)  # solved for the positive step
    key = {"solver": SOLVER_VERSION, "step": abs(step), "max_torque": max_torque, "tip_bound": tip_bound,
           "control_dt": control_dt, "params": dataclasses.asdict(params), "linear": bool(linear),
           "basis": dataclasses.asdict(basis), "opening": list(opening),
           "options": dataclasses.asdict(opts)}
    slew = None
    if cache:
        request = (abs(step), max_torque, tip_bound, control_dt, params, bool(linear), basis, opening)
        slew = solution_cache.load(key, lambda arrays: _trusted(arrays, *request), TimeOptimalSlew.array_names(),
                                   cache_dir)
    if slew is None:
        slew = _solve(abs(step), max_torque, params, tip_bound, control_dt, bool(linear), opts, basis, opening)
        if cache:
            _store(key, slew, request, cache_dir)
    if sign < 0:
        slew = dataclasses.replace(slew, step=-slew.step, torques=-slew.torques, states=-slew.states)
    return slew


def _trusted(arrays, step, max_torque, tip_bound, control_dt, params, linear, basis, opening) -> TimeOptimalSlew:
    """The slew of a cache entry's ``arrays`` if it is the solution of this request: its fields
    equal the request's, its torques open with ``opening``, it holds at most
    :data:`MAX_PIECES` pieces, and its states follow from its torques on the request's arm
    (:func:`.reproduce.check_reproduces`); ``ValueError`` naming the first mismatch otherwise."""
    slew = TimeOptimalSlew.from_arrays(arrays)
    expected = {"step": step, "max_torque": max_torque, "tip_bound": tip_bound, "control_dt": control_dt,
                "n_modes": params.n_modes, "linear": linear}
    for name, value in expected.items():
        if getattr(slew, name) != value:
            raise ValueError(f"its {name} is {getattr(slew, name)!r}, the request's {value!r}")
    if slew.torques.size > MAX_PIECES:
        raise ValueError(f"it has {slew.torques.size} pieces, more than {MAX_PIECES}")
    if control_dt is not None:
        if slew.method != "sampled" or not np.allclose(slew.edges, np.arange(slew.edges.size) * control_dt,
                                                       rtol=0.0, atol=1e-9 * control_dt):
            raise ValueError(f"it is not held over periods of {control_dt!r} s")
    elif slew.method == "sampled":
        raise ValueError("it is a sampled slew, the request a continuous-time one")
    if opening and not np.allclose(slew.torques[: len(opening)], opening, rtol=0.0, atol=1e-9 * max_torque):
        raise ValueError("its first torques are not the requested opening")
    lag = LagrangeModel(params, basis)
    check_reproduces(slew, params, basis, linear, state_scales(lag, params.rigid_inertia, step, max_torque))
    return slew


def _store(key, slew, request, cache_dir) -> None:
    """Cache ``slew`` if it would be trusted when read back (never an entry refused on every read)."""
    arrays = slew.to_arrays()
    try:
        _trusted(arrays, *request)
    except ValueError as e:
        warnings.warn(f"the time-optimal slew is not cached: {e}", RuntimeWarning, stacklevel=3)
        return
    solution_cache.store(key, arrays, cache_dir)


# -- the solve -------------------------------------------------------------------------------------------


def _scales(model: OptimalControlModel, step: float, max_torque: float) -> np.ndarray:
    """A typical size of each state component (:func:`.reproduce.state_scales`)."""
    return state_scales(model.lagrange, model.rigid_inertia, step, max_torque)


def _ipopt(opts: SolverOptions) -> dict:
    return {"ipopt.print_level": opts.print_level, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": opts.max_iterations, "ipopt.tol": opts.tolerance,
            "ipopt.acceptable_tol": max(opts.tolerance * 1e3, 1e-8)}


def _status(opti_or_sol) -> str:
    try:
        return str(opti_or_sol.stats()["return_status"])
    except Exception:  # pragma: no cover
        return "unknown"


def _rigid_guess(t, step, max_torque, tf):
    """Angle and rate of the rigid bang-bang of duration ``tf`` (its acceleration scaled to fit)."""
    a = 4 * step / tf**2
    t = np.clip(t, 0, tf)
    first = t < tf / 2
    theta = np.where(first, 0.5 * a * t**2, step - 0.5 * a * (tf - t) ** 2)
    rate = np.where(first, a * t, a * (tf - t))
    return theta, rate, np.where(first, 1.0, -1.0)


def _shooting(opti, model, F, N, h, step, max_torque, tip_bound, x_scale):
    """The rest-to-rest multiple-shooting constraints shared by the transcriptions: scaled
    states ``Xs`` (nx, N+1), torques ``U`` / max_torque (1, N), continuity through the mapped
    RK4 step ``F`` over intervals ``h``, rest at 0 and at ``step``, |u| <= 1 and the tip bound
    at every substep. Returns (Xs, U, X unscaled, tips)."""
    ca = casadi()
    Xs = opti.variable(model.n_states, N + 1)
    U = opti.variable(1, N)
    S = ca.DM(x_scale)
    X = ca.diag(S) @ Xs
    Xn, tips = F(X[:, :N], max_torque * U, h)
    opti.subject_to(Xs[:, 1:] == ca.diag(1 / S) @ Xn)
    opti.subject_to(Xs[:, 0] == model.rest_state(0.0) / x_scale)
    opti.subject_to(Xs[:, N] == model.rest_state(step) / x_scale)
    opti.subject_to(opti.bounded(-1, U, 1))
    if tip_bound is not None:
        opti.subject_to(opti.bounded(-1, tips / tip_bound, 1))
    return Xs, U, X, tips


def _direct(model, step, max_torque, tip_bound, opts, x_scale):
    """Stage 1: multiple shooting with free t_f. Returns (tf, U, X, peak_tip)."""
    ca = casadi()
    N = opts.n_intervals
    nx, n = model.n_states, model.n_modes
    tr = rigid_bound(step, max_torque, model.rigid_inertia)
    tf_max = opts.max_time_factor * tr
    lag = model.lagrange
    c_static = abs(float(model.tip_shape @ np.linalg.solve(lag.K, lag.s)))
    if tip_bound is not None:
        # A rest-to-rest slew of duration tf accelerates by at least 4 step / tf^2 somewhere, which
        # deflects the tip by about c_static times that quasi-statically.
        tf_needed = math.sqrt(4 * step * c_static / tip_bound)
        if tf_needed > tf_max:
            raise InfeasibleSlewError(
                f"tip_bound {tip_bound:g} m is too small: a slew that keeps |w_tip| below it takes about "
                f"{tf_needed:.3g} s, beyond the limit of {tf_max:.3g} s (max_time_factor {opts.max_time_factor:g} "
                f"x the rigid bound {tr:.3g} s); raise tip_bound or max_time_factor")
        tf0 = max(1.05 * tr, 1.2 * tf_needed)
    else:
        tf0 = 1.05 * tr
    sub = max(2, model.substeps(1.5 * min(tf0, tf_max) / N))
    F = model.step(sub).map(N)
    opti = ca.Opti()
    tf = opti.variable()
    Xs, U, X, tips = _shooting(opti, model, F, N, ca.repmat(tf / N, 1, N), step, max_torque, tip_bound, x_scale)
    opti.subject_to(opti.bounded(0.9 * tr, tf, tf_max))
    opti.minimize(tf / tr)
    tg = np.linspace(0, tf0, N + 1)
    theta, rate, signs = _rigid_guess(tg, step, max_torque, tf0)
    guess = np.zeros((nx, N + 1))
    guess[0], guess[n + 1] = theta, rate
    opti.set_initial(Xs, guess / x_scale[:, None])
    opti.set_initial(U, signs[:N] * (4 * step / tf0**2) * model.rigid_inertia / max_torque)
    opti.set_initial(tf, tf0)
    opti.solver("ipopt", _ipopt(opts))
    try:
        sol = opti.solve()
    except RuntimeError:
        status = _status(opti)
        if tip_bound is not None and "Infeasible" in status:
            raise InfeasibleSlewError(
                f"no slew of at most {tf_max:.3g} s keeps |w_tip| <= tip_bound {tip_bound:g} m "
                f"(IPOPT: {status}); raise tip_bound or max_time_factor") from None
        raise SolveError(f"the minimum-time transcription did not converge (IPOPT: {status})", status) from None
    tfv = float(sol.value(tf))
    Uv = np.atleast_1d(sol.value(U)).ravel() * max_torque
    Xv = np.asarray(sol.value(X))
    peak = float(np.abs(np.asarray(sol.value(tips))).max())
    return tfv, Uv, Xv, peak


def _arcs(tf, U, max_torque):
    """Bang-bang arcs from a direct solution: (signs, durations) of the runs of equal sign."""
    N = U.size
    h = tf / N
    s = np.where(U >= 0, 1.0, -1.0)
    signs, durations = [s[0]], [0.0]
    for k in range(N):
        frac = (1 + U[k] / max_torque) / 2  # share of the interval at +max_torque
        plus, minus = frac * h, (1 - frac) * h
        # split an intermediate interval between the neighbouring arcs
        first, second = (plus, minus) if signs[-1] > 0 else (minus, plus)
        durations[-1] += first
        if s[k] != signs[-1]:
            signs.append(s[k])
            durations.append(second)
        elif k + 1 < N and s[k + 1] != s[k]:
            signs.append(s[k + 1])
            durations.append(second)
        else:
            durations[-1] += second
    return np.array(signs), np.array(durations)


def _with_center_pairs(signs, durations, n_arcs, highest_frequency):
    """Arcs padded to ``n_arcs`` by short pulse pairs at the middle switch: the fast modes'
    switches cluster about t_f / 2 (exactly so for the linear model, whose solution is
    antisymmetric), too short for the direct mesh to show."""
    signs, d = list(signs), list(durations)
    while len(signs) < n_arcs and len(signs) >= 2:
        edges = np.cumsum(d)[:-1]
        j = int(np.argmin(np.abs(edges - sum(d) / 2)))
        eps = min(0.125 / highest_frequency, d[j] / 3, d[j + 1] / 3)
        d[j] -= eps
        d[j + 1] -= eps
        signs[j + 1 : j + 1] = [-signs[j], signs[j]]
        d[j + 1 : j + 1] = [eps, eps]
    return np.array(signs), np.array(d)


def _arc_states(model, signs, max_torque, durations, d):
    """The states at the arc edges as CasADi expressions of the durations ``d``, and the tips."""
    ca = casadi()
    x = ca.DM(model.rest_state(0.0))
    states, tips = [x], []
    for i in range(signs.size):
        m = max(8, model.substeps(1.3 * max(durations[i], 1e-3), REFINE_SUBSTEPS_PER_PERIOD))
        reps = math.ceil(m / 8)
        xs, tp = model.step(8).mapaccum(reps)(x, float(signs[i] * max_torque), d[i] / reps)
        x = xs[:, -1]
        states.append(x)
        tips.append(tp)
    return states, tips


def _refine(model, step, max_torque, signs, durations, x_scale, iterations=40):
    """Stage 2: the arc durations of a bang-bang slew from the terminal conditions, by
    Newton's method on the square system (as many arcs as state components).
    Returns (durations, states at the edges, peak tip) or None if it does not converge."""
    ca = casadi()
    if signs.size != model.n_states:
        return None
    dv = np.array(durations, dtype=float)
    for _ in range(3):  # the substeps follow the durations: rebuild if an arc outgrew its budget
        budget = dv.copy()
        d = ca.MX.sym("d", signs.size)
        states, tips = _arc_states(model, signs, max_torque, budget, d)
        r = (states[-1] - ca.DM(model.rest_state(step))) / ca.DM(x_scale)
        f = ca.Function("terminal", [d], [r, ca.jacobian(r, d)])
        dv = _newton(f, dv, iterations)
        if dv is None:
            return None
        if np.all(dv <= 1.3 * np.maximum(budget, 1e-3)):  # every arc within _arc_states' substep budget
            g = ca.Function("edges", [d], [ca.horzcat(*states).T, ca.horzcat(*tips)])
            X, T = (np.asarray(v) for v in g(dv))
            return dv, X, float(np.abs(T).max())
    return None


def _newton(f, dv, iterations):
    """Newton's method on ``f(d) -> (r, dr/dd)`` from ``dv``, every duration kept positive;
    the root, or None."""
    for _ in range(iterations):
        rv, Jv = (np.asarray(v) for v in f(dv))
        rv = rv.ravel()
        if np.abs(rv).max() < 1e-12:
            return dv
        try:
            delta = np.linalg.solve(Jv, -rv)
        except np.linalg.LinAlgError:
            return None
        a = 1.0
        while np.any(dv + a * delta <= 0) and a > 1e-6:
            a /= 2
        if np.any(dv + a * delta <= 0):
            return None  # an arc would vanish: the sign pattern is not this slew's
        dv = dv + a * delta
    return None


def _refine_from_fewer_modes(model, params, step, max_torque, linear, opts, basis, x_scale, tf_direct):
    """Stage 2b, when the direct mesh hides the fast modes' arcs: start from the bang-bang
    slew of the arm with two modes fewer (solved first, refined) and add the two missing
    switch pairs by splitting one of its arcs and the arc mirroring it about t_f / 2 (the
    antisymmetric structure of the linear theory), at a few places and widths; Newton from
    each. The terminal conditions have several roots (other extremals): the shortest is
    kept, and only if it is no longer than the direct solution, which bounds the optimum
    from above. Returns (signs, (durations, states, peak tip)) or None."""
    lower = dataclasses.replace(params, n_modes=params.n_modes - 2)
    lower_basis = dataclasses.replace(basis if basis is not None else params, n_modes=params.n_modes - 2)
    try:
        coarse = solve_time_optimal(step, max_torque, lower, linear=linear, options=opts, cache=False,
                                    basis=lower_basis)
    except (SolveError, InfeasibleSlewError):
        return None
    if coarse.method != "bang-bang":
        return None
    d0, s0 = np.diff(coarse.edges), np.sign(coarse.torques)
    f_max = model.frequencies[-1]
    best = None
    for i in range(s0.size // 2):
        for frac in (0.2, 0.5, 0.8):
            for eps in (0.1 / f_max, 0.3 / f_max):
                sg, d = list(s0), list(d0)
                if eps >= 0.4 * min(d[i], d[-1 - i]):
                    continue
                a = d[i] * frac
                sg[i : i + 1], d[i : i + 1] = [sg[i], -sg[i], sg[i]], [a, eps, d[i] - a - eps]
                j = len(sg) - 1 - i  # the mirror arc
                b = d[j] * (1 - frac) - eps
                sg[j : j + 1], d[j : j + 1] = [sg[j], -sg[j], sg[j]], [b, eps, d[j] - b - eps]
                if min(d) <= 0:
                    continue
                r = _refine(model, step, max_torque, np.array(sg), np.array(d), x_scale)
                if r is not None and (best is None or r[0].sum() < best[1][0].sum()):
                    best = (np.array(sg), r)
    if best is None or best[1][0].sum() > tf_direct * (1 + 1e-6):
        return None
    return best


def _sampled(model, step, max_torque, tip_bound, dt, guess, opts, x_scale, opening=()):
    """Stage 3: the fewest periods of ``dt`` that reach rest at ``step``, least-squares torque,
    its first periods' torques fixed to ``opening``.

    Feasibility is monotone in the number of periods (a plan padded with a period of zero
    torque at rest is still one), so the fewest is found by galloping from the continuous
    solution's length (N0, N0 + 1, N0 + 3, N0 + 7, ...) and bisecting the last gap."""
    N0 = max(1, len(opening) + 1, math.ceil(guess.t_final / dt - 1e-9))
    limit = N0 + max(60, 4 * N0)
    tried = {}

    def attempt(N):
        if N not in tried:
            tried[N] = _sampled_attempt(model, step, max_torque, tip_bound, dt, guess, opts, x_scale, opening, N)
        return tried[N]

    low, gap = N0 - 1, 1  # low: known infeasible (or below the start)
    N = N0
    while not isinstance(attempt(N), tuple):
        low = N
        N = N0 + 2 * gap - 1
        gap *= 2
        if N > limit:
            raise SolveError(f"no sampled slew found within {limit} periods of {dt:g} s (IPOPT: {attempt(low)})",
                             attempt(low))
    high = N
    while high - low > 1:
        mid = (low + high) // 2
        if isinstance(attempt(mid), tuple):
            high = mid
        else:
            low = mid
    return attempt(high)


def _sampled_attempt(model, step, max_torque, tip_bound, dt, guess, opts, x_scale, opening, N):
    """The sampled problem with ``N`` periods: (N, torques, states, peak tip), or IPOPT's status."""
    ca = casadi()
    sub = sampled_substeps(model, dt)
    F = model.step(sub).map(N)
    opti = ca.Opti()
    Xs, U, X, tips = _shooting(opti, model, F, N, dt, step, max_torque, tip_bound, x_scale)
    for k, u in enumerate(opening):
        opti.subject_to(U[k] == u / max_torque)
    opti.minimize(ca.sumsqr(U) / N)
    scale = guess.t_final / (N * dt)  # the continuous solution stretched over N periods
    u0 = np.array([guess.average_torque(k * dt * scale, (k + 1) * dt * scale) for k in range(N)]) * scale**2
    u0[: len(opening)] = opening
    opti.set_initial(U, np.clip(u0 / max_torque, -1, 1))
    x = model.rest_state(0.0)
    xs = [x]
    step_fn = model.step(sub)
    for k in range(N):
        x = np.asarray(step_fn(x, float(np.clip(u0[k], -max_torque, max_torque)), dt)[0]).ravel()
        xs.append(x)
    opti.set_initial(Xs, np.array(xs).T / x_scale[:, None])
    opti.solver("ipopt", _ipopt(opts))
    try:
        sol = opti.solve()
    except RuntimeError:
        return _status(opti)
    Uv = np.atleast_1d(sol.value(U)).ravel() * max_torque
    Xv = np.asarray(sol.value(X)).T
    peak = float(np.abs(np.asarray(sol.value(tips))).max())
    return N, Uv, Xv, peak


def sampled_substeps(model: OptimalControlModel, dt: float) -> int:
    """RK4 substeps of one hold period ``dt`` in the sampled problem and its tracker: as
    accurate as the refinement's (the plan must end at rest on the true model)."""
    return max(2, model.substeps(dt, REFINE_SUBSTEPS_PER_PERIOD))


def _solve(step, max_torque, params, tip_bound, control_dt, linear, opts, basis=None, opening=()) -> TimeOptimalSlew:
    start = time.perf_counter()
    model = OptimalControlModel(params, linear=linear, basis=basis)
    x_scale = _scales(model, step, max_torque)
    # the direct transcription on meshes of N, 2N, 4N intervals until its bang-bang pattern
    # refines to switching times (the fast modes' short arcs need the finer meshes)
    method = None
    for refinement in range(3 if opts.refine else 1):
        mesh = dataclasses.replace(opts, n_intervals=min(2000, opts.n_intervals * 2**refinement))
        tf, U, X, peak = _direct(model, step, max_torque, tip_bound, mesh, x_scale)
        if tip_bound is not None and peak > 0.999 * tip_bound:
            break  # the tip bound is active: not bang-bang, the direct solution stands
        if not opts.refine:
            break
        signs, durations = _with_center_pairs(*_arcs(tf, U, max_torque), model.n_states, model.frequencies[-1])
        refined = _refine(model, step, max_torque, signs, durations, x_scale)
        if refined is None and refinement == 0 and tip_bound is None and params.n_modes >= 3:
            found = _refine_from_fewer_modes(model, params, step, max_torque, linear, opts, basis, x_scale, tf)
            if found is not None:
                signs, refined = found
        if refined is not None:
            d, Xr, peak_r = refined
            # the direct solution is feasible for the same problem: a longer root is another extremal
            if d.sum() <= tf * (1 + 1e-6) and (tip_bound is None or peak_r <= tip_bound * (1 + 1e-9)):
                method, torques, states, peak = "bang-bang", signs * max_torque, Xr, peak_r
                edges = np.concatenate([[0.0], np.cumsum(d)])
                break
    if method is None:
        method, torques, states, edges = "direct", U, X.T, np.linspace(0.0, tf, U.size + 1)
    # IPOPT meets bounds to its tolerance: clip the torque to the bound exactly
    slew = TimeOptimalSlew(step, max_torque, tip_bound, None, params.n_modes, linear, method, edges,
                           np.clip(np.asarray(torques, float), -max_torque, max_torque), np.asarray(states, float),
                           peak, math.nan, 0.0)
    if control_dt is not None:
        Ns, Us, Xs, peak_s = _sampled(model, step, max_torque, tip_bound, control_dt, slew, opts, x_scale, opening)
        slew = TimeOptimalSlew(step, max_torque, tip_bound, control_dt, params.n_modes, linear, "sampled",
                               np.arange(Ns + 1) * control_dt, np.clip(Us, -max_torque, max_torque), Xs, peak_s,
                               math.nan, 0.0)
    error = final_state_error(slew, params, linear, x_scale, basis)
    return dataclasses.replace(slew, final_error=error, solve_time=time.perf_counter() - start)


def final_state_error(slew: TimeOptimalSlew, params: ArmParameters, linear: bool, x_scale=None,
                      basis: ArmParameters | None = None) -> float:
    """The terminal error of ``slew``'s torque integrated by ``solve_ivp`` (DOP853) on the
    numpy Lagrange model, each component relative to ``x_scale`` (default: the solver's)."""

    lag = LagrangeModel(params, basis)
    n = params.n_modes
    if linear:
        A, B = lag.linearize(np.zeros(2 * (n + 1)), 0.0)

        def rhs(t, x, u):
            return A @ x + B[:, 0] * u
    else:

        def rhs(t, x, u):
            return lag.rhs(t, x, u)

    x = np.zeros(2 * (n + 1))
    for a, b, u in zip(slew.edges[:-1], slew.edges[1:], slew.torques):
        if b > a:
            x = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=1e-11, atol=1e-13, args=(float(u),)).y[:, -1]
    if x_scale is None:
        x_scale = _scales(OptimalControlModel(params, linear, basis), abs(slew.step), slew.max_torque)
    xf = np.zeros_like(x)
    xf[0] = slew.step
    return float(np.max(np.abs(x - xf) / x_scale))

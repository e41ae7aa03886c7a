"""Classical controllers of the flexible arm, as SB3-style policies and torque laws.

* :class:`FeedbackLinearization`: the paper's MBD feedback linearization (eqs. 5-8);
* :class:`CompositeControl`: slow feedback linearization + fast LQR (eqs. 9-20);
* :class:`PDController`: a plain PD joint loop;
* :class:`ShapedSlew`: rigid minimum-time slew through a ZV / ZVD input shaper, tracked by PD;
* :class:`~controllers.optimal.TimeOptimalTracking`: the minimum-time slew of the arm's own
  model (CasADi, the ``optimal`` extra) tracked by a time-varying LQR ("time_optimal");
* :class:`~controllers.optimal.NonlinearMPC`: receding-horizon control on that model ("nmpc");
* :mod:`controllers.metrics`: the step-response metrics every comparison uses.
"""

from .base import Controller
from .composite import CompositeControl
from .feedback_linearization import FeedbackLinearization
from .gains import gains_from_first_mode
from .input_shaping import ShapedSlew, time_optimal_slew
from .lqr import dlqr, lqr, sampled_lqr
from .metrics import step_metrics
from .optimal.nmpc import NonlinearMPC
from .optimal.tracking import TimeOptimalTracking
from .pd import PDController

__all__ = [
    "Controller",
    "FeedbackLinearization",
    "CompositeControl",
    "PDController",
    "ShapedSlew",
    "TimeOptimalTracking",
    "NonlinearMPC",
    "time_optimal_slew",
    "gains_from_first_mode",
    "lqr",
    "dlqr",
    "sampled_lqr",
    "step_metrics",
    "CONTROLLERS",
    "make_controller",
]

CONTROLLERS = {
    "fl": FeedbackLinearization,
    "composite": CompositeControl,
    "pd": PDController,
    "zv": lambda **kw: ShapedSlew(shaper="ZV", **kw),
    "zvd": lambda **kw: ShapedSlew(shaper="ZVD", **kw),
    "time_optimal": TimeOptimalTracking,
    "nmpc": NonlinearMPC,
}


def make_controller(name: str, env=None, **kwargs) -> Controller:
    """A controller by short name (fl, composite, pd, zv, zvd, time_optimal, nmpc), for ``env`` if given.

    The optimal-control ones need CasADi (``pip install 'flexarm[optimal]'``); they solve
    (and cache) their plan on first use.
    """
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; choose from {sorted(CONTROLLERS)}")
    factory = CONTROLLERS[name]
    if env is None:
        return factory(**kwargs)
    if isinstance(factory, type):
        return factory.for_env(env, **kwargs)
    return ShapedSlew.for_env(env, shaper=name.upper(), **kwargs)

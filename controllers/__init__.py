"""Classical controllers of the flexible arms, as SB3-style policies and torque laws, under one base
(:class:`Controller`): :class:`OneLinkController` for the paper's arm, :class:`ChainController` for any chain.

* :class:`FeedbackLinearization`: the paper's MBD feedback linearization (eqs. 5-8);
* :class:`CompositeControl`: slow feedback linearization + fast LQR (eqs. 9-20);
* :class:`PDController`: a plain PD joint loop;
* :class:`ShapedSlew`: rigid minimum-time slew through a ZV / ZVD input shaper, tracked by PD;
* :class:`~controllers.optimal.TimeOptimalTracking`: the minimum-time slew of the arm's own
  model (CasADi, the ``optimal`` extra) tracked by a time-varying LQR ("time_optimal");
* :class:`~controllers.optimal.NonlinearMPC`: receding-horizon control on that model ("nmpc");
* :mod:`controllers.chain`: PD, feedback linearization and composite control of any chain (two, three links);
* :mod:`controllers.metrics`: the step-response metrics every comparison uses.

:func:`make_controller` builds any of them by short name for an env of any arm it applies to
(:mod:`controllers.registry`).
"""

from .base import Controller
from .chain import ChainComposite, ChainController, ChainFeedbackLinearization, ChainPD
from .composite import CompositeControl
from .feedback_linearization import FeedbackLinearization
from .gains import gains_from_first_mode
from .input_shaping import ShapedSlew, time_optimal_slew
from .lqr import dlqr, lqr, sampled_lqr
from .metrics import step_metrics
from .one_link import OneLinkController
from .optimal.nmpc import NonlinearMPC
from .optimal.tracking import TimeOptimalTracking
from .pd import PDController
from .registry import CONTROLLERS, REGISTRY, arm_of, make_controller

__all__ = [
    "Controller",
    "OneLinkController",
    "ChainController",
    "ChainPD",
    "ChainFeedbackLinearization",
    "ChainComposite",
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
    "REGISTRY",
    "arm_of",
    "make_controller",
]

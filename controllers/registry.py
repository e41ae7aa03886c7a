"""One registry of the classical controllers, for every arm: ``make_controller(name, env)``.

A controller's short name (``pd``, ``fl``, ``composite``, ``zv``, ``zvd``, ``time_optimal``,
``nmpc``) names one control law; each arm it applies to has its implementation:

=============  ===========================================  ==========================================
name           one-link arm (FlexArm-v0 and its variants)   any chain (FlexArm2-v0, FlexArm3-v0, ...)
=============  ===========================================  ==========================================
pd             :class:`~controllers.pd.PDController`        :class:`~controllers.chain.ChainPD`
fl             :class:`~controllers.FeedbackLinearization`  :class:`~controllers.chain.ChainFeedbackLinearization`
composite      :class:`~controllers.CompositeControl`       :class:`~controllers.chain.ChainComposite`
zv, zvd        :class:`~controllers.ShapedSlew`             -
time_optimal   :class:`~controllers.optimal.TimeOptimalTracking`  -
nmpc           :class:`~controllers.optimal.NonlinearMPC`   -
=============  ===========================================  ==========================================

The arm of an env is read from its configuration's parameters (:func:`arm_of`: an
:class:`~flexarm_env.model.ArmParameters` or a :class:`~flexarm_env.model.chain.ChainParameters`),
never from the env's class, so this layer does not import the envs.
"""

from __future__ import annotations

from flexarm_env.model import ArmParameters
from flexarm_env.model.chain import ChainParameters

from .chain import ChainComposite, ChainFeedbackLinearization, ChainPD
from .composite import CompositeControl
from .feedback_linearization import FeedbackLinearization
from .input_shaping import ShapedSlew
from .optimal.nmpc import NonlinearMPC
from .optimal.tracking import TimeOptimalTracking
from .pd import PDController

__all__ = ["ARMS", "REGISTRY", "CONTROLLERS", "arm_of", "make_controller", "controllers_for"]

#: The arms, by the type of their parameters.
ARMS = {"one-link": ArmParameters, "chain": ChainParameters}


def _shaped(shaper: str):
    def factory(env=None, **kwargs):
        return ShapedSlew(shaper=shaper, **kwargs) if env is None else ShapedSlew.for_env(env, shaper=shaper, **kwargs)

    return factory


#: name -> {arm: the controller's class (or factory)}.
REGISTRY = {
    "fl": {"one-link": FeedbackLinearization, "chain": ChainFeedbackLinearization},
    "composite": {"one-link": CompositeControl, "chain": ChainComposite},
    "pd": {"one-link": PDController, "chain": ChainPD},
    "zv": {"one-link": _shaped("ZV")},
    "zvd": {"one-link": _shaped("ZVD")},
    "time_optimal": {"one-link": TimeOptimalTracking},
    "nmpc": {"one-link": NonlinearMPC},
}
#: The one-link arm's controllers by name (what ``make_controller(name)`` without an env builds).
CONTROLLERS = {name: arms["one-link"] for name, arms in REGISTRY.items()}


def arm_of(env) -> str:
    """The arm (a key of :data:`ARMS`) of a flexarm ``env``, wrapped or not."""
    config = getattr(getattr(env, "unwrapped", env), "config", None)
    params = getattr(config, "params", None)
    for arm, kind in ARMS.items():
        if isinstance(params, kind):
            return arm
    raise ValueError(f"{env!r} is not a flexarm env (no configuration with the parameters of a known arm)")


def controllers_for(arm: str) -> list[str]:
    """The names of the controllers that apply to ``arm``."""
    return [name for name, arms in REGISTRY.items() if arm in arms]


def make_controller(name: str, env=None, **kwargs):
    """The controller ``name`` for ``env``'s arm, task and observation (see the module docstring);
    without ``env``, the one-link arm's, from ``kwargs``.

    Raises ``ValueError`` for an unknown name, or a controller that does not apply to the env's
    arm (naming the arms it applies to). The optimal-control ones need CasADi
    (``pip install 'flexarm[optimal]'``) and solve (and cache) their plan on first use.
    """
    if name not in REGISTRY:
        raise ValueError(f"unknown controller {name!r}; choose from {sorted(REGISTRY)}")
    if env is None:
        factory = REGISTRY[name]["one-link"]
        return factory(**kwargs)
    arm = arm_of(env)
    if arm not in REGISTRY[name]:
        raise ValueError(f"controller {name!r} applies to the {' and '.join(REGISTRY[name])} arm, not to the {arm} "
                         f"arm of {getattr(getattr(env, 'spec', None), 'id', None) or env!r}; the {arm} arm's "
                         f"controllers are {controllers_for(arm)}")
    factory = REGISTRY[name][arm]
    return factory.for_env(env, **kwargs) if isinstance(factory, type) else factory(env, **kwargs)

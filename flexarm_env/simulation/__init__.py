"""Simulation of assembled multibody systems, in layers (each imports only those below it).

=========================  ==============================================================
``integrators``            one step of an index-3 mechanical DAE: Newmark, HHT-alpha,
                           generalized-alpha (generic: they know nothing about arms)
``simulator``              :class:`MBDSimulator`: the state of one assembled system and
                           its compiled fixed-step loop, the input held over each call
``arm``                    the one-link arm as a physics object with named read-outs, in
                           either formulation (:class:`MBDArm`, :class:`LagrangeArm`)
``layout``                 the simulator's public face: :class:`StateLayout` of its state
                           vector, status codes, :class:`StepSettings`
``batch``                  many copies of one system, for a compiled loop of the caller's
``run``                    :func:`simulate`: a whole run to ``t_final`` with a torque law,
                           recorded every step
=========================  ==============================================================

Everything a user or an upper layer (the environments, the controllers) needs is
importable from here.
"""

from .arm import ODE_METHODS, ArmCoordinates, ArmState, LagrangeArm, MBDArm, make_arm
from .integrators import GeneralizedAlpha, generalized_alpha, hht, make_integrator, newmark
from .layout import BAD_INPUT, OK, STATUS_MESSAGES, StateLayout, StateViews, StepSettings
from .run import SimulationResult, simulate
from .simulator import MBDSimulator

__all__ = [
    "ArmCoordinates",
    "ArmState",
    "BAD_INPUT",
    "OK",
    "StateLayout",
    "StateViews",
    "StepSettings",
    "GeneralizedAlpha",
    "LagrangeArm",
    "MBDArm",
    "MBDSimulator",
    "ODE_METHODS",
    "STATUS_MESSAGES",
    "SimulationResult",
    "generalized_alpha",
    "hht",
    "make_arm",
    "make_integrator",
    "newmark",
    "simulate",
]

"""The accepted ranges of an arm's physical parameters, and the most assumed modes per link.

The arm descriptions (:mod:`flexarm_env.model.arms`, :mod:`flexarm_env.model.chain`) check
their numbers against them.
"""

from __future__ import annotations

__all__ = ["MAX_MODES", "PARAMETER_RANGES"]

#: Largest number of assumed modes the model accepts.
MAX_MODES = 8

#: Accepted range of each physical parameter, (low, high, unit), bounds included. Wide
#: enough for any arm from a micro-cantilever to a space manipulator (the Canadarm2: 17 m,
#: 1.8 t, payloads of 116 t), narrow enough that the assembled matrices, the natural
#: frequencies and the observation scales stay far from float64 over- and underflow.
PARAMETER_RANGES = {
    "beam_mass": (1e-6, 1e6, "kg"),  # 1 mg (a micro-cantilever) to a 1000 t boom
    "length": (1e-3, 100.0, "m"),  # 1 mm to a 100 m boom
    "flexural_rigidity": (1e-6, 1e12, "N m^2"),  # a 0.1 mm polymer strip to a bridge girder (1 m steel I: 2e9)
    "payload_mass": (0.0, 1e6, "kg"),  # none to 1000 t
    "payload_inertia": (0.0, 1e8, "kg m^2"),  # none to 1000 t at a 10 m radius of gyration
    "hub_inertia": (0.0, 1e8, "kg m^2"),  # as the payload
    "damping_ratio": (0.0, 10.0, ""),  # ten times critical: no structure is damped more
}

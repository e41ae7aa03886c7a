"""Time integrators for index-3 mechanical DAEs (generic: they know nothing about arms)."""

from .generalized_alpha import (
    STATUS_MESSAGES,
    GeneralizedAlpha,
    consistent_state,
    generalized_alpha,
    hht,
    newmark,
    newton_step,
)

__all__ = [
    "GeneralizedAlpha",
    "newmark",
    "hht",
    "generalized_alpha",
    "newton_step",
    "consistent_state",
    "STATUS_MESSAGES",
    "make_integrator",
]


def make_integrator(spec) -> GeneralizedAlpha:
    """``"newmark"``, ``"hht"``, ``"generalized-alpha"`` (defaults) or a GeneralizedAlpha."""
    if isinstance(spec, GeneralizedAlpha):
        return spec
    table = {"newmark": newmark, "hht": hht, "generalized-alpha": generalized_alpha, "genalpha": generalized_alpha}
    if not isinstance(spec, str) or spec.lower() not in table:
        raise ValueError(
            f"unknown integrator {spec!r}; use 'newmark', 'hht', 'generalized-alpha' or a GeneralizedAlpha"
        )
    return table[spec.lower()]()

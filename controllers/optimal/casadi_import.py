"""CasADi, imported on first use: the optimal-control baselines need the ``optimal`` extra."""

from __future__ import annotations

__all__ = ["casadi", "MISSING_CASADI"]

MISSING_CASADI = ("the optimal-control baselines need CasADi: pip install 'flexarm[optimal]' "
                  "(or pip install casadi)")


def casadi():
    """The ``casadi`` module, or ImportError saying how to install it."""
    try:
        import casadi as ca
    except ImportError as e:  # pragma: no cover - the test extras install it
        raise ImportError(MISSING_CASADI) from e
    return ca

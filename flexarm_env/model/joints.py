"""Joints of a planar multibody system: revolute and weld, body to ground or body to body.

A joint point is given in the body frame of each side: ``(x, y)`` for a rigid body (frame
at its centre of mass) or the ground, and ``x`` along the axis (or ``(x, 0)``) for a
:class:`~flexarm_env.model.bodies.FlexibleBeam`.

Constraint equations (:math:`r_P = R + A(\\theta)\\,\\bar u_P(q_f)`, slope :math:`\\psi_P`):

* revolute: :math:`r_{P,\\mathrm{parent}} - r_{P,\\mathrm{child}} = 0` (2 rows);
* weld: the revolute rows plus
  :math:`(\\theta_c + \\psi_c^T q_{f,c}) - (\\theta_p + \\psi_p^T q_{f,p}) - \\alpha_0 = 0`;
* driving constraint on a revolute joint (the paper's time-dependent
  :math:`\\varphi(q, t)`): :math:`\\theta_{\\mathrm{rel}}(q) - \\theta_d(t) = 0`.

An actuated revolute joint applies its torque ``+tau`` to the child and ``-tau`` to the
parent, at the cross-sections it connects.
"""

from __future__ import annotations

import dataclasses
import numbers

from ..validation import real

__all__ = ["GROUND", "Revolute", "Weld"]

#: Name of the ground (the inertial frame) in joint definitions.
GROUND = "ground"


def _point(value, joint: str, side: str) -> tuple[float, float]:
    """A point [m]: a number x (on the body's axis) or an (x, y) pair of numbers."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return (real(f"joint {joint!r}: {side}", value), 0.0)
    try:
        if isinstance(value, (str, bytes)) or len(value) != 2:
            raise TypeError
        return tuple(real(f"joint {joint!r}: {side}[{k}]", v) for k, v in enumerate(value))
    except TypeError:
        raise ValueError(f"joint {joint!r}: {side} must be a number or an (x, y) pair, got {value!r}") from None


@dataclasses.dataclass(frozen=True)
class Revolute:
    """A pin between ``parent`` (a body name or :data:`GROUND`) and ``child``."""

    name: str
    parent: str
    child: str
    parent_point: object = (0.0, 0.0)
    child_point: object = (0.0, 0.0)
    actuated: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "parent_point", _point(self.parent_point, self.name, "parent_point"))
        object.__setattr__(self, "child_point", _point(self.child_point, self.name, "child_point"))
        if self.child == GROUND:
            raise ValueError(f"joint {self.name!r}: the child cannot be the ground")
        if self.parent == self.child:
            raise ValueError(f"joint {self.name!r}: parent and child are the same body {self.child!r}")


@dataclasses.dataclass(frozen=True)
class Weld:
    """A rigid connection: the child's frame turns with the parent's cross-section, offset ``angle``."""

    name: str
    parent: str
    child: str
    parent_point: object = (0.0, 0.0)
    child_point: object = (0.0, 0.0)
    angle: float = 0.0  # [rad]

    def __post_init__(self) -> None:
        Revolute.__post_init__(self)  # same point and name checks
        object.__setattr__(self, "angle", real(f"joint {self.name!r}: angle", self.angle))

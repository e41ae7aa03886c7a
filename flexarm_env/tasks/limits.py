"""The ranges of the arguments every task shares (both FlexArm-v0 and FlexArm2-v0 check them)."""

from __future__ import annotations

__all__ = ["TORQUE_RANGE"]

#: max_torque [N m]: a micro-actuator to beyond the largest electric joint drives (1e5 N m).
TORQUE_RANGE = (1e-6, 1e6)

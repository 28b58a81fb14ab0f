"""Robot drivers: the contract (``drivers.base``), the registry (``drivers.registry``),
the delta robot over serial (``drivers.delta``), its firmware emulator
(``drivers.emulator``) and the PyBullet stand-in (``drivers.sim``). The console picks
one by name with :func:`open_driver`.
"""

from __future__ import annotations

from drivers.base import (
    Driver,
    DriverError,
    GoalCheck,
    Gripper,
    GripperState,
    NotSupportedError,
    Step,
    StepReport,
    StepStatus,
)
from drivers.registry import ENTRY_POINT_GROUP, DriverEntry, all_drivers, driver_names, open_driver

__all__ = [
    "all_drivers",
    "ENTRY_POINT_GROUP",
    "Driver",
    "DriverEntry",
    "DriverError",
    "GoalCheck",
    "Gripper",
    "GripperState",
    "NotSupportedError",
    "Step",
    "StepReport",
    "StepStatus",
    "driver_names",
    "open_driver",
]

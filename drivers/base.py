"""The driver protocol every robot implements (delta over serial, PyBullet stand-in).

Modelled on python-can's interface / virtual-bus split: the console only ever
sees :class:`Driver`; concrete drivers live in their own modules and are
chosen by name (:func:`drivers.open_driver`).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol, runtime_checkable


class StepStatus(str, Enum):  # noqa: UP042 (str() stays "StepStatus.DONE" as before)
    PENDING = "pending"
    RUNNING = "running"
    DONE = "done"
    INTERRUPTED = "interrupted"
    FAILED = "failed"


@dataclass(frozen=True)
class Step:
    """One pick-and-place, in table coordinates (metres, ``z`` up from the table top).

    ``pick`` / ``place`` are the XY points; ``pick_z`` is the grasp height of the
    picked object (its stack rides along), ``place_z`` the height of the surface it
    is put on (0 for the table, the base's support height for a stack action);
    ``travel_z`` clears the tallest thing on the table.
    """

    index: int
    object: str
    kind: str  # "move" | "stack"
    pick: tuple[float, float]
    place: tuple[float, float]
    pick_z: float
    place_z: float
    travel_z: float
    carried: tuple[str, ...] = ()  # objects riding on the picked one
    on: str | None = None
    speed: float = 0.2  # m/s
    description: str = ""
    pick_base_z: float = 0.0  # height of the picked object's bottom (0 on the table)
    grip_width: float = 0.0  # m, the picked object's width across the fingers
    approach_speed: float = 0.05  # m/s for the last centimetres down and the first up

    @property
    def grasp_offset(self) -> float:
        """How far above its own bottom the gripper holds the picked object."""
        return self.pick_z - self.pick_base_z


@dataclass
class StepReport:
    step: int
    status: StepStatus
    message: str = ""
    seconds: float = 0.0
    position: tuple[float, float, float] | None = None  # table frame, where the arm ended
    exchanges: list[tuple[str, str]] = field(default_factory=list)  # (sent, reply) pairs


class DriverError(RuntimeError):
    """A driver could not do what was asked; the message says what and why."""


@runtime_checkable
class Driver(Protocol):
    name: str

    def connect(self) -> None: ...

    def home(self) -> None: ...

    def execute(self, step: Step, cancel: threading.Event | None = None) -> StepReport: ...

    def stop(self) -> None:
        """Stop at once; safe from any thread."""

    def close(self) -> None: ...

    def position(self) -> tuple[float, float, float] | None: ...

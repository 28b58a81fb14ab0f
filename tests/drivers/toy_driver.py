"""A third-party driver as small as the contract allows (only the abstract methods), used
to test the ``dbrp.drivers`` entry-point group and the base class's documented defaults."""

from __future__ import annotations

import threading

from drivers.base import Driver, Step, StepReport, StepStatus


class ToyDriver(Driver):
    """A toy robot that reports every step done."""

    name = "toy"

    def __init__(self, reach: float = 1.0) -> None:
        self.reach = reach
        self.connected = False
        self.closed = 0
        self.steps: list[int] = []

    def connect(self) -> None:
        self.connected = True

    def home(self) -> None:
        pass

    def execute(self, step: Step, cancel: threading.Event | None = None) -> StepReport:
        self.steps.append(step.index)
        return StepReport(step.index, StepStatus.DONE, position=(*step.place, 0.1))

    def stop(self) -> None:
        pass

    def close(self) -> None:
        self.closed += 1

    def position(self) -> tuple[float, float, float] | None:
        return None


class NotADriver:
    """Registered by mistake: not a Driver subclass."""

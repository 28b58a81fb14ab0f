"""Test double for the robot: implements the ``drivers.base.Driver`` protocol, moves
nothing, answers each step after ``step_seconds`` unless cancelled. Not product code."""

from __future__ import annotations

import threading
import time

from drivers.base import DriverError, Step, StepReport, StepStatus


class FakeDriver:
    name = "fake"

    def __init__(self, step_seconds: float = 0.0, fail_at: set[int] | None = None) -> None:
        self.step_seconds = step_seconds
        self.fail_at = set(fail_at or ())
        self.connected = False
        self.executed: list[int] = []  # step indices reported done, in order
        self.started = threading.Event()  # set when a step begins (tests wait on it)
        self.stops = 0
        self._pos = (0.5, 0.5, 0.2)
        self._stop = threading.Event()

    def connect(self) -> None:
        self.connected = True

    def home(self) -> None:
        if not self.connected:
            raise DriverError("not connected")
        self._pos = (0.5, 0.5, 0.2)

    def execute(self, step: Step, cancel: threading.Event | None = None) -> StepReport:
        self._stop.clear()
        self.started.set()
        t0 = time.monotonic()
        sent = f"G1 X{step.pick[0]:.3f} Y{step.pick[1]:.3f}"
        while time.monotonic() - t0 < self.step_seconds:
            if self._stop.is_set() or (cancel is not None and cancel.is_set()):
                self.started.clear()
                return StepReport(step.index, StepStatus.INTERRUPTED, "stopped by the operator",
                                  time.monotonic() - t0, self._pos, [(sent, "ok"), ("M112", "stopped")])
            time.sleep(0.005)
        self.started.clear()
        if step.index in self.fail_at:
            self.fail_at.discard(step.index)
            return StepReport(step.index, StepStatus.FAILED, "gripper lost the object",
                              time.monotonic() - t0, self._pos, [(sent, "error: grip")])
        self._pos = (step.place[0], step.place[1], step.travel_z)
        self.executed.append(step.index)
        return StepReport(step.index, StepStatus.DONE, "", time.monotonic() - t0, self._pos,
                          [(sent, "ok"), (f"G1 X{step.place[0]:.3f} Y{step.place[1]:.3f}", "ok")])

    def stop(self) -> None:
        self.stops += 1
        self._stop.set()

    def close(self) -> None:
        self.connected = False

    def position(self):
        return self._pos

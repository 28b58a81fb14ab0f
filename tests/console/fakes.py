"""Test doubles for the robot: subclasses of ``drivers.base.Driver`` that move
nothing, answer each step after ``step_seconds`` unless cancelled; and the stand-in with
a hand that moves an object after a step (:class:`NudgedStandIn`). Not product code."""

from __future__ import annotations

import threading
import time

import pybullet as p

from drivers.base import Driver, DriverError, Gripper, GripperState, Step, StepReport, StepStatus
from drivers.sim import SimDriver


class FakeDriver(Driver):
    name = "fake"

    def __init__(
        self, step_seconds: float = 0.0, fail_at: set[int] | None = None, hold_on_stop: bool = False
    ) -> None:
        self.step_seconds = step_seconds
        self.fail_at = set(fail_at or ())
        self.hold_on_stop = hold_on_stop  # a stop mid-step leaves the object in the gripper
        self.holding: str | None = None
        self.releases = 0
        self.closes = 0
        self.position_threads: list[int] = []  # which threads asked for the position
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
                if self.hold_on_stop:
                    self.holding = step.object
                return StepReport(
                    step.index,
                    StepStatus.INTERRUPTED,
                    "stopped by the operator",
                    time.monotonic() - t0,
                    self._pos,
                    [(sent, "ok"), ("M112", "stopped")],
                )
            time.sleep(0.005)
        self.started.clear()
        if step.index in self.fail_at:
            self.fail_at.discard(step.index)
            return StepReport(
                step.index,
                StepStatus.FAILED,
                "gripper lost the object",
                time.monotonic() - t0,
                self._pos,
                [(sent, "error: grip")],
            )
        self._pos = (step.place[0], step.place[1], step.travel_z)
        self.executed.append(step.index)
        return StepReport(
            step.index,
            StepStatus.DONE,
            "",
            time.monotonic() - t0,
            self._pos,
            [(sent, "ok"), (f"G1 X{step.place[0]:.3f} Y{step.place[1]:.3f}", "ok")],
        )

    def stop(self) -> None:
        self.stops += 1
        self._stop.set()

    def close(self) -> None:
        self.closes += 1
        self.connected = False

    def gripper(self) -> Gripper:
        if self.holding is not None:
            return Gripper(GripperState.CLOSED, self.holding)
        return Gripper(GripperState.OPEN)

    def release(self) -> None:
        self.releases += 1
        self.holding = None

    def position(self):
        self.position_threads.append(threading.get_ident())
        return self._pos


class FailingConnectDriver(FakeDriver):
    """A robot whose port cannot be opened."""

    def connect(self) -> None:
        raise DriverError("cannot open /dev/ttyUSB9: no such device")


class ReachDriver(FakeDriver):
    """Checks plans against the bundled delta profile's workspace, as the real drivers do."""

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        from drivers.profile import load_profile

        self.profile = load_profile(None)
        self.checked: list[int] = []  # number of steps in each checked plan

    def check_steps(self, steps: list[Step]) -> None:
        from drivers.workspace import check_steps

        self.checked.append(len(steps))
        check_steps(steps, self.profile)


def nudge(robot, oid: str, dx: float, dy: float = 0.0) -> tuple[float, float]:
    """Move ``oid`` on the stand-in's table by hand (``dx``, ``dy`` m) and let it come to
    rest; returns where its footprint centre stood before."""
    body = robot.bodies[oid]
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=robot.client)
    new = (pos[0] + dx, pos[1] + dy, pos[2])
    p.resetBasePositionAndOrientation(body, new, orn, physicsClientId=robot.client)
    robot.settle(0.3)
    return (pos[0], pos[1])


class NudgedStandIn(SimDriver):
    """The stand-in, except that after step ``after`` someone moves ``oid`` by
    (``dx``, ``dy``) m."""

    def __init__(
        self, scene, after: int = 0, oid: str = "box-1", dx: float = -0.12, dy: float = 0.0
    ) -> None:
        super().__init__(scene)
        self.after, self.oid, self.dx, self.dy = after, oid, dx, dy
        self.nudged = False
        self.before: tuple[float, float] | None = None  # where ``oid`` stood before it
        self.closed_at: tuple[float, float] | None = None  # where it stood at the close

    def execute(self, step, cancel=None):
        report = super().execute(step, cancel)
        if step.index == self.after and report.status is StepStatus.DONE and not self.nudged:
            self.before = nudge(self, self.oid, self.dx, self.dy)
            self.nudged = True
        return report

    def close(self) -> None:
        if p.isConnected(self.client):
            pos, _ = p.getBasePositionAndOrientation(
                self.bodies[self.oid], physicsClientId=self.client
            )
            self.closed_at = (pos[0], pos[1])
        super().close()

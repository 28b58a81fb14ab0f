"""The delta robot over a serial line (``DeltaSerialDriver``).

Each step's motion program (``drivers.program``) is rendered in the profile's dialect
and sent one command at a time over a :class:`~drivers.link.GcodeLink`. Before a step
runs, its points and segments are checked against the workspace; nothing is sent for
an unreachable step. :meth:`stop` writes the quick stop out of band from any thread;
the step in flight then reports ``INTERRUPTED``. A step is ``DONE`` only when the
firmware has acknowledged its last command (a final wait-for-motion).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace

from drivers import gcode
from drivers.base import Driver, DriverError, Gripper, GripperState, Step, StepReport, StepStatus
from drivers.link import FirmwareError, GcodeLink, LineCallback, LinkError, PortLost
from drivers.profile import RobotProfile, load_profile
from drivers.program import Op, step_program
from drivers.workspace import WorkspaceError, check_steps


@dataclass
class DriverState:
    """What the driver knows about the robot right now (never guessed)."""

    connected: bool = False
    homed: bool = False
    gripper: str = "unknown"  # "open" | "closed" | "unknown"
    holding: str | None = None
    position: tuple[float, float, float] | None = None  # table frame, last read back
    position_ok: bool = False  # True when the firmware reported it and nothing has moved since
    stopped: bool = False
    halted: bool = False
    last_error: str = ""

    def describe(self) -> str:
        pos = (
            "unknown"
            if self.position is None
            else "(" + ", ".join(f"{v:.3f}" for v in self.position) + ") m"
        )
        if self.position is not None and not self.position_ok:
            pos = f"{pos} when last read, unconfirmed since"
        bits = [
            ("connected" if self.connected else "disconnected"),
            ("homed" if self.homed else "not homed"),
            f"gripper {self.gripper}",
            f"holding {self.holding}" if self.holding else "holding nothing",
            f"at {pos}",
        ]
        if self.halted:
            bits.append("HALTED (emergency stop)")
        elif self.stopped:
            bits.append("stopped")
        return ", ".join(bits)


class DeltaSerialDriver(Driver):
    """The delta robot over a serial link (G-code)."""

    name = "serial"
    profile: RobotProfile  # always loaded (the bundled one by default)

    def __init__(
        self,
        port_url: str | None = None,
        profile: RobotProfile | str | None = None,
        on_line: LineCallback | None = None,
    ) -> None:
        self.profile = profile if isinstance(profile, RobotProfile) else load_profile(profile)
        self.port_url = port_url or self.profile.port_url
        self.on_line = on_line
        self.state = DriverState()
        self.link: GcodeLink | None = None
        self._stop = threading.Event()
        self._busy = threading.Lock()
        self._gripper_before: tuple[str, str | None] | None = None

    # ------------------------------------------------------------------ lifecycle
    def connect(self) -> None:
        self.link = GcodeLink(self.port_url, self.profile.baud, self.profile.link, self.on_line)
        self.link.open()
        try:
            self.link.reset_numbering(self.profile.dialect.reset_line)
        except LinkError as exc:
            self.link.close()
            self.link = None
            raise DriverError(f"robot on {self.port_url} does not answer: {exc}") from None
        self.state.connected = True
        self.position()

    def _require(self) -> GcodeLink:
        if self.link is None or not self.state.connected:
            raise DriverError("the serial driver is not connected: call connect() first")
        if self.state.halted:
            raise DriverError(
                "the robot is halted by an emergency stop: reset the controller and reconnect"
            )
        return self.link

    def home(self) -> None:
        link = self._require()
        with self._busy:
            self._stop.clear()
            self.state.stopped = False
            try:
                link.command(self.profile.dialect.home, timeout=self.profile.link.home_timeout)
                link.command(
                    self.profile.dialect.render("release", angle=self.profile.gripper.open_angle)
                )
                link.command(self.profile.dialect.wait, timeout=self.profile.link.home_timeout)
            except LinkError as exc:
                self._note_failure(exc)
                raise DriverError(f"homing failed: {exc}") from None
            self.state.homed = True
            self.state.gripper = "open"
            self.state.holding = None
        self.position()

    def close(self) -> None:
        if self.link is not None:
            self.link.close()
        self.link = None
        self.state.connected = False

    def __enter__(self) -> DeltaSerialDriver:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ queries
    def position(self) -> tuple[float, float, float] | None:
        """Ask the firmware (M114); table frame metres. None when it cannot say."""
        link = self.link
        if link is None or not link.is_open or self.state.halted:
            return self.state.position
        try:
            reply = link.command(self.profile.dialect.position)
        except LinkError as exc:
            self._note_failure(exc)
            return self.state.position
        xyz = gcode.parse_position(reply.lines)
        if xyz is not None:
            tx, ty, tz = self.profile.calibration.to_table(*xyz)
            self.state.position = (round(tx, 5), round(ty, 5), round(tz, 5))
            self.state.position_ok = True
        return self.state.position

    def _robot_position(self) -> tuple[float, float, float]:
        if self.state.position is None:
            return self.profile.motion.home
        return self.profile.calibration.to_robot(*self.state.position)

    def check_steps(self, steps: list[Step]) -> None:
        """Raise :class:`WorkspaceError` naming the step and point if any part of the
        plan is out of reach (call before the first step; nothing is sent)."""
        check_steps(steps, self.profile, start=self._robot_position() if self.state.homed else None)

    # ------------------------------------------------------------------ stopping
    def stop(self) -> None:
        """Quick stop now, from any thread: written ahead of the command in flight."""
        self._stop.set()
        self.state.stopped = True
        link = self.link
        if link is not None and link.is_open:
            try:
                link.send_now(self.profile.dialect.quick_stop)
            except LinkError as exc:
                self._note_failure(exc)

    def emergency_stop(self) -> None:
        """Emergency stop (kills the firmware; it needs a reset before anything else)."""
        self._stop.set()
        self.state.stopped = True
        self.state.halted = True
        link = self.link
        if link is not None and link.is_open:
            try:
                link.send_now(self.profile.dialect.emergency_stop)
            except LinkError as exc:
                self._note_failure(exc)
            link.abort("emergency stop: the firmware is halted and answers nothing")

    def gripper(self) -> Gripper:
        """From the driver's known state: unknown after a grip or release cut short."""
        st = self.state
        if st.gripper == "closed":
            return Gripper(GripperState.CLOSED, st.holding)
        if st.gripper == "open":
            return Gripper(GripperState.OPEN)
        return Gripper(GripperState.UNKNOWN, st.holding)

    def release(self) -> None:
        """Open the gripper where the arm stands (after a stop with something held)."""
        link = self._require()
        with self._busy:
            link.command(
                self.profile.dialect.render("release", angle=self.profile.gripper.open_angle)
            )
            link.command(self.profile.dialect.wait)
            self.state.gripper, self.state.holding = "open", None

    # ------------------------------------------------------------------ execution
    def commands_for(self, op: Op) -> list[tuple[str, str | None]]:
        """The dialect lines of one motion op, each with what its acknowledgement means
        for the known state (``"moved"``, ``"closed"``, ``"open"`` or None)."""
        d, g, cal = self.profile.dialect, self.profile.gripper, self.profile.calibration
        if op.kind == "move":
            x, y, z = cal.to_robot(*op.target)
            return [(d.render("move", x=x, y=y, z=z, feed=op.speed * 60000.0), "moved")]
        if op.kind == "wait":
            return [(d.wait, None)]
        if op.kind == "grip":
            return [
                (d.render("grip", angle=g.close_angle), "closed"),
                (d.render("dwell", ms=g.dwell_ms), None),
            ]
        if op.kind == "release":
            return [
                (d.render("release", angle=g.open_angle), "open"),
                (d.render("dwell", ms=g.dwell_ms), None),
            ]
        raise DriverError(f"unknown motion op {op.kind!r}")

    def _note_failure(self, exc: Exception) -> None:
        self.state.last_error = str(exc)
        if isinstance(exc, PortLost):
            self.state.connected = False

    def execute(self, step: Step, cancel: threading.Event | None = None) -> StepReport:
        t0 = time.monotonic()
        report = StepReport(step=step.index, status=StepStatus.RUNNING)
        try:
            link = self._require()
        except DriverError as exc:
            return replace(report, status=StepStatus.FAILED, message=str(exc))
        if not self.state.homed:
            return replace(
                report,
                status=StepStatus.FAILED,
                message="the robot is not homed: call home() first",
            )
        try:
            check_steps([step], self.profile, start=self._robot_position())
        except WorkspaceError as exc:
            return replace(
                report,
                status=StepStatus.FAILED,
                message=f"not sent: {exc}",
                position=self.state.position,
            )
        with self._busy:
            self._stop.clear()
            self.state.stopped = False
            ops = step_program(step, self.profile.motion)
            total = sum(len(self.commands_for(op)) for op in ops)
            sent = 0
            outcome, message = StepStatus.DONE, f"{step.description or step.object}: done"
            try:
                for op in ops:
                    for cmd, effect in self.commands_for(op):
                        if self._stop.is_set():
                            raise _Interrupted(f"stopped before command {sent + 1} of {total}")
                        if cancel is not None and cancel.is_set():
                            raise _Interrupted(f"cancelled before command {sent + 1} of {total}")
                        self._before(effect)
                        reply = link.command(cmd)
                        sent += 1
                        report.exchanges.append((gcode.frame(reply.n, cmd), reply.text))
                        self._after(effect, step)
                    if self._stop.is_set():
                        raise _Interrupted(f"stopped during command {sent} of {total} ({op.label})")
            except _Interrupted as exc:
                outcome, message = StepStatus.INTERRUPTED, str(exc)
            except FirmwareError as exc:
                outcome, message = StepStatus.FAILED, f"command {sent + 1} of {total}: {exc}"
                self._note_failure(exc)
                if self.state.gripper == "unknown" and self._gripper_before is not None:
                    # refused, so not done: the gripper is as it was
                    self.state.gripper, self.state.holding = self._gripper_before
            except LinkError as exc:
                self._note_failure(exc)
                if self._stop.is_set():  # the stop itself ended the command (emergency stop)
                    outcome, message = (
                        StepStatus.INTERRUPTED,
                        f"stopped during command {sent + 1} of {total}: {exc}",
                    )
                else:
                    outcome, message = StepStatus.FAILED, f"command {sent + 1} of {total}: {exc}"
            if outcome is StepStatus.DONE and self._stop.is_set():
                outcome, message = (
                    StepStatus.INTERRUPTED,
                    "stopped as the last command was acknowledged",
                )
        pos = self.position()
        if outcome is not StepStatus.DONE:
            message += f"; state: {self.state.describe()}"
        return replace(
            report, status=outcome, message=message, seconds=time.monotonic() - t0, position=pos
        )

    def _before(self, effect: str | None) -> None:
        """Until its ack arrives, a command's effect is not known to have happened or not."""
        if effect == "moved":
            self.state.position_ok = False
        elif effect in ("open", "closed"):
            self._gripper_before = (self.state.gripper, self.state.holding)
            self.state.gripper = "unknown"

    def _after(self, effect: str | None, step: Step) -> None:
        """The firmware acknowledged a command: record what that means."""
        if effect == "closed":
            self.state.gripper, self.state.holding = "closed", step.object
        elif effect == "open":
            self.state.gripper, self.state.holding = "open", None


class _Interrupted(Exception):
    pass


class EmulatedDeltaDriver(DeltaSerialDriver):
    """A ``DeltaSerialDriver`` on a firmware emulator it starts itself (on a pty) and
    stops on :meth:`close`: the "emulator" driver of the console."""

    name = "emulator"

    def __init__(
        self,
        profile: RobotProfile | str | None = None,
        on_line: LineCallback | None = None,
        faults=None,
        time_scale: float = 0.2,
        busy_interval: float = 0.5,
        port_url: str | None = None,
    ) -> None:
        """``port_url`` is accepted and ignored: the emulator makes its own port."""
        from drivers.emulator_io import start_emulator

        prof = profile if isinstance(profile, RobotProfile) else load_profile(profile)
        self.emulator = start_emulator(
            prof, faults, time_scale=time_scale, busy_interval=busy_interval
        )
        super().__init__(self.emulator.url, prof, on_line)

    def close(self) -> None:
        super().close()
        self.emulator.stop()

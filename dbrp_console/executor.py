"""The robot side of a session: connect and home, the step state machine (pending ->
running -> done / interrupted / failed, then retry or skip), abort and pause, and the
gripper's release. Thread-safe where the UI needs it: ``abort`` from the UI thread
while ``execute_next`` runs in a worker; one lock guards every change of step state.

It calls only what :class:`drivers.base.Driver` declares (``docs/architecture.md``).
"""

from __future__ import annotations

import contextlib
import threading
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Protocol

from dbrp_console.model import SessionError, SessionState, StepState, holding_message
from drivers.base import (
    Driver,
    DriverError,
    GripperState,
    NotSupportedError,
    Step,
    StepReport,
    StepStatus,
)
from planning.validate import PlanError, replay

if TYPE_CHECKING:
    from dbrp_console.closedloop import ClosedLoop
    from dbrp_console.recording import Recorder


class Host(Protocol):
    """What the executor needs from the session that owns it."""

    state: SessionState
    recorder: Recorder
    loop: ClosedLoop  # the closed loop's look after each step

    def save(self) -> None: ...

    def decide(self, text: str, **data: object) -> None: ...

    def emit(self, kind: str, **data: object) -> None: ...


_ENDS = (StepStatus.DONE, StepStatus.INTERRUPTED, StepStatus.FAILED)


class Executor:
    def __init__(self, host: Host) -> None:
        self.host = host
        self.driver: Driver | None = None
        self.robot_state = "not connected"
        self.robot_position: tuple[float, float, float] | None = None  # last reported
        self.running: StepState | None = None
        self.in_run = False  # run_all is going (between steps too)
        self.paused_run = False  # run_all stopped for a pause (a resume starts it again)
        self.replanning = False
        self.extra: str | None = None  # a move outside the plan is running (the settle pass)
        self.lock = threading.RLock()
        self._cancel = threading.Event()
        self._pause = threading.Event()

    @property
    def state(self) -> SessionState:
        return self.host.state

    # ------------------------------------------------------------ connect

    def attach(self, driver: Driver) -> None:
        """Connect and home the robot (the driver is built by the caller). On failure the
        driver is closed and the session stays unconnected: connect again."""
        rec = self.host.recorder
        self.driver = driver  # set now so that an abort can stop the homing
        try:
            driver.connect()
            self.robot_state = "connected"
            rec.event("sent", "connect", driver=driver.name)
            driver.home()
            self.robot_state = "homed"
            pos = driver.position()
        except Exception as exc:  # noqa: BLE001 - any failure must leave a retryable session
            self.driver = None
            why = str(exc) if isinstance(exc, DriverError) else f"{type(exc).__name__}: {exc}"
            self.robot_state = f"error: {why}"
            rec.event("reply", f"driver error: {why}", level="ERROR")
            with contextlib.suppress(Exception):  # the connect error is what the operator needs
                driver.close()
            raise SessionError(f"driver {driver.name}: {why}") from None
        self.robot_position = pos
        rec.event("reply", "homed", position=pos)
        if pos is not None:
            rec.position(pos)

    def detach(self) -> None:
        """Close the driver; a failure is reported, never raised (the session is kept)."""
        if self.driver is None:
            return
        try:
            self.driver.close()
        except Exception as exc:  # noqa: BLE001 - a closing driver must not lose the session
            self.host.emit("error", message=f"closing the driver: {exc}")
        self.driver = None

    # ------------------------------------------------------------ guards

    def refuse_busy(self) -> None:
        if self.running is not None:
            raise SessionError(
                f"a step is running (step {self.state.step_number(self.running)}): wait for it "
                "or abort it"
            )
        if self.replanning:
            raise SessionError("a replan is running: wait for it to finish")
        if self.extra is not None:
            raise SessionError(f"{self.extra} is running: wait for it or abort it")

    def held_object(self) -> str | None:
        """What the driver says its gripper holds: an object id, ``"?"`` when the
        gripper's state is unknown, None when empty (or the driver cannot say)."""
        if self.driver is None:
            return None
        g = self.driver.gripper()
        if g.state in (GripperState.CLOSED, GripperState.UNKNOWN):
            return g.holding or "?"
        return None

    # ------------------------------------------------------------ the state machine

    def _driver_step(self, st: StepState) -> Step:
        from drivers.steps import plan_to_steps

        seg = self.state.segment
        assert seg is not None  # the caller found a current step
        done = self.state.done_actions(seg)
        try:
            replay(seg.scene, done + [st.action], require_goal=False)
        except PlanError as exc:
            raise SessionError(
                f"step {self.state.step_number(st)} ({st.describe(seg.scene)}) is not possible "
                f"from the believed arrangement: {exc.reason}; replan"
            ) from None
        steps = plan_to_steps(seg.scene, done + [st.action])
        return replace(steps[-1], index=st.index)

    def _start(self) -> tuple[StepState, Step, Driver]:
        with self.lock:
            drv = self.driver
            if drv is None:
                raise SessionError("no robot connected")
            st = self.state.current_step()
            if st is None:
                raise SessionError("every step is done")
            if st.status.stuck:
                raise SessionError(
                    f"step {self.state.step_number(st)} {st.status.value}: retry it, skip it or "
                    "replan"
                )
            self.refuse_busy()
            if self.state.mismatch:
                raise SessionError(
                    "the camera saw the table differ from the believed arrangement: replan "
                    "from what it sees, or accept the belief and go on"
                )
            held = self.held_object()
            if held is not None:
                raise SessionError(holding_message(held, st.index + 1))
            step = self._driver_step(st)
            st.status = StepStatus.RUNNING
            st.attempts += 1
            self.running = st
            self.robot_state = f"moving (step {self.state.step_number(st)})"
            self.host.save()
        return st, step, drv

    def execute_next(self) -> StepState:
        """Execute the current step (blocking; call from a worker). A failed or
        interrupted step must be retried, skipped or replanned first."""
        st, step, drv = self._start()
        rec, seg = self.host.recorder, self.state.segment
        assert seg is not None
        rec.set_step(self.state.step_number(st))
        rec.event(
            "sent",
            f"step {self.state.step_number(st)}: {step.description or st.describe(seg.scene)}",
            pick=step.pick,
            place=step.place,
            object=step.object,
            action=step.kind,
        )
        self.host.emit("step", index=st.index)
        t0 = time.monotonic()
        report = self._send(st.index, step, drv)
        with self.lock:
            status, msg = report.status, report.message
            if status is StepStatus.DONE and self._cancel.is_set():
                msg = "finished before the abort reached the robot"
            if status not in _ENDS:
                status, msg = StepStatus.FAILED, f"driver reported {status.value} at the end: {msg}"
            st.status, st.message = status, msg
            st.seconds = report.seconds or (time.monotonic() - t0)
            self.running = None
            self.robot_state = "idle" if status is StepStatus.DONE else f"stopped ({status.value})"
            self.host.save()
        self._record_exchanges(rec, report)
        rec.event(
            "step",
            f"step {self.state.step_number(st)} {status.value}" + (f": {msg}" if msg else ""),
            level="INFO" if status is StepStatus.DONE else "WARN",
            cost=round(st.cost, 4),
            seconds=round(st.seconds, 3),
        )
        self.host.emit("step", index=st.index)
        if status is StepStatus.DONE:
            self._look(st)
        self._maybe_finished()
        return st

    def _look(self, st: StepState) -> None:
        """The closed loop's look after a done step (when it is on); a look that fails
        stops the session just as a difference does."""
        loop = self.host.loop
        if not loop.enabled:
            return
        number = self.state.step_number(st)
        try:
            loop.check(st, number)
        except Exception as exc:  # noqa: BLE001 - a failed look must stop, not crash, the run
            why = str(exc) if isinstance(exc, SessionError | ValueError) else repr(exc)
            self.state.mismatch = [
                {"kind": "look", "message": f"after step {number}: the look failed: {why}"}
            ]
            self.host.recorder.event("verify", self.state.mismatch[0]["message"], level="ERROR")
            self.host.save()

    def _send(self, index: int, step: Step, drv: Driver) -> StepReport:
        if self._cancel.is_set():  # abort pressed before the robot was told anything
            return StepReport(index, StepStatus.INTERRUPTED, "aborted before the step was sent")
        try:
            return drv.execute(step, self._cancel)
        except DriverError as exc:
            return StepReport(index, StepStatus.FAILED, str(exc))
        except Exception as exc:  # noqa: BLE001 - a driver bug must not lose the session
            why = f"driver raised {type(exc).__name__}: {exc}"
            return StepReport(index, StepStatus.FAILED, why)

    def _record_exchanges(self, rec, report: StepReport) -> None:
        """What the driver sent and was answered during a step, and where the arm ended."""
        for sent, reply in report.exchanges:
            rec.event("sent", sent)
            rec.event("reply", reply)
        if report.position is not None:
            self.robot_position = report.position
            rec.position(report.position)

    def run_extra(self, step: Step, what: str) -> StepReport:
        """Send one move that is not a step of the plan (``what``: the settle pass's
        "settle knife-1") as a step is sent (the caller has run the workspace check):
        refused while the robot is busy or the gripper holds something, stopped by an
        abort as a step is, every exchange recorded. Blocking; the caller records the
        outcome."""
        with self.lock:
            drv = self.driver
            if drv is None:
                raise SessionError("no robot connected")
            self.refuse_busy()
            held = self.held_object()
            if held is not None:
                raise SessionError(
                    f"{what}: the gripper holds {held!r}: press o to open it (hold the object) "
                    "first"
                )
            self.extra = what
            self.robot_state = f"moving ({what})"
        rec = self.host.recorder
        rec.event(
            "sent",
            step.description or what,
            pick=[round(v, 4) for v in step.pick],
            place=[round(v, 4) for v in step.place],
            object=step.object,
            action=step.kind,
        )
        self.host.emit("step", index=-1)
        t0 = time.monotonic()
        report = self._send(step.index, step, drv)
        if report.status not in _ENDS:
            report = replace(
                report,
                status=StepStatus.FAILED,
                message=f"driver reported {report.status.value} at the end: {report.message}",
            )
        with self.lock:
            self.extra = None
            done = report.status is StepStatus.DONE
            self.robot_state = "idle" if done else f"stopped ({report.status.value})"
        self._record_exchanges(rec, report)
        if not report.seconds:
            report = replace(report, seconds=time.monotonic() - t0)
        self.host.emit("step", index=-1)
        return report

    def _maybe_finished(self) -> None:
        seg = self.state.segment
        done = seg is not None and seg.steps and self.state.current_step() is None
        if done and not self.state.mismatch:
            self.state.stage = "finish"
            self.host.save()

    def arm(self) -> None:
        """Clear an earlier abort or pause; the UI calls this (in its own thread) just
        before it starts a step or a run, so an abort pressed after it is never lost."""
        self._cancel.clear()
        self._pause.clear()
        self.paused_run = False

    def run_all(self) -> StepState | None:
        """Execute steps until all are done, one does not finish, or a pause is asked."""
        last = None
        try:
            while True:
                with self.lock:  # a pause and a resume are decided against this check
                    self.in_run = not self._pause.is_set()
                    if not self.in_run:
                        self.paused_run = True
                        self.robot_state = "paused: r runs on, s steps"
                        break
                st = self.state.current_step()
                if st is None or st.status.stuck:
                    break
                last = self.execute_next()
                if last.status is not StepStatus.DONE or self.state.mismatch:
                    break
        finally:
            with self.lock:
                self.in_run = False
        return last

    @property
    def pause_pending(self) -> bool:
        """Whether a pause was asked and not yet taken back."""
        return self._pause.is_set()

    def pause(self, why: str = "") -> None:
        """Stop after the running step finishes (``why``: for the decision's record)."""
        self._pause.set()
        self.host.decide("pause after the current step" + (f": {why}" if why else ""))

    def resume(self, why: str = "") -> bool:
        """Take back a pause: a run still going simply goes on; True when a run has
        already stopped for it at a step's end (the caller starts the run again)."""
        with self.lock:
            self._pause.clear()
            restart = self.paused_run and not self.in_run
            self.paused_run = False
        self.host.decide("resume" + (f": {why}" if why else ""))
        return restart

    def abort(self) -> None:
        """Stop the robot at once (safe from any thread)."""
        self._pause.set()
        self._cancel.set()
        if self.driver is not None:
            try:
                self.driver.stop()
            except Exception as exc:  # noqa: BLE001 - report, never lose the abort decision
                self.host.emit("error", message=f"driver stop: {exc}")
        st = self.running
        self.host.decide("ABORT" + (f" during step {st.index + 1}" if st else ""))

    # ------------------------------------------------------------ after a failure

    def release(self) -> str:
        """Open the gripper where the arm stands (after an abort with something held);
        blocking, call from a worker. Returns what was held."""
        with self.lock:
            self.refuse_busy()
            drv = self.driver
            if drv is None:
                raise SessionError("no robot connected")
            held = self.held_object() or "nothing"
            rec = self.host.recorder
            self.host.decide(f"release the gripper where the arm stands (holding {held})")
            try:
                drv.release()
                self.robot_position = drv.position()
            except NotSupportedError as exc:
                rec.event("reply", f"release refused: {exc}", level="WARN")
                raise SessionError(str(exc)) from None
            except Exception as exc:  # noqa: BLE001 - report, keep the session
                why = str(exc) if isinstance(exc, DriverError) else f"{type(exc).__name__}: {exc}"
                rec.event("reply", f"release failed: {why}", level="ERROR")
                raise SessionError(f"release: {why}") from None
            self.robot_state = "idle, gripper open"
            rec.event("reply", "gripper open", position=self.robot_position)
            return held

    def retry(self) -> StepState:
        """Make the failed or interrupted step pending again (refused while the gripper
        still holds something: release it and put the object back first)."""
        with self.lock:
            self.refuse_busy()
            st = self.state.current_step()
            if st is None or not st.status.stuck:
                raise SessionError("nothing to retry: no failed or interrupted step")
            held = self.held_object()
            if held is not None:
                raise SessionError(holding_message(held, st.index + 1))
            st.status, st.message = StepStatus.PENDING, ""
            self._cancel.clear()
            self.host.save()
            self.host.decide(f"retry step {st.index + 1}")
            return st

    def skip(self) -> StepState:
        with self.lock:
            self.refuse_busy()
            st = self.state.current_step()
            if st is None:
                raise SessionError("nothing to skip")
            prev = st.status
            st.status = StepStatus.SKIPPED
            st.message = f"skipped by the operator (was {prev.value})"
            self.host.save()
            self.host.decide(f"skip step {st.index + 1} (was {prev.value})")
            self._maybe_finished()
            return st

"""One rearrangement session as plain Python: connect, capture, correct, plan, execute,
finish. No Textual here: the TUI, ``dbrp run`` and the tests all drive this facade.

The parts, each with one job: :mod:`dbrp_console.model` (the data),
:mod:`dbrp_console.store` (the folder: atomic writes, resume), :mod:`dbrp_console.executor`
(the robot and the step state machine), :mod:`dbrp_console.planner` (planning and choosing
a plan). Every confirmed change is written to the folder at once and recorded to Rerun;
:meth:`Session.resume` never re-runs a step reported done.
"""

from __future__ import annotations

import contextlib
import traceback
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from dbrp_console.capture import CaptureFlow
from dbrp_console.closedloop import ClosedLoop
from dbrp_console.draft import Draft
from dbrp_console.editing import DraftEditor
from dbrp_console.executor import Executor
from dbrp_console.goal import check_goal
from dbrp_console.model import (
    STAGES,
    ConnectConfig,
    Listener,
    PlanSettings,
    Segment,
    SessionError,
    SessionState,
    StepState,
    Summary,
)
from dbrp_console.planner import PlannerFn, SessionPlanner, arm_paths
from dbrp_console.recording import Recorder
from dbrp_console.settle import Settler, SettleResult
from dbrp_console.store import SessionStore
from dbrp_console.viewer import ViewerURLError, check_viewer_url
from drivers.base import Driver, StepStatus
from planning.bound import Bound
from planning.plan import Action, PlanResult, Progress
from planning.scene import Scene

__all__ = [
    "STAGES",
    "ConnectConfig",
    "PlanSettings",
    "Segment",
    "Session",
    "SessionError",
    "StepState",
    "Summary",
]


class Session:
    """State and operations of one session (see the module docstring for the parts)."""

    def __init__(
        self,
        root: str | Path,
        config: ConnectConfig | None = None,
        planner_fn: PlannerFn | None = None,
        connect_viewer: str | None = None,
        planning: PlanSettings | None = None,
        state: SessionState | None = None,
        viewer_port: int | None = None,
    ) -> None:
        """``connect_viewer`` (a running viewer's URL) or ``viewer_port`` (spawn the
        viewer there, or use the one listening there) adds a live view to the file."""
        if connect_viewer:
            try:
                check_viewer_url(connect_viewer)
            except ViewerURLError as exc:
                raise SessionError(f"--connect: {exc}") from None
        self.store = SessionStore(root)
        self.state = state or SessionState(config=config or ConnectConfig())
        self.listeners: list[Listener] = []
        self.recorder: Recorder = None  # type: ignore[assignment]  # opened by create/resume
        self.executor = Executor(self)
        self.planner = SessionPlanner(self, planning or PlanSettings(), planner_fn)
        self.editor = DraftEditor(self)
        self.capture = CaptureFlow(self)
        self.loop = ClosedLoop(self)
        self.settler = Settler(self)
        self.goal_result: tuple[bool, str] | None = None
        self._connect_viewer = connect_viewer
        self._viewer_port = viewer_port

    # ------------------------------------------------------------ the data, read-only views
    config = property(lambda self: self.state.config)
    draft = property(lambda self: self.state.draft)
    scene = property(lambda self: self.state.scene)
    plans = property(lambda self: self.state.plans)
    plan_files = property(lambda self: self.state.plan_files)
    segments = property(lambda self: self.state.segments)
    segment = property(lambda self: self.state.segment)
    corrections = property(lambda self: self.state.corrections)
    images = property(lambda self: self.state.images)
    stage = property(lambda self: self.state.stage)
    driver = property(lambda self: self.executor.driver)
    robot_state = property(lambda self: self.executor.robot_state)
    robot_position = property(lambda self: self.executor.robot_position)
    running = property(lambda self: self.executor.running)
    replanning = property(lambda self: self.executor.replanning)

    def current_step(self) -> StepState | None:
        return self.state.current_step()

    def current_start_scene(self) -> Scene | None:
        return self.state.current_start_scene()

    def believed_scene(self) -> Scene:
        return self.state.believed_scene()

    def done_actions(self, seg: Segment | None = None) -> list[Action]:
        return self.state.done_actions(seg)

    def step_number(self, st: StepState) -> int:
        return self.state.step_number(st)

    def arm_paths(self, scene: Scene, actions: list[Action]) -> list[list[tuple[float, float]]]:
        return arm_paths(scene, actions)

    # ------------------------------------------------------------ lifecycle

    @classmethod
    def create(cls, root: str | Path, config: ConnectConfig | None = None, **kw: Any) -> Session:
        s = cls(root, config, **kw)
        s.store.create()
        s._open_recorder()
        s.recorder.event("decision", f"session started in {s.store.root}", config=asdict(s.config))
        s.save()
        return s

    @classmethod
    def resume(cls, root: str | Path, **kw: Any) -> Session:
        """Rebuild from the folder; a step that was running when the session died is
        marked interrupted (its outcome is unknown), never re-run by itself."""
        state = SessionStore(root).load_state()
        s = cls(root, state=state, **kw)
        s._open_recorder()
        # the new part's events go where the session stopped on the step timeline (the
        # last step begun), not under "setup" before step 1 where the review put them
        begun = [
            state.step_number(st)
            for seg in state.segments
            for st in seg.steps
            if st.status is not StepStatus.PENDING
        ]
        if begun:
            s.recorder.set_step(max(begun))
        interrupted = state.mark_interrupted()
        s.recorder.event(
            "decision", f"session resumed at stage {s.stage}", interrupted_steps=interrupted
        )
        s.save()
        return s

    def _open_recorder(self) -> None:
        try:
            self.recorder = Recorder(
                self.store.next_recording(),
                self.state.recording_id,
                self._connect_viewer,
                viewer_port=self._viewer_port,
            )
        except ViewerURLError as exc:
            flag = "--viewer" if self._viewer_port is not None else "--connect"
            raise SessionError(f"{flag}: {exc}") from None

    def close(self) -> None:
        self.executor.detach()
        self.capture.close()
        if self.recorder is not None:
            self.recorder.close()

    def save(self) -> None:
        """Write session.json atomically (after every confirmed change)."""
        with self.executor.lock:
            self.store.save_state(self.state)

    def emit(self, kind: str, **data: Any) -> None:
        """Tell the listeners (the TUI) that something changed: ``step``, ``draft``,
        ``decision`` or ``error``. Called from whichever thread made the change."""
        for fn in list(self.listeners):
            fn(kind, data)

    def decide(self, text: str, **data: Any) -> None:
        """Record an operator decision."""
        self.recorder.event("decision", text, **data)
        self.emit("decision", text=text)

    def record_error(self, where: str, exc: BaseException) -> str:
        """Record an unexpected failure (a bug, not a refusal) and return the operator's message."""
        msg = f"{where}: unexpected {type(exc).__name__}: {exc}"
        with contextlib.suppress(Exception):  # the message still reaches the operator
            self.recorder.event(
                "error", msg, level="ERROR", trace="".join(traceback.format_exception(exc))
            )
        self.emit("error", message=msg)
        return msg

    # ------------------------------------------------------------ 1. connect

    def attach_driver(self, driver: Driver) -> None:
        """Connect and home the robot (see :meth:`Executor.attach`)."""
        self.executor.attach(driver)
        if self.state.stage == "connect":
            self.state.stage = "capture"
        self.save()

    # ------------------------------------------------------------ 2. capture, 3. correct

    def capture_image(
        self, which: str, image: Any, boxes: tuple | list = (), camera: Any = None
    ) -> str:
        return self.editor.capture_image(which, image, boxes, camera)

    def capture_standin(self, scene: Scene | None = None) -> str:
        """Both arrangements from the stand-in, objects by perception (or the oracle)."""
        return self.capture.standin(scene)

    def capture_files(self, initial: str, target: str) -> str:
        """Two image files with the config's camera file, objects by perception."""
        return self.capture.files(initial, target)

    def capture_opencv(self, which: str) -> str:
        """One image from the OpenCV camera; perception runs once both are in."""
        return self.capture.grab_opencv(which)

    def load_draft(self, draft: Draft, how: str) -> None:
        self.editor.load_draft(draft, how)

    def load_scene_file(self, path: str | Path) -> None:
        self.editor.load_scene_file(path)

    def problems(self) -> list[str]:
        return self.draft.problems() if self.draft else ["no objects captured yet"]

    def edit(self, op: str, *args: Any) -> tuple[str, list[str]]:
        return self.editor.edit(op, *args)

    def add_object(self, which: str, cls: str, x: float, y: float) -> tuple[str, list[str]]:
        return self.editor.add_object(which, cls, x, y)

    def confirm_scene(self) -> Scene:
        return self.editor.confirm_scene()

    # ------------------------------------------------------------ 4. plan

    def plan(
        self,
        planner: str | None = None,
        time_limit: float | None = None,
        seed: int | None = None,
        on_progress: Callable[[Progress], None] | None = None,
        scene: Scene | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> PlanResult:
        """Run one planner (blocking; see :meth:`SessionPlanner.plan`)."""
        return self.planner.plan(planner, time_limit, seed, on_progress, scene, should_stop)

    def lower_bound(self, scene: Scene | None = None) -> Bound:
        """A proven lower bound on every plan from ``scene`` (see
        :meth:`SessionPlanner.lower_bound`; blocking, computed once per scene)."""
        return self.planner.lower_bound(scene)

    def set_interchangeable(self, on: bool) -> tuple[tuple[str, ...], ...]:
        """Treat look-alike duplicates as interchangeable (or not) when planning."""
        with self.executor.lock:
            return self.planner.set_interchangeable(on)

    def choose_plan(self, planner: str) -> Segment:
        """Execute this planner's plan (from the believed arrangement), once the whole of
        it is checked against the robot's workspace; refused while a step or replan runs."""
        with self.executor.lock:
            self.executor.refuse_busy()
            return self.planner.choose(planner)

    def replan(
        self,
        planner: str | None = None,
        time_limit: float | None = None,
        seed: int | None = None,
        on_progress: Callable[[Progress], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> PlanResult:
        """Plan from the believed arrangement and make that the new segment (blocking;
        no step may start until it is done)."""

        def believed() -> Scene:
            if self.segment is None:
                raise SessionError("nothing executed yet: plan instead")
            return self.believed_scene()

        args = (planner, time_limit, seed, on_progress, should_stop)
        return self._replan(believed, "the believed arrangement", {}, *args, seen=False)

    def replan_from_seen(
        self,
        planner: str | None = None,
        time_limit: float | None = None,
        seed: int | None = None,
        on_progress: Callable[[Progress], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> PlanResult:
        """After the camera saw a difference: plan from the seen table (goals kept) and
        make that the new segment (blocking)."""
        args = (planner, time_limit, seed, on_progress, should_stop)
        diffs = {"differences": self.loop.differences}
        return self._replan(
            self.loop.seen_scene, "the table the camera sees", diffs, *args, seen=True
        )

    def _replan(
        self,
        start: Callable[[], Scene],
        what: str,
        data: dict[str, Any],
        planner: str | None,
        time_limit: float | None,
        seed: int | None,
        on_progress: Callable[[Progress], None] | None,
        should_stop: Callable[[], bool] | None,
        seen: bool,
    ) -> PlanResult:
        """Plan from ``start()`` (read under the executor's lock, with a busy robot refused)
        and make the plan the new segment; steps are held off until it is done. A plan
        from what the camera saw (``seen``) settles the difference it saw."""
        ex = self.executor
        with ex.lock:
            ex.refuse_busy()
            scene = start()
            ex.replanning = True
        planner = planner or self.planner.settings.planner
        try:
            self.decide(f"replan from {what} with {planner}", **data)
            result = self.planner.plan(planner, time_limit, seed, on_progress, scene, should_stop)
            if result.plan is not None:
                with ex.lock:
                    self.planner.choose(planner, scene)
                    if seen:
                        self.state.mismatch = []
                        self.loop.forget()
                        self.save()
        finally:
            ex.replanning = False
        return result

    # ------------------------------------------------------------ 5. execute

    def execute_next(self) -> StepState:
        return self.executor.execute_next()

    def run_all(self) -> StepState | None:
        return self.executor.run_all()

    def arm(self) -> None:
        self.executor.arm()

    def pause(self, why: str = "") -> None:
        self.executor.pause(why)

    @property
    def pause_pending(self) -> bool:
        """Whether a pause was asked (by the operator, or by the quit question) and not
        yet taken back."""
        return self.executor.pause_pending

    def unpause(self, why: str = "") -> bool:
        """Take back a pause; True when the caller must start the stopped run again."""
        return self.executor.resume(why)

    def abort(self) -> None:
        self.executor.abort()

    def held_object(self) -> str | None:
        return self.executor.held_object()

    def look_now(self) -> list:
        """The camera looks at the table on the operator's word and compares it with the
        belief (``ClosedLoop.look_now``); refused while the robot moves or without a
        plan or a robot."""
        if self.running is not None or self.executor.in_run:
            raise SessionError("the robot is moving: look when it has stopped")
        if self.segment is None:
            raise SessionError("no plan to compare with yet: plan first (F5)")
        if self.driver is None:
            raise SessionError("no robot connected: connect first (F2)")
        self.decide("look at the table now")
        return self.loop.look_now()

    def release(self) -> str:
        return self.executor.release()

    def retry(self) -> StepState:
        return self.executor.retry()

    def skip(self) -> StepState:
        return self.executor.skip()

    def settle_refusal(self) -> str | None:
        """Why the settle pass cannot run now (None: it can; see :meth:`settle`)."""
        return self.settler.refusal()

    def settle(self) -> SettleResult:
        """Once every step is done: align the table with the target image and set down
        again what lies off (``dbrp_console.settle``; blocking, call from a worker). Its
        moves are extra to the plan's steps: costed apart, never among the actions. The
        goal is checked afresh at the finish."""
        result = self.settler.run()
        self.goal_result = None
        return result

    # ------------------------------------------------------------ 6. finish

    def check_goal(self) -> tuple[bool, str]:
        """The goal check (:func:`dbrp_console.goal.check_goal`), kept and recorded."""
        seg = self.segment
        if seg is None:
            return False, "nothing was executed"
        ok, msg = check_goal(seg, self.done_actions(seg), self.driver, self.scene)
        self.goal_result = (ok, msg)
        self.recorder.event(
            "finish",
            f"goal {'reached' if ok else 'NOT reached'}: {msg}",
            level="INFO" if ok else "WARN",
        )
        return ok, msg

    def summary(self) -> Summary:
        recordings = [str(p) for p in self.store.recordings()]
        return self.state.summary(recordings, self.goal_result)

    def finish(self) -> Summary:
        self.recorder.set_step(sum(len(sg.steps) for sg in self.segments) + 1)
        if self.segment is not None:
            self.check_goal()
        s = self.summary()
        for line in s.lines():
            self.recorder.event("finish", line)
        self.state.stage = "finish"
        self.save()
        return s

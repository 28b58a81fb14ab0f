"""One rearrangement session as plain Python: connect, capture, correct, plan,
execute, finish. No Textual here: the TUI, ``dbrp run`` and the tests all drive
this same object.

Every confirmed change is written to the session folder at once (see
:mod:`dbrp_console.store`) and recorded to Rerun; :meth:`Session.resume`
rebuilds the session from the folder and never re-runs a step reported done.
"""

from __future__ import annotations

import contextlib
import threading
import time
import traceback
import uuid
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from dbrp_console.draft import Draft, DraftError, DraftObject
from dbrp_console.recording import Recorder, ViewerURLError, check_viewer_url
from dbrp_console.store import SESSION_FORMAT, SessionFileError, SessionStore
from drivers.base import (
    Driver,
    DriverError,
    GoalCheck,
    GripperState,
    NotSupportedError,
    StepReport,
    StepStatus,
)
from planning.plan import Action, Plan, PlanFileError, PlanResult, Progress, load_plan, save_plan
from planning.scene import Placement, Scene, SceneError
from planning.scene_io import load_scene, save_scene
from planning.validate import PlanError, replay

STAGES = ("connect", "capture", "correct", "plan", "execute", "finish")


class SessionError(RuntimeError):
    """The session refused an operation; the message says why and what to do."""


@dataclass
class ConnectConfig:
    driver: str = "sim"  # sim | serial | emulator
    port: str | None = None
    profile: str | None = None
    camera: str = "stand-in"  # stand-in | files | opencv
    images: list[str] = field(default_factory=list)
    task: str | None = None  # scene file the stand-in lays out

    @classmethod
    def for_driver(
        cls, driver: str, task: str | None, port: str | None = None, profile: str | None = None
    ) -> ConnectConfig:
        """The stand-in comes with its own camera; a real robot starts on image files."""
        return cls(
            driver=driver,
            port=port,
            profile=profile,
            camera="stand-in" if driver == "sim" else "files",
            task=task,
        )


@dataclass
class StepState:
    index: int
    action: Action
    cost: float
    status: StepStatus = StepStatus.PENDING
    message: str = ""
    attempts: int = 0
    seconds: float = 0.0

    def describe(self, scene: Scene | None = None) -> str:
        return self.action.describe(scene)


@dataclass
class Segment:
    """A plan and its steps, from the arrangement believed when it was planned."""

    scene: Scene
    plan: Plan
    steps: list[StepState]


@dataclass
class Summary:
    actions_planned: int
    actions_done: int
    actions_skipped: int
    cost_planned: float
    cost_executed: float
    seconds: float
    replans: int
    recording: list[str]
    goal_reached: bool | None
    goal_message: str

    def lines(self) -> list[str]:
        goal = (
            "not checked"
            if self.goal_reached is None
            else "reached"
            if self.goal_reached
            else "NOT reached"
        )
        return [
            f"actions: {self.actions_done} done, {self.actions_skipped} skipped, "
            f"{self.actions_planned} planned ({self.replans} replans)",
            f"cost: planned {self.cost_planned:.3f}, executed {self.cost_executed:.3f}",
            f"time: {self.seconds:.1f} s",
            f"goal: {goal}{': ' + self.goal_message if self.goal_message else ''}",
            "recording: " + ", ".join(self.recording),
        ]


Listener = Callable[[str, dict], None]


class Session:
    """State and operations of one session; thread-safe where the UI needs it to be
    (``abort`` from the UI thread while ``execute_next`` runs in a worker)."""

    def __init__(
        self,
        root: str | Path,
        config: ConnectConfig | None = None,
        planner_fn: Callable[..., PlanResult] | None = None,
        connect_viewer: str | None = None,
    ) -> None:
        if connect_viewer:
            try:
                check_viewer_url(connect_viewer)
            except ViewerURLError as exc:
                raise SessionError(f"--connect: {exc}") from None
        self.store = SessionStore(root)
        self.config = config or ConnectConfig()
        self.stage = "connect"
        self.recording_id = str(uuid.uuid4())
        self.started = time.time()
        self.draft: Draft | None = None
        self.scene: Scene | None = None
        self.plans: dict[str, Plan] = {}
        self.plan_files: dict[str, str] = {}  # planner -> its latest plan file (older ones stay)
        self.segments: list[Segment] = []
        self.corrections: list[dict] = []
        self.images: dict[str, str] = {}
        self.driver: Driver | None = None
        self.robot_state = "not connected"
        self.robot_position: tuple[float, float, float] | None = (
            None  # last reported, never queried by the UI
        )
        self.listeners: list[Listener] = []
        self._planner_fn = planner_fn
        self._connect_viewer = connect_viewer
        self._cancel = threading.Event()
        self._pause = threading.Event()
        self._lock = threading.RLock()
        self.running: StepState | None = None
        self._replanning = False
        self.recorder: Recorder | None = None
        self.goal_result: tuple[bool, str] | None = None

    # ================================================================== lifecycle

    @classmethod
    def create(cls, root: str | Path, config: ConnectConfig | None = None, **kw) -> Session:
        s = cls(root, config, **kw)
        s.store.create()
        s._open_recorder()
        s.recorder.event("decision", f"session started in {s.store.root}", config=asdict(s.config))
        s.save()
        return s

    @classmethod
    def resume(cls, root: str | Path, **kw) -> Session:
        """Rebuild from the folder; a step that was running when the session died is
        marked interrupted (its outcome is unknown), never re-run by itself."""
        store = SessionStore(root)
        where = store.path("session.json")
        data = store.read("session.json")
        if not isinstance(data, dict) or data.get("format") != SESSION_FORMAT:
            raise SessionFileError(f"{where}: not a {SESSION_FORMAT} file")
        config = data.get("config")
        try:
            s = cls(root, ConnectConfig(**config), **kw)
        except TypeError as exc:
            raise SessionFileError(f"{where}: config: bad or missing ({exc})") from None
        reading = ["session.json"]
        try:
            s._restore(data, reading)
        except (PlanFileError, DraftError, SceneError) as exc:  # these name their own file
            raise SessionFileError(str(exc)) from None
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            if isinstance(exc, SessionFileError):
                raise
            raise SessionFileError(
                f"{where}: {reading[-1]}: bad or missing ({type(exc).__name__}: {exc})"
            ) from None
        s._open_recorder()
        interrupted = s._mark_interrupted()
        s.recorder.event(
            "decision", f"session resumed at stage {s.stage}", interrupted_steps=interrupted
        )
        s.save()
        return s

    def _restore(self, data: dict, reading: list[str]) -> None:
        """Read session.json's fields; ``reading[-1]`` names the one being read."""
        store, where = self.store, self.store.path("session.json")
        reading.append("stage")
        if data["stage"] not in STAGES:
            raise SessionFileError(
                f"{where}: stage: {data['stage']!r} is not one of {', '.join(STAGES)}"
            )
        self.stage = data["stage"]
        reading.append("recording_id")
        self.recording_id = str(data["recording_id"])
        reading.append("started")
        self.started = float(data["started"])
        reading.append("images")
        self.images = dict(data.get("images") or {})
        if store.exists("draft.json"):
            reading.append("draft.json")
            self.draft = Draft.from_dict(store.read("draft.json"), str(store.path("draft.json")))
        if store.exists("corrections.json"):
            reading.append("corrections.json")
            self.corrections = list(store.read("corrections.json"))
        reading.append("scene")
        if data.get("scene"):
            self.scene = load_scene(store.path(data["scene"]))
        for name, fname in dict(data.get("plans") or {}).items():
            reading.append(f"plans[{name!r}]")
            if self.scene is None:
                raise SessionFileError(f"{where}: plans[{name!r}]: a plan but no confirmed scene")
            self.plans[name] = load_plan(store.path(fname), self.scene)
            self.plan_files[name] = str(fname)
        for k, seg in enumerate(data.get("segments") or []):
            reading.append(f"segments[{k}]")
            self.segments.append(self._read_segment(k, seg))

    def _read_segment(self, k: int, seg: dict) -> Segment:
        store = self.store
        scene = load_scene(store.path(seg["scene"]))
        plan = load_plan(store.path(seg["plan"]), scene)
        if len(seg["steps"]) != len(plan.actions):
            raise SessionFileError(
                f"{store.path('session.json')}: segments[{k}] has "
                f"{len(seg['steps'])} step states for {len(plan.actions)} actions"
            )
        steps = [
            StepState(
                index=int(st["index"]),
                action=a,
                cost=float(st["cost"]),
                status=StepStatus(str(st["status"])),
                message=str(st.get("message", "")),
                attempts=int(st.get("attempts", 0)),
                seconds=float(st.get("seconds", 0.0)),
            )
            for st, a in zip(seg["steps"], plan.actions)
        ]
        return Segment(scene, plan, steps)

    def _mark_interrupted(self) -> list[int]:
        """A step still marked running when the session died: its outcome is unknown."""
        interrupted = []
        for seg in self.segments:
            for st in seg.steps:
                if st.status is StepStatus.RUNNING:
                    st.status = StepStatus.INTERRUPTED
                    st.message = (
                        "the session ended while this step ran; check the robot, then retry or skip"
                    )
                    interrupted.append(st.index + 1)
        return interrupted

    def _open_recorder(self) -> None:
        try:
            self.recorder = Recorder(
                self.store.next_recording(), self.recording_id, self._connect_viewer
            )
        except ViewerURLError as exc:
            raise SessionError(f"--connect: {exc}") from None

    def close(self) -> None:
        if self.driver is not None:
            try:
                self.driver.close()
            except Exception as exc:  # noqa: BLE001 - a closing driver must not lose the session
                self._emit("error", message=f"closing the driver: {exc}")
            self.driver = None
        if self.recorder is not None:
            self.recorder.close()

    def save(self) -> None:
        """Write session.json atomically (after every confirmed change)."""
        with self._lock:
            segs = []
            for k, seg in enumerate(self.segments):
                segs.append(
                    {
                        "scene": f"segment-{k}.scene.json",
                        "plan": f"segment-{k}.plan.json",
                        "steps": [
                            {
                                "index": s.index,
                                "cost": s.cost,
                                "status": s.status.value,
                                "message": s.message,
                                "attempts": s.attempts,
                                "seconds": round(s.seconds, 3),
                            }
                            for s in seg.steps
                        ],
                    }
                )
            self.store.write(
                "session.json",
                {
                    "format": SESSION_FORMAT,
                    "stage": self.stage,
                    "config": asdict(self.config),
                    "recording_id": self.recording_id,
                    "started": self.started,
                    "images": self.images,
                    "scene": "scene.scene.json" if self.scene is not None else None,
                    "plans": dict(self.plan_files),
                    "segments": segs,
                    "recordings": [p.name for p in self.store.recordings()],
                },
            )

    def _emit(self, kind: str, **data) -> None:
        for fn in list(self.listeners):
            fn(kind, data)

    def decide(self, text: str, **data) -> None:
        """Record an operator decision."""
        self.recorder.event("decision", text, **data)
        self._emit("decision", text=text)

    def record_error(self, where: str, exc: BaseException) -> str:
        """Record an unexpected failure (a bug, not a refusal) and return the operator's message."""
        msg = f"{where}: unexpected {type(exc).__name__}: {exc}"
        with contextlib.suppress(Exception):  # the message still reaches the operator
            self.recorder.event(
                "error", msg, level="ERROR", trace="".join(traceback.format_exception(exc))
            )
        self._emit("error", message=msg)
        return msg

    # ================================================================== 1. connect

    def attach_driver(self, driver: Driver) -> None:
        """Connect and home the robot (the driver object is built by the caller). On
        failure the driver is closed and the session stays unconnected: connect again."""
        name = driver.name
        self.driver = driver  # set now so that an abort can stop the homing
        try:
            driver.connect()
            self.robot_state = "connected"
            self.recorder.event("sent", "connect", driver=name)
            driver.home()
            self.robot_state = "homed"
            pos = driver.position()
        except Exception as exc:  # noqa: BLE001 - any failure must leave a retryable session
            self.driver = None
            why = str(exc) if isinstance(exc, DriverError) else f"{type(exc).__name__}: {exc}"
            self.robot_state = f"error: {why}"
            self.recorder.event("reply", f"driver error: {why}", level="ERROR")
            _close_quietly(driver)
            raise SessionError(f"driver {name}: {why}") from None
        self.robot_position = pos
        self.recorder.event("reply", "homed", position=pos)
        if pos is not None:
            self.recorder.position(pos)
        if self.stage == "connect":
            self.stage = "capture"
        self.save()

    # ================================================================== 2. capture

    def capture_image(self, which: str, image, boxes=()) -> str:
        """Store and record one camera image (and any boxes the source gave)."""
        import cv2

        path = self.store.path(f"images/{which}.png")
        path.parent.mkdir(exist_ok=True)
        tmp = path.with_name(path.stem + ".tmp.png")
        try:
            ok = cv2.imwrite(str(tmp), image)
        except cv2.error as exc:
            ok, why = False, str(exc).strip().splitlines()[-1]
        else:
            why = "cv2.imwrite wrote nothing"
        if not ok:
            tmp.unlink(missing_ok=True)
            raise SessionError(f"{path}: cannot write the {which} image ({why})")
        tmp.replace(path)
        self.images[which] = f"images/{which}.png"
        self.recorder.image(which, image)
        if boxes:
            self.recorder.detections(
                which, [(b.x, b.y, b.w, b.h) for b in boxes], [b.label for b in boxes]
            )
        self.recorder.event(
            "capture",
            f"{which} image captured ({image.shape[1]}x{image.shape[0]})",
            boxes=len(boxes),
        )
        self.save()
        return str(path)

    def load_draft(self, draft: Draft, how: str) -> None:
        self.draft = draft
        self.store.write("draft.json", draft.to_dict())
        self.recorder.event(
            "capture",
            f"objects from {how}: {len(draft.initial)} initial, {len(draft.target)} target",
        )
        self.stage = "correct"
        self.save()
        self._emit("draft")

    def load_scene_file(self, path: str | Path) -> None:
        """Both arrangements straight from a scene file (no detection)."""
        try:
            scene = load_scene(path)
        except SceneError as exc:
            raise SessionError(str(exc)) from None
        self.load_draft(Draft.from_scene(scene, source="scene file"), f"scene file {path}")

    # ================================================================== 3. correct

    def problems(self) -> list[str]:
        return self.draft.problems() if self.draft else ["no objects captured yet"]

    def edit(self, op: str, *args) -> tuple[str, list[str]]:
        """Apply one draft edit (``op`` is a :class:`Draft` method name); save, record and
        return (what changed, problems now). A refused edit raises :class:`DraftError`."""
        if self.draft is None:
            raise DraftError("no objects yet: capture or load a scene first")
        if op not in ("set_field", "add", "delete", "pair", "set_on"):
            raise DraftError(f"unknown edit {op!r}")
        change = getattr(self.draft, op)(*args)
        problems = self.draft.problems()
        entry = {"time": round(time.time(), 3), "change": change, "problems": len(problems)}
        self.corrections.append(entry)
        self.store.write("draft.json", self.draft.to_dict())
        self.store.write("corrections.json", self.corrections)
        self.recorder.event("correction", change, problems=problems)
        self._emit("draft")
        return change, problems

    def add_object(self, which: str, cls: str, x: float, y: float) -> tuple[str, list[str]]:
        from planning.catalogue import default_catalogue

        cat = default_catalogue()
        if cls not in cat.classes:
            raise DraftError(
                f"{which}: class: unknown class {cls!r} (known: {', '.join(cat.names)})"
            )
        w, h = cat.get(cls).footprint
        obj = DraftObject(self.draft.new_id(which, cls), cls, x, y, w, h, source="operator")
        return self.edit("add", which, obj)

    def confirm_scene(self) -> Scene:
        """Freeze the corrected draft as the task scene."""
        if self.draft is None:
            raise SessionError("no objects yet: capture or load a scene first")
        try:
            scene = self.draft.to_scene()
        except DraftError as exc:
            raise SessionError(f"the scene is not valid yet: {exc}") from None
        self.scene = scene
        save_scene(scene, self.store.path("scene.scene.json"))
        self.recorder.scene(scene, "initial")
        self.recorder.scene(scene, "target")
        self.decide(f"scene confirmed: {len(scene.objects)} objects")
        self.stage = "plan"
        self.save()
        return scene

    # ================================================================== 4. plan

    def _planner(self) -> Callable[..., PlanResult]:
        if self._planner_fn is not None:
            return self._planner_fn
        import planning

        return planning.plan

    def plan(
        self,
        planner: str = "strap+ds",
        time_limit: float = 5.0,
        seed: int = 0,
        on_progress: Callable[[Progress], None] | None = None,
        scene: Scene | None = None,
    ) -> PlanResult:
        """Run one planner (blocking; the TUI calls it from a worker thread)."""
        scene = scene or self.current_start_scene()
        if scene is None:
            raise SessionError("confirm the scene before planning")
        self.recorder.event("plan", f"planning with {planner}, {time_limit:g} s, seed {seed}")

        def progress(p: Progress) -> None:
            self.recorder.progress(p.elapsed, p.expansions, p.incumbent_cost, planner)
            if on_progress is not None:
                on_progress(p)

        try:
            result = self._planner()(
                scene, planner=planner, time_limit=time_limit, seed=seed, on_progress=progress
            )
        except (ValueError, SceneError) as exc:
            raise SessionError(f"planner {planner}: {exc}") from None
        if result.plan is None:
            self.recorder.event("plan", f"{planner}: no plan ({result.message})", level="WARN")
            return result
        try:
            rp = replay(scene, result.plan.actions)
        except PlanError as exc:
            raise SessionError(f"planner {planner} returned an invalid plan: {exc}") from None
        fname = self._new_plan_file(planner)
        save_plan(result.plan, scene, self.store.path(fname))
        self.plans[planner] = result.plan
        self.plan_files[planner] = fname
        self.recorder.event(
            "plan",
            f"{planner}: {len(result.plan.actions)} actions, cost {rp.cost:.3f}, "
            f"{result.seconds:.2f} s",
            actions=[a.describe(scene) for a in result.plan.actions],
            costs=[round(c, 4) for c in rp.action_costs],
        )
        self.save()
        return result

    def _new_plan_file(self, planner: str) -> str:
        """``plans/P.N.plan.json``: a fresh name for every plan saved, so none is overwritten."""
        n = 1
        while self.store.exists(f"plans/{planner}.{n}.plan.json"):
            n += 1
        return f"plans/{planner}.{n}.plan.json"

    def current_start_scene(self) -> Scene | None:
        """Where a new plan starts: the believed arrangement once execution began."""
        if not self.segments:
            return self.scene
        return self.believed_scene()

    def choose_plan(self, planner: str) -> Segment:
        """Execute this planner's plan (from the believed arrangement), once the whole of
        it is checked against the robot's workspace; refused while a step or replan runs."""
        with self._lock:
            self._refuse_busy()
            return self._choose_plan(planner)

    def _refuse_busy(self) -> None:
        if self.running is not None:
            raise SessionError(
                f"a step is running (step {self.running.index + 1}): wait for it or abort it"
            )
        if self._replanning:
            raise SessionError("a replan is running: wait for it to finish")

    def _check_reach(self, planner: str, scene: Scene, plan: Plan) -> None:
        """Every point and segment of the plan against the driver's workspace, before
        anything is sent (a driver that knows no workspace refuses nothing)."""
        if self.driver is None or not plan.actions:
            return
        from drivers.steps import plan_to_steps

        try:
            self.driver.check_steps(plan_to_steps(scene, plan.actions))
        except DriverError as exc:
            self.recorder.event(
                "plan", f"{planner} plan refused by the workspace check: {exc}", level="WARN"
            )
            raise SessionError(
                f"the {planner} plan leaves the robot's reach, nothing was sent: {exc}; "
                "move the objects or plan again"
            ) from None

    def _choose_plan(self, planner: str) -> Segment:
        if planner not in self.plans:
            raise SessionError(f"no plan from {planner!r} yet")
        scene = self.current_start_scene()
        plan = self.plans[planner]
        try:
            rp = replay(scene, plan.actions)
        except PlanError as exc:
            raise SessionError(
                f"the {planner} plan does not fit the current arrangement: {exc}; plan again"
            ) from None
        self._check_reach(planner, scene, plan)
        seg = Segment(
            scene,
            plan,
            [StepState(k, a, c) for k, (a, c) in enumerate(zip(plan.actions, rp.action_costs))],
        )
        k = len(self.segments)
        save_scene(scene, self.store.path(f"segment-{k}.scene.json"))
        save_plan(plan, scene, self.store.path(f"segment-{k}.plan.json"))
        self.segments.append(seg)
        self.recorder.plan_paths(
            scene,
            self.arm_paths(scene, plan.actions),
            rp.action_costs,
            first_step=self.step_number(seg.steps[0]) if seg.steps else 1,
        )
        self.decide(
            f"execute the {planner} plan ({len(plan.actions)} actions, cost {rp.cost:.3f})",
            segment=k,
        )
        self.stage = "execute"
        self.save()
        return seg

    def arm_paths(self, scene: Scene, actions: list[Action]) -> list[list[tuple[float, float]]]:
        rp = replay(scene, actions, require_goal=False)
        res = scene.resolution
        from planning.scene import resolve_positions

        before = resolve_positions(scene, "start")
        arm = scene.home
        out = []
        for k, a in enumerate(actions):
            pick = before[a.object]
            place = rp.positions[k][a.object]
            out.append(
                [
                    (arm[0] * res, arm[1] * res),
                    (pick[0] * res, pick[1] * res),
                    (place[0] * res, place[1] * res),
                ]
            )
            arm, before = place, rp.positions[k]
        return out

    # ================================================================== 5. execute

    def step_number(self, st: StepState) -> int:
        """1-based number of a step across all segments (the recording's ``step`` timeline)."""
        n = 0
        for seg in self.segments:
            if any(s is st for s in seg.steps):
                return n + st.index + 1
            n += len(seg.steps)
        return n + st.index + 1

    @property
    def segment(self) -> Segment | None:
        return self.segments[-1] if self.segments else None

    def done_actions(self, seg: Segment | None = None) -> list[Action]:
        seg = seg or self.segment
        return [s.action for s in seg.steps if s.status is StepStatus.DONE] if seg else []

    def believed_scene(self) -> Scene:
        """The current segment's scene with its start moved to the believed arrangement
        (after every step reported done); goals unchanged."""
        seg = self.segment
        done = self.done_actions(seg)
        if not done:
            return seg.scene
        rp = replay(seg.scene, done, require_goal=False)
        pos, bases = rp.positions[-1], rp.bases[-1]
        objs = tuple(
            replace(o, start=Placement(on=bases[o.id]) if bases[o.id] else Placement(at=pos[o.id]))
            for o in seg.scene.objects
        )
        return replace(seg.scene, objects=objs)

    def current_step(self) -> StepState | None:
        """The first step not done or skipped."""
        seg = self.segment
        if seg is None:
            return None
        for s in seg.steps:
            if not s.status.final:
                return s
        return None

    def _driver_step(self, st: StepState):
        from drivers.steps import plan_to_steps

        seg = self.segment
        done = self.done_actions(seg)
        try:
            replay(seg.scene, done + [st.action], require_goal=False)
        except PlanError as exc:
            raise SessionError(
                f"step {st.index + 1} ({st.describe(seg.scene)}) is not possible from the "
                f"believed arrangement: {exc.reason}; replan"
            ) from None
        steps = plan_to_steps(seg.scene, done + [st.action])
        return replace(steps[-1], index=st.index)

    def execute_next(self) -> StepState:
        """Execute the current step (blocking; call from a worker). A failed or
        interrupted step must be retried, skipped or replanned first."""
        with self._lock:
            if self.driver is None:
                raise SessionError("no robot connected")
            st = self.current_step()
            if st is None:
                raise SessionError("every step is done")
            if st.status.stuck:
                raise SessionError(
                    f"step {st.index + 1} {st.status.value}: retry it, skip it or replan"
                )
            if self.running is not None:
                raise SessionError("a step is already running")
            if self._replanning:
                raise SessionError("a replan is running: wait for it to finish")
            held = self.held_object()
            if held is not None:
                raise SessionError(_holding_message(held, st.index + 1))
            step = self._driver_step(st)
            st.status = StepStatus.RUNNING
            st.attempts += 1
            self.running = st
            self.save()
        self.recorder.set_step(self.step_number(st))
        self.recorder.event(
            "sent",
            f"step {st.index + 1}: {step.description or st.describe(self.segment.scene)}",
            pick=step.pick,
            place=step.place,
            object=step.object,
            action=step.kind,
        )
        self._emit("step", index=st.index)
        t0 = time.monotonic()
        try:
            if self._cancel.is_set():  # abort pressed before the robot was told anything
                report = StepReport(
                    step=st.index,
                    status=StepStatus.INTERRUPTED,
                    message="aborted before the step was sent",
                )
            else:
                report = self.driver.execute(step, self._cancel)
        except DriverError as exc:
            report = StepReport(step=st.index, status=StepStatus.FAILED, message=str(exc))
        except Exception as exc:  # noqa: BLE001 - a driver bug must not lose the session
            report = StepReport(
                step=st.index,
                status=StepStatus.FAILED,
                message=f"driver raised {type(exc).__name__}: {exc}",
            )
        with self._lock:
            status = report.status
            if status is StepStatus.DONE and self._cancel.is_set():
                msg = "finished before the abort reached the robot"
            else:
                msg = report.message
            if status not in (StepStatus.DONE, StepStatus.INTERRUPTED, StepStatus.FAILED):
                status, msg = (
                    StepStatus.FAILED,
                    f"driver reported {status.value} at the end: {msg}",
                )
            st.status, st.message = status, msg
            st.seconds = report.seconds or (time.monotonic() - t0)
            self.running = None
            self.save()
        for sent, reply in report.exchanges:
            self.recorder.event("sent", sent)
            self.recorder.event("reply", reply)
        if report.position is not None:
            self.robot_position = tuple(report.position)
            self.recorder.position(report.position)
        level = "INFO" if status is StepStatus.DONE else "WARN"
        self.recorder.event(
            "step",
            f"step {st.index + 1} {status.value}" + (f": {msg}" if msg else ""),
            level=level,
            cost=round(st.cost, 4),
            seconds=round(st.seconds, 3),
        )
        self._emit("step", index=st.index)
        if self.current_step() is None and self.segment.steps:
            self.stage = "finish"
            self.save()
        return st

    def arm(self) -> None:
        """Clear an earlier abort or pause; the UI calls this (in its own thread) just
        before it starts a step or a run, so an abort pressed after it is never lost."""
        self._cancel.clear()
        self._pause.clear()

    def run_all(self) -> StepState | None:
        """Execute steps until all are done, one does not finish, or a pause is asked."""
        last = None
        while not self._pause.is_set():
            st = self.current_step()
            if st is None or st.status.stuck:
                break
            last = self.execute_next()
            if last.status is not StepStatus.DONE:
                break
        return last

    def pause(self) -> None:
        """Stop after the running step finishes."""
        self._pause.set()
        self.decide("pause after the current step")

    def abort(self) -> None:
        """Stop the robot at once (safe from any thread)."""
        self._pause.set()
        self._cancel.set()
        if self.driver is not None:
            try:
                self.driver.stop()
            except Exception as exc:  # noqa: BLE001 - report, never lose the abort decision
                self._emit("error", message=f"driver stop: {exc}")
        st = self.running
        self.decide("ABORT" + (f" during step {st.index + 1}" if st else ""))

    def held_object(self) -> str | None:
        """What the driver says its gripper holds: an object id, ``"?"`` when the
        gripper's state is unknown, None when empty (or the driver cannot say)."""
        if self.driver is None:
            return None
        g = self.driver.gripper()
        if g.state in (GripperState.CLOSED, GripperState.UNKNOWN):
            return g.holding or "?"
        return None

    def release(self) -> str:
        """Open the gripper where the arm stands (after an abort with something held);
        blocking, call from a worker. Returns what was held."""
        with self._lock:
            self._refuse_busy()
            drv = self.driver
            if drv is None:
                raise SessionError("no robot connected")
            held = self.held_object() or "nothing"
            self.decide(f"release the gripper where the arm stands (holding {held})")
            try:
                drv.release()
                self.robot_position = drv.position()
            except NotSupportedError as exc:
                self.recorder.event("reply", f"release refused: {exc}", level="WARN")
                raise SessionError(str(exc)) from None
            except Exception as exc:  # noqa: BLE001 - report, keep the session
                why = str(exc) if isinstance(exc, DriverError) else f"{type(exc).__name__}: {exc}"
                self.recorder.event("reply", f"release failed: {why}", level="ERROR")
                raise SessionError(f"release: {why}") from None
            self.recorder.event("reply", "gripper open", position=self.robot_position)
            return held

    def retry(self) -> StepState:
        """Make the failed or interrupted step pending again (refused while the gripper
        still holds something: release it and put the object back first)."""
        with self._lock:
            self._refuse_busy()
            st = self.current_step()
            if st is None or not st.status.stuck:
                raise SessionError("nothing to retry: no failed or interrupted step")
            held = self.held_object()
            if held is not None:
                raise SessionError(_holding_message(held, st.index + 1))
            st.status, st.message = StepStatus.PENDING, ""
            self._cancel.clear()
            self.save()
            self.decide(f"retry step {st.index + 1}")
            return st

    def skip(self) -> StepState:
        with self._lock:
            self._refuse_busy()
            st = self.current_step()
            if st is None:
                raise SessionError("nothing to skip")
            prev = st.status
            st.status = StepStatus.SKIPPED
            st.message = f"skipped by the operator (was {prev.value})"
            self.save()
            self.decide(f"skip step {st.index + 1} (was {prev.value})")
            if self.current_step() is None:
                self.stage = "finish"
                self.save()
            return st

    @property
    def replanning(self) -> bool:
        return self._replanning

    def replan(
        self,
        planner: str = "strap+ds",
        time_limit: float = 5.0,
        seed: int = 0,
        on_progress: Callable[[Progress], None] | None = None,
    ) -> PlanResult:
        """Plan from the believed arrangement and make that the new segment (blocking;
        no step may start until it is done)."""
        with self._lock:
            self._refuse_busy()
            if self.segment is None:
                raise SessionError("nothing executed yet: plan instead")
            self._replanning = True
        try:
            self.decide(f"replan from the believed arrangement with {planner}")
            result = self.plan(planner, time_limit, seed, on_progress, scene=self.believed_scene())
            if result.plan is not None:
                with self._lock:
                    self._choose_plan(planner)
        finally:
            self._replanning = False
        return result

    # ================================================================== 6. finish

    def check_goal(self) -> tuple[bool, str]:
        """The believed arrangement against the goal, and on the stand-in the
        simulated table itself (``driver.check_goal``)."""
        seg = self.segment
        if seg is None:
            return False, "nothing was executed"
        try:
            replay(seg.scene, self.done_actions(seg), require_goal=True)
            ok, msg = True, "believed arrangement matches the target"
        except PlanError as exc:
            ok, msg = False, f"believed arrangement: {exc.reason}"
        got: GoalCheck | None = None
        if self.driver is not None and self.scene is not None:
            got = self.driver.check_goal(self.scene)
        if got is not None:
            ok = ok and got.ok
            msg = f"{msg}; {self.driver.name} table: {got.message}"
        self.goal_result = (ok, msg)
        self.recorder.event(
            "finish",
            f"goal {'reached' if ok else 'NOT reached'}: {msg}",
            level="INFO" if ok else "WARN",
        )
        return ok, msg

    def summary(self) -> Summary:
        steps = [s for seg in self.segments for s in seg.steps]
        done = [s for s in steps if s.status is StepStatus.DONE]
        skipped = [s for s in steps if s.status is StepStatus.SKIPPED]
        first = self.segments[0] if self.segments else None
        planned = replay(first.scene, first.plan.actions).cost if first else 0.0
        # each segment's executed actions plus its return home, by the same replay as planning
        executed = sum(
            replay(sg.scene, self.done_actions(sg), require_goal=False).cost
            for sg in self.segments
            if self.done_actions(sg)
        )
        gr = self.goal_result
        return Summary(
            actions_planned=len(first.plan.actions) if first else 0,
            actions_done=len(done),
            actions_skipped=len(skipped),
            cost_planned=planned,
            cost_executed=executed,
            seconds=time.time() - self.started,
            replans=max(0, len(self.segments) - 1),
            recording=[str(p) for p in self.store.recordings()],
            goal_reached=None if gr is None else gr[0],
            goal_message="" if gr is None else gr[1],
        )

    def finish(self) -> Summary:
        self.recorder.set_step(sum(len(sg.steps) for sg in self.segments) + 1)
        if self.segment is not None:
            self.check_goal()
        s = self.summary()
        for line in s.lines():
            self.recorder.event("finish", line)
        self.stage = "finish"
        self.save()
        return s


def _holding_message(held: str, step: int) -> str:
    what = (
        "the gripper may still hold an object (its state is unknown)"
        if held == "?"
        else f"the gripper still holds {held!r}"
    )
    return (
        f"step {step}: {what}: hold the object and press o to open the gripper (or take it out "
        "by hand), put it back where the step picks it from, then retry; or skip or replan"
    )


def _close_quietly(driver) -> None:
    """Close a driver that failed to connect; its own error is the one reported."""
    with contextlib.suppress(Exception):  # the connect error is what the operator needs
        driver.close()


def default_session_dir() -> Path:
    return Path("sessions") / time.strftime("%Y%m%d-%H%M%S")


def new_session(
    driver: str,
    task: str | None,
    port: str | None = None,
    profile: str | None = None,
    session_dir: str | Path | None = None,
    connect: str | None = None,
    **kw,
) -> Session:
    """A new session folder (default ``sessions/DATE-TIME``) for this driver and task."""
    root = Path(session_dir) if session_dir else default_session_dir()
    return Session.create(
        root, ConnectConfig.for_driver(driver, task, port, profile), connect_viewer=connect, **kw
    )

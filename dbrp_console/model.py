"""The session's data model: plain dataclasses, no I/O, no threads, no Textual.

:class:`SessionState` is everything a session folder holds (``dbrp_console.store``
writes and reads it); its methods answer questions about it (the current step, the
believed arrangement). The executor, the planner and the facade
(``dbrp_console.session``) change it; the TUI and ``dbrp run`` only read it.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from dbrp_console.draft import Draft
from dbrp_console.wording import count
from drivers.base import StepStatus
from planning.plan import Action, Plan
from planning.scene import Placement, Scene
from planning.validate import replay

STAGES = ("connect", "capture", "correct", "plan", "execute", "finish")
ORACLE_TAG = "ORACLE ground truth"  # how every screen, line and event names the oracle


class SessionError(RuntimeError):
    """The session refused an operation; the message says why and what to do."""


@dataclass
class ConnectConfig:
    driver: str = "sim"  # a name in the driver registry (drivers.registry)
    port: str | None = None
    profile: str | None = None
    camera: str = "stand-in"  # stand-in | files | opencv
    images: list[str] = field(default_factory=list)
    task: str | None = None  # scene file the stand-in lays out
    perception: str = "vision"  # vision (the detector) | oracle (the stand-in's ground truth)
    weights: str | None = None  # perception weights file (None: the shipped ones)
    camera_file: str | None = None  # dbrp-camera/1 of an OpenCV camera or image files
    device: str | None = None  # OpenCV device index, stream URL or video file
    verify_steps: bool = False  # look after every step and compare (the closed loop)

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


@dataclass(frozen=True)
class PlanSettings:
    """How the session plans when a caller does not say: ``budget`` (A* expansions or
    MCTS iterations) makes a plan repeatable with its seed; None plans to the wall-clock
    ``time_limit`` alone (what an operator wants; tests give a budget)."""

    planner: str = "strap+ds"
    time_limit: float = 5.0
    seed: int = 0
    budget: int | None = None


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
    oracle: str = ""  # what the named oracle gave ("the scene", "the looks"), "" if nothing
    settled: bool = False  # a settle pass ran after the plan
    settle_moves: int = 0  # its moves the robot reported done (not among the actions)
    settle_cost: float = 0.0  # their cost, apart from ``cost_executed`` (the plan's steps)

    def lines(self) -> list[str]:
        goal = (
            "not checked"
            if self.goal_reached is None
            else "reached"
            if self.goal_reached
            else "NOT reached"
        )
        oracle = (
            [f"perception: {ORACLE_TAG} ({self.oracle} from the stand-in, not perceived)"]
            if self.oracle
            else []
        )
        return oracle + [
            f"actions: {self.actions_done} done, {self.actions_skipped} skipped, "
            f"{self.actions_planned} planned ({count(self.replans, 'replan')})",
            f"cost: planned {self.cost_planned:.3f}, executed {self.cost_executed:.3f}",
            *(
                [
                    f"settle: {count(self.settle_moves, 'move')} after the plan, cost "
                    f"{self.settle_cost:.3f} (extra: not in the executed cost)"
                ]
                if self.settled
                else []
            ),
            f"time: {self.seconds:.1f} s",
            f"goal: {goal}{': ' + self.goal_message if self.goal_message else ''}",
            "recording: " + ", ".join(self.recording),
        ]


Listener = Callable[[str, dict], None]


@dataclass
class SessionState:
    """What one session knows, all of it saved in its folder after every change."""

    config: ConnectConfig = field(default_factory=ConnectConfig)
    stage: str = "connect"
    recording_id: str = field(default_factory=lambda: str(uuid.uuid4()))
    started: float = field(default_factory=time.time)
    images: dict[str, str] = field(default_factory=dict)
    cameras: dict[str, str] = field(default_factory=dict)  # which -> its camera file
    perception: dict | None = None  # what perception found ({"source", "file", ...})
    mismatch: list[dict] = field(default_factory=list)  # the last look's differences
    settled: list[dict] = field(default_factory=list)  # every settle alignment (settle.py)
    draft: Draft | None = None
    corrections: list[dict] = field(default_factory=list)
    scene: Scene | None = None
    plans: dict[str, Plan] = field(default_factory=dict)
    plan_files: dict[str, str] = field(default_factory=dict)  # planner -> its latest file
    segments: list[Segment] = field(default_factory=list)

    @property
    def segment(self) -> Segment | None:
        """The segment being executed (the latest plan chosen)."""
        return self.segments[-1] if self.segments else None

    def done_actions(self, seg: Segment | None = None) -> list[Action]:
        seg = seg or self.segment
        return [s.action for s in seg.steps if s.status is StepStatus.DONE] if seg else []

    def believed_scene(self) -> Scene:
        """The current segment's scene with its start moved to the believed arrangement
        (after every step reported done); goals unchanged."""
        seg = self.segment
        if seg is None:
            raise SessionError("nothing executed yet")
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

    def oracle_scene(self) -> bool:
        """Whether the objects came from the named oracle (the stand-in's ground truth)."""
        return (self.perception or {}).get("mode") == "oracle"

    def oracle_looks(self) -> bool:
        """Whether the closed loop's looks are the named oracle's."""
        return self.config.perception == "oracle"

    def oracle_note(self) -> str:
        """What of the session the named oracle gave, for a label ("" where nothing)."""
        parts = ["the scene"] if self.oracle_scene() else []
        if self.oracle_looks() and self.config.verify_steps:
            parts.append("the looks")
        return " and ".join(parts)

    def current_start_scene(self) -> Scene | None:
        """Where a new plan starts: the believed arrangement once execution began."""
        return self.believed_scene() if self.segments else self.scene

    def current_step(self) -> StepState | None:
        """The first step not done or skipped."""
        seg = self.segment
        if seg is None:
            return None
        return next((s for s in seg.steps if not s.status.final), None)

    def settle_moves_done(self) -> list[dict]:
        """The settle moves the robot reported done, in order (``settled`` records)."""
        return [r for r in self.settled if r.get("acted") and r.get("status") == "done"]

    def summary(self, recordings: list[str], goal: tuple[bool, str] | None) -> Summary:
        """Actions and costs planned and executed (each segment's done actions plus its
        return home, by the same replay as planning), replans, and the goal check."""
        steps = [s for seg in self.segments for s in seg.steps]
        first = self.segments[0] if self.segments else None
        # the settle moves the robot reported done, costed apart from the plan's steps
        moves = self.settle_moves_done()
        executed = sum(
            replay(sg.scene, self.done_actions(sg), require_goal=False).cost
            for sg in self.segments
            if self.done_actions(sg)
        )
        return Summary(
            actions_planned=len(first.plan.actions) if first else 0,
            actions_done=sum(s.status is StepStatus.DONE for s in steps),
            actions_skipped=sum(s.status is StepStatus.SKIPPED for s in steps),
            cost_planned=replay(first.scene, first.plan.actions).cost if first else 0.0,
            cost_executed=executed,
            seconds=time.time() - self.started,
            replans=max(0, len(self.segments) - 1),
            recording=recordings,
            goal_reached=None if goal is None else goal[0],
            goal_message="" if goal is None else goal[1],
            oracle=self.oracle_note(),
            settled=bool(self.settled),
            settle_moves=len(moves),
            settle_cost=sum(float(r.get("cost") or 0.0) for r in moves),
        )

    def step_number(self, st: StepState) -> int:
        """1-based number of a step across all segments (the recording's ``step`` timeline)."""
        n = 0
        for seg in self.segments:
            if any(s is st for s in seg.steps):
                return n + st.index + 1
            n += len(seg.steps)
        return n + st.index + 1

    def mark_interrupted(self) -> list[int]:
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


def holding_message(held: str, step: int) -> str:
    """Why a step may not start while the gripper holds something, and what to do."""
    what = (
        "the gripper may still hold an object (its state is unknown)"
        if held == "?"
        else f"the gripper still holds {held!r}"
    )
    return (
        f"step {step}: {what}: hold the object and press o to open the gripper (or take it out "
        "by hand), put it back where the step picks it from, then retry; or skip or replan"
    )

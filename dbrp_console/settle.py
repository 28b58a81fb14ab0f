"""The settle pass in a session (docs/architecture.md, "Settling to the target image"):
once every step of the plan is done, the live camera looks, each object standing on the
table in the target image is aligned between the target image and the look by its
pixels (``vision.align``), and one that lies visibly off is picked where the robot last
let it go and set down again by the shift, through the driver as a step is sent (the
workspace check first). Up to :data:`ROUNDS` looks move objects, one more only checks.

Why: the plan puts each object at perception's reading of the target image, and a
reading of a partly hidden object is biased by what hides it (a knife behind a basket's
wall, read 1.4 cm off); the pixels of the two images are not. An object the operator
corrected on Correct is left alone and named: there the target image disagrees with the
operator on purpose. So is a base that carries something under a planner without
dynamic stacking (the move would carry the stack), and a group of interchangeable
duplicates whose goals are not known filled; otherwise, with such duplicates, each goal
is aligned and the object that fills it now is moved. Plain Python, no Textual:
``Session.settle`` (the Execute screen's key, ``dbrp run --settle``) runs it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any, Protocol

import cv2
import numpy as np

from dbrp_console.model import ConnectConfig, SessionError, SessionState
from dbrp_console.wording import count
from drivers.base import DriverError, StepStatus
from planning.api import PlannerError, stacking_of
from planning.catalogue import Catalogue, default_catalogue
from planning.cost import make_metric, normaliser
from planning.scene import Scene
from planning.validate import PlanError

if TYPE_CHECKING:
    from dbrp_console.capture import CaptureFlow
    from dbrp_console.draft import Draft
    from dbrp_console.executor import Executor
    from dbrp_console.recording import Recorder
    from dbrp_console.store import SessionStore
    from planning.camera import PinholeCamera
    from planning.plan import Action
    from vision.align import Alignment, Footprint
    from vision.perceived import PerceivedScene

# looks that may move objects; the look after them only checks. Two: the pick rule
# assumes the object stands where the robot let it go (a reading bias: one move); one
# bumped by hand across the jaws is re-centred by the grip and needs the second
# (docs/architecture.md, "Settling to the target image")
ROUNDS = 2
PASS_FAULTS: tuple[type[Exception], ...] = (PlanError, cv2.error)  # the pass's own faults

ORACLE_REFUSAL = (
    "settling needs vision perception: the oracle gives the stand-in's ground truth, not a "
    "reading of the target image, so there is nothing to align the table to "
    "(--perception vision, or Capture's perception choice)"
)
FILES_REFUSAL = (
    "settling needs a live camera to look at the table after the plan (the stand-in's, or "
    "an OpenCV one with its camera file); image files hold only the two captures"
)
SCENE_FILE_REFUSAL = (
    "settling aligns the table with the target image, but the objects came from a scene "
    "file: there is no reading of a target image to align to (capture with the camera)"
)


def fault_line(exc: Exception) -> str:
    """What went wrong, on one line: a refusal as it is said; the plan's done steps that
    do not replay, or OpenCV failing on an image (its message spans lines), named so."""
    text = " ".join(str(exc).split())
    if isinstance(exc, PlanError):
        return f"the plan's done steps do not replay for a settle move: {text}"
    if not isinstance(exc, SessionError):
        return f"aligning with the target image failed: {text}"
    return text


def config_refusal(config: ConnectConfig) -> str | None:
    """Why a session of ``config`` can never settle (the oracle, image files), or None:
    what ``dbrp run --settle`` checks before the robot moves."""
    if config.perception == "oracle":
        return ORACLE_REFUSAL
    if config.camera == "files":
        return FILES_REFUSAL
    return None


class Host(Protocol):
    """What the settle pass needs from the session that owns it."""

    state: SessionState
    store: SessionStore
    recorder: Recorder
    capture: CaptureFlow
    executor: Executor

    def save(self) -> None: ...

    def decide(self, text: str, **data: object) -> None: ...

    def emit(self, kind: str, **data: object) -> None: ...


def _cm(v: tuple[float, float]) -> str:
    """A shift in cm, to a millimetre (``+0.0``, never ``-0.0``)."""
    x, y = (round(c * 100, 1) + 0.0 for c in v)
    return f"({x:+.1f}, {y:+.1f}) cm"


@dataclass(frozen=True)
class Settled:
    """One object's alignment in one look of a pass: ``shift`` (m) is where it stands in
    the look less where the target image shows it (None: too little of it in view);
    ``acted``: a move was sent to the robot for it, ``status`` how that ended (``done``,
    ``failed``, ``interrupted``), or ``refused`` with ``acted`` False where the workspace
    check refused the move (nothing was sent, nothing moved); ``pick`` and ``place`` (m)
    and its ``cost`` in the plan's cost model (extra to the plan's)."""

    object: str
    look: int
    shift: tuple[float, float] | None
    score: float | None
    trusted: bool = False  # sure and far enough to move for (``Alignment.trusted``)
    acted: bool = False
    status: str = ""
    message: str = ""
    pick: tuple[float, float] | None = None
    place: tuple[float, float] | None = None
    cost: float = 0.0
    pass_no: int = 1
    stopped: str = ""  # on a pass's last record: why the pass stopped there, if it did
    slot: str | None = None  # the goal it fills, where another object's (interchangeable)

    @property
    def distance(self) -> float | None:
        return None if self.shift is None else float(np.hypot(*self.shift))

    @property
    def back(self) -> tuple[float, float]:
        """The move that sets it where the target image shows it (m): ``-shift``."""
        assert self.shift is not None  # only an alignment is acted on
        return (-self.shift[0], -self.shift[1])

    @property
    def name(self) -> str:
        """The object, and whose goal it fills where that is another object's."""
        return self.object if self.slot is None else f"{self.object} (in {self.slot}'s place)"

    @property
    def label(self) -> str:
        """The move as a step names it (the Execute screen's row)."""
        return f"settle {self.object} by {_cm(self.back)}"

    def line(self) -> str:
        """What was done about it (a move's line; the pass prints one per move)."""
        if self.status == "done":
            return f"{self.name} moved by {_cm(self.back)} (score {self.score:.2f})"
        if self.status == "undone":
            return f"{self.name} set back where it was: {self.message}"
        return f"{self.name} NOT moved by {_cm(self.back)}: {self.status}: {self.message}"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["shift_cm"] = None if self.shift is None else [round(v * 100, 2) for v in self.shift]
        d["score"] = None if self.score is None else round(self.score, 3)
        d["cost"] = round(self.cost, 6)
        if not self.stopped:
            del d["stopped"]  # written only where a pass stopped
        if self.slot is None:
            del d["slot"]  # written only where another object fills the goal
        return d


@dataclass
class SettleResult:
    """A pass: every alignment, the objects left alone (id -> what the operator
    corrected), why it stopped early (a move that did not end done), if it did, and the
    objects it may not move (id -> why: :meth:`Settler.fillers`)."""

    records: list[Settled]
    corrected: dict[str, str]
    stopped: str | None = None
    left_out: dict[str, str] = field(default_factory=dict)

    @property
    def moves(self) -> list[Settled]:
        """The moves sent to the robot (not those the workspace check refused)."""
        return [r for r in self.records if r.acted]

    @property
    def refused(self) -> list[Settled]:
        """The moves the workspace check refused (nothing was sent)."""
        return [r for r in self.records if r.status == "refused"]

    def lines(self) -> list[str]:
        """One line per move sent or refused, then the summary."""
        tried = [r for r in self.records if r.acted or r.status == "refused"]
        return [f"settle: {r.line()}" for r in tried] + [self.summary()]

    def summary(self) -> str:
        """How the table stands against the target image in the pass's last look."""
        from vision.align import MIN_SCORE, MIN_SHIFT

        last = max((r.look for r in self.records), default=0)
        final = [r for r in self.records if r.look == last]
        within = [r for r in final if _within(r)]
        off = [r for r in final if r.trusted]
        unsure = [r for r in final if r.shift is not None and not r.trusted and not _within(r)]
        hidden = [r for r in final if r.shift is None]
        done = sum(r.status == "done" for r in self.moves)
        tried = self.moves or self.refused
        parts = [f"{count(done, 'move')} done" if tried else "nothing to move"]
        if final:
            near = f"{MIN_SHIFT * 1000:.0f} mm"
            parts.append(f"{count(len(within), 'object')} within {near} of the target image")
        if off:
            parts.append(
                "still off: " + ", ".join(f"{r.name} {_cm(r.shift or (0, 0))}" for r in off)
            )
        if unsure:
            parts.append(
                f"not sure enough to move (score below {MIN_SCORE}, or at the search's edge): "
                + ", ".join(f"{r.name} (score {r.score:.2f})" for r in unsure)
            )
        if hidden:
            parts.append("too little in view: " + ", ".join(r.name for r in hidden))
        if self.refused:
            names = dict.fromkeys(r.name for r in self.refused)
            parts.append("refused by the workspace check: " + ", ".join(names))
        if self.corrected:
            parts.append("not settled (corrected by the operator): " + ", ".join(self.corrected))
        if self.left_out:
            parts.append(
                "not settled: " + ", ".join(f"{k} ({why})" for k, why in self.left_out.items())
            )
        head = "settle STOPPED" if self.stopped else "settle"
        return f"{head}: " + "; ".join(parts) + (f" ({self.stopped})" if self.stopped else "")


def _within(r: Settled) -> bool:
    from vision.align import MIN_SCORE, MIN_SHIFT

    d = r.distance
    return d is not None and r.score is not None and d < MIN_SHIFT and r.score >= MIN_SCORE


def corrected_objects(corrections: list[dict], draft: Draft | None) -> dict[str, str]:
    """Each object the operator changed on Correct, with what was changed (the
    correction record keeps the before and after of every edit), and each object no
    detector gave (added by the operator)."""
    out: dict[str, str] = {}
    for c in corrections:
        oid = c.get("object")
        if oid is not None and oid not in out:
            out[str(oid)] = _what(str(c.get("which", "")), c.get("before"), c.get("after"))
    if draft is not None:
        for o in [*draft.initial, *draft.target]:
            if o.detected is None:
                out.setdefault(o.id, "added it")
    return out


def _what(which: str, before: dict | None, after: dict | None) -> str:
    if before is None:
        return "added it"
    if after is None:
        return "deleted it"
    where = "goal" if which == "target" else "start"
    if before.get("cls") != after.get("cls"):
        return "its class"
    if (before.get("x"), before.get("y")) != (after.get("x"), after.get("y")):
        return f"its {where} position"
    if (before.get("w"), before.get("h")) != (after.get("w"), after.get("h")):
        return "its size"
    if before.get("on") != after.get("on"):
        return f"what it stands on at the {where}"
    if before.get("pair") != after.get("pair"):
        return "its pairing"
    return "it"


class Settler:
    """The settle pass of one session (see the module docstring)."""

    def __init__(self, host: Host) -> None:
        self.host = host

    def refusal(self) -> str | None:
        """Why the pass cannot run now, or None (from the session's state only, so the
        Execute screen's footer may ask at every redraw)."""
        state = self.host.state
        ex = self.host.executor
        if state.oracle_scene() or state.oracle_looks():
            return ORACLE_REFUSAL
        if (fault := config_refusal(state.config)) is not None:
            return fault
        draft = state.draft
        if draft is None or not any(o.detected is not None for o in draft.target):
            return SCENE_FILE_REFUSAL
        seg = state.segment
        if seg is None:
            return "no plan executed yet: settling follows the plan's last step"
        st = state.current_step()
        if st is not None:
            return (
                f"step {state.step_number(st)} is {st.status.value}: settle once every step "
                "of the plan is done (or skipped)"
            )
        if state.mismatch:
            return "the camera saw a difference: replan (l) or accept the belief (g) first"
        if ex.driver is None:
            return "no robot connected: connect first"
        if state.config.camera == "stand-in" and ex.driver.camera is None:
            return (
                "settling looks with the stand-in's camera, but the connected robot "
                f"({ex.driver.name}) has none: connect the stand-in, or use an OpenCV "
                "camera with its camera file"
            )
        if ex.running is not None or ex.in_run or ex.extra is not None or ex.replanning:
            return "the robot is busy: settle when it has stopped"
        return None

    def last_summary(self) -> str | None:
        """The last pass's summary line (None before one), from the session record: what
        Execute and Finish show."""
        state = self.host.state
        if not state.settled:  # no pass yet: nothing to replay the plan for
            return None
        corrected = corrected_objects(state.corrections, state.draft)
        try:
            _, left = self.fillers()
        except (SessionError, PlanError):  # nothing executed, or a belief that cannot be
            left = {}
        return last_summary(state.settled, corrected, left)

    def run(self) -> SettleResult:
        """The pass (blocking; call from a worker): look, align, move what is trusted,
        look again; recorded as ``settle`` events and kept in ``state.settled``. A look
        or a move that cannot be sent once something has moved ends the pass with that
        reason; before, it is raised (:class:`SessionError`), and so is a fault of the
        pass itself (the plan's done steps that do not replay, OpenCV failing on an image),
        with a one-line reason."""
        if (why := self.refusal()) is not None:
            raise SessionError(why)
        try:
            return self._run()
        except PASS_FAULTS as exc:
            raise SessionError(fault_line(exc)) from None

    def _run(self) -> SettleResult:
        host, state = self.host, self.host.state
        pair = host.capture.pair_reading()
        target, target_cam = self._target()
        corrected = corrected_objects(state.corrections, state.draft)
        rec = host.recorder
        rec.set_step(sum(len(sg.steps) for sg in state.segments) + 1)
        pass_no = 1 + max((int(r.get("pass_no", 1)) for r in state.settled), default=0)
        fill, left = self.fillers()
        host.decide(f"settle to the target image (pass {pass_no})")
        for oid, what in corrected.items():
            rec.event(
                "settle",
                f"not settling {oid}: the operator corrected {what} (the target image "
                "disagrees on purpose)",
                object=oid,
            )
        for oid, why in left.items():
            rec.event("settle", f"not settling {oid}: {why}", object=oid)
        result = SettleResult([], corrected, left_out=left)
        try:
            self._rounds(result, pair, target, target_cam, pass_no, fill)
        except (SessionError, *PASS_FAULTS) as exc:  # the camera or the robot refused
            why = fault_line(exc)
            if not result.moves:
                rec.event("settle", f"settle not run to its end: {why}", level="WARN")
                raise SessionError(why) from None
            result.stopped = why
        finally:  # whatever moved is kept
            # the list built whole first: the UI thread may render between two appends
            records = [r.to_dict() for r in result.records]
            if result.stopped and records:  # so that the summary read back says it too
                records[-1]["stopped"] = result.stopped
            state.settled.extend(records)
            host.save()
            host.emit("step", index=-1)
        rec.event(
            "settle",
            result.summary(),
            level="WARN" if result.stopped else "INFO",
            moves=len(result.moves),
            cost=round(sum(r.cost for r in result.moves if r.status == "done"), 6),
        )
        return result

    def _rounds(
        self,
        result: SettleResult,
        pair: PerceivedScene,
        target: np.ndarray,
        target_cam: PinholeCamera,
        pass_no: int,
        fill: dict[str, str],
    ) -> None:
        """Up to :data:`ROUNDS` looks that move what is trusted, then one that only
        checks; over at a look that moves nothing, or at a move that did not end done.
        Each goal (``fill``'s slot) is aligned where the target image shows it, and the
        object that fills it now is the one moved. Each look first checks the last
        look's moves (``vision.align.confirmed``); one it does not confirm is set back,
        and its goal left alone for the rest of the pass."""
        from vision.align import confirmed

        state = self.host.state
        seg = state.segment
        assert seg is not None  # refusal() saw a plan
        scene, actions = seg.scene, state.done_actions(seg)
        on_table = {o.id for o in state.believed_scene().objects if o.start.on is None}
        alone = set(result.corrected) | set(result.left_out)
        slots = {slot for slot, oid in fill.items() if oid in on_table and not {slot, oid} & alone}
        places = self._settled_places()
        arm = self._arm_cell(scene)
        first_index = sum(len(sg.steps) for sg in state.segments) + len(
            settle_rows(state.settled)
        )  # a settle move's step index follows the plan's and the earlier passes' moves
        unsure: dict[str, tuple[float, Settled]] = {}  # the last look's moves, by goal
        frozen: set[str] = set()  # goals whose move was set back: seen, not moved again
        for look_no in range(1, ROUNDS + 3):  # a look after a set-back, at most
            look, cam = self.host.capture.snapshot(self._image_name(), "settling")
            found = self._align(pair, target, target_cam, look, cam, slots)
            self._record_look(look_no, found, fill)
            for slot, (far, done) in unsure.items():  # the moves of the last look, checked
                a = found.pop(slot, None)
                if confirmed(far, a):
                    found[slot] = a
                    continue
                index = first_index + len(result.moves)
                r, arm = self._undo(done, a, look_no, scene, actions, index, arm)
                result.records.append(r)
                frozen.add(slot)
                if r.status != "undone":
                    result.stopped = f"{r.object}: {r.status}: {r.message}"
                    return
                assert done.pick is not None  # _undo picked it there
                places[r.object] = done.pick
            set_back = bool(unsure) and any(
                r.status == "undone" and r.look == look_no for r in result.records
            )
            unsure = {}
            moved = 0
            for slot, a in found.items():
                oid = fill[slot]
                other = None if slot == oid else slot
                if a is None:
                    result.records.append(
                        Settled(oid, look_no, None, None, pass_no=pass_no, slot=other)
                    )
                    continue
                r = Settled(oid, look_no, a.shift, a.score, a.trusted, pass_no=pass_no, slot=other)
                if look_no > ROUNDS or not a.trusted or slot in frozen:
                    result.records.append(r)
                    continue
                index = first_index + len(result.moves)
                r, arm = self._move(r, scene, actions, self._pick(oid, pair, places), index, arm)
                result.records.append(r)
                if r.status == "refused":  # the robot did not move: the others may still
                    continue
                if r.status != "done" or r.place is None:
                    result.stopped = f"{oid}: {r.status}: {r.message}"
                    return
                places[oid] = r.place
                unsure[slot] = (a.distance, r)
                moved += 1
            if not moved and not set_back:  # a set-back is looked at once more
                return

    # ------------------------------------------------------------ parts

    def _target(self) -> tuple[np.ndarray, PinholeCamera]:
        """The captured target image and its camera, from the session folder."""
        from planning.camera import CameraFileError, load_camera

        state, store = self.host.state, self.host.store
        image, camera = state.images.get("target"), state.cameras.get("target")
        if image is None or camera is None:
            raise SessionError(
                "the target image or its camera is not in the session: capture again to settle"
            )
        img = cv2.imread(str(store.path(image)), cv2.IMREAD_COLOR)
        if img is None:
            raise SessionError(f"{store.path(image)}: the target image cannot be read")
        try:
            return img, load_camera(store.path(camera))
        except (CameraFileError, OSError) as exc:
            raise SessionError(f"the target image's camera: {exc}") from None

    def _image_name(self) -> str:
        taken = sum(name.startswith("settle-") for name in self.host.state.images)
        return f"settle-{taken + 1}"

    def _align(
        self,
        pair: PerceivedScene,
        target: np.ndarray,
        target_cam: PinholeCamera,
        look: np.ndarray,
        cam: PinholeCamera,
        ids: set[str],
    ) -> dict[str, Alignment | None]:
        """The alignments of the objects in ``ids`` that stand on the table in the target
        image (as ``vision.align.align_pair`` aligns them, the others masked). Every
        object of the pair still hides what it hides, so all of them are the others, and
        so is each object the operator added to the target on Correct: the pair reading
        lacks it, but the target image shows it where the operator put it."""
        from vision.align import align_pair

        cat = default_catalogue()
        added = added_footprints(self.host.state.draft, {o.id for o in pair.objects}, cat)
        return align_pair(pair, target, target_cam, look, cam, cat, added, ids)

    def _record_look(
        self, look_no: int, found: dict[str, Alignment | None], fill: dict[str, str]
    ) -> None:
        """One ``settle`` event per look: every object's shift and score (by the object
        that fills the goal, and whose goal where that is another object's)."""
        parts: list[str] = []
        data: dict[str, dict | None] = {}
        for slot, a in found.items():
            oid = fill.get(slot, slot)
            name = oid if oid == slot else f"{oid} (in {slot}'s place)"
            if a is None:
                parts.append(f"{name}: too little in view")
                data[oid] = None if oid == slot else {"slot": slot}
                continue
            parts.append(f"{name} {_cm(a.shift)} (score {a.score:.2f})")
            shift = [round(v * 100, 2) for v in a.shift]
            data[oid] = {"shift_cm": shift, "score": round(a.score, 3), "trusted": a.trusted}
            if oid != slot:
                data[oid]["slot"] = slot
        self.host.recorder.event(
            "settle",
            f"look {look_no} against the target image: " + ("; ".join(parts) or "nothing to align"),
            alignments=data,
        )

    def _move(
        self,
        r: Settled,
        scene: Scene,
        actions: list[Action],
        pick: tuple[float, float],
        index: int,
        arm: tuple[int, int],
    ) -> tuple[Settled, tuple[int, int]]:
        """Set ``r.object`` down ``-shift`` from ``pick`` (where it was let go), once the
        workspace check allows the move; the record of how it ended, and the arm's cell
        after it."""
        from drivers.steps import shift_step

        assert r.shift is not None and r.score is not None
        step = shift_step(scene, actions, r.object, pick, r.back, index)
        drv = self.host.executor.driver
        if drv is None:
            raise SessionError("no robot connected: connect first")
        cost, after = 0.0, arm
        try:
            drv.check_steps([step])
        except DriverError as exc:  # the workspace refuses it: nothing moved
            status, message = "refused", f"the workspace check refuses it: {exc}"
        else:
            report = self.host.executor.run_extra(step, f"settle {r.object}")
            status, message = report.status.value, report.message
            if report.status is StepStatus.DONE:
                cost, after = _move_cost(scene, arm, step.pick, step.place)
        r = replace(
            r, acted=status != "refused", status=status, message=message, pick=step.pick,
            place=step.place, cost=cost,
        )  # fmt: skip
        self.host.recorder.event(
            "settle",
            r.line(),
            level="INFO" if status == "done" else "WARN",
            object=r.object,
            shift_cm=[round(v * 100, 2) for v in r.shift],
            score=round(r.score, 3),
            status=status,
            cost=round(cost, 6),
        )
        return r, after

    def _undo(
        self,
        done: Settled,
        seen: Alignment | None,
        look_no: int,
        scene: Scene,
        actions: list[Action],
        index: int,
        arm: tuple[int, int],
    ) -> tuple[Settled, tuple[int, int]]:
        """Set back a move the next look does not confirm (``vision.align.confirmed``: it
        was made on a wrong match): picked where it was set down, set where it was
        picked; the record (status ``undone``) and the arm's cell after it."""
        from drivers.steps import shift_step

        assert done.pick is not None and done.place is not None
        back = (done.pick[0] - done.place[0], done.pick[1] - done.place[1])
        step = shift_step(scene, actions, done.object, done.place, back, index)
        step = replace(step, description=f"undo: settle {done.object}")
        report = self.host.executor.run_extra(step, f"undo settle {done.object}")
        cost, after = 0.0, arm
        if report.status is StepStatus.DONE:
            cost, after = _move_cost(scene, arm, step.pick, step.place)
            status, message = "undone", "the look after the move does not confirm it"
        else:
            status, message = f"undo {report.status.value}", report.message
        shift, score = (None, None) if seen is None else (seen.shift, seen.score)
        r = Settled(
            done.object, look_no, shift, score, False, True, status, message, step.pick,
            step.place, cost, done.pass_no, slot=done.slot,
        )  # fmt: skip
        self.host.recorder.event(
            "settle", r.line(), level="WARN", object=r.object, status=status, cost=round(cost, 6)
        )
        return r, after

    def fillers(self) -> tuple[dict[str, str], dict[str, str]]:
        """Which object fills each goal now (slot -> object) and the objects the pass may
        not move (id -> why): :func:`goal_fillers` and :func:`static_bases` on the believed
        arrangement after the executed plan's done steps."""
        state = self.host.state
        seg = state.segment
        if seg is None:
            raise SessionError("no plan executed yet: settling follows the plan's last step")
        believed = state.believed_scene()
        fill, left = goal_fillers(seg.scene, believed)
        for oid, why in static_bases(seg.plan.planner, believed).items():
            left.setdefault(oid, why)
        return fill, left

    def _pick(
        self, oid: str, pair: PerceivedScene, places: dict[str, tuple[float, float]]
    ) -> tuple[float, float]:
        """Where the robot last let ``oid`` go: an earlier settle move's place, else the
        place of its last done move (gripped there again, it is held with the same
        offset); never moved, where the capture read it (or, after a replan from a look,
        the cell the look put it in)."""
        from drivers.steps import plan_to_steps

        if oid in places:
            return places[oid]
        state = self.host.state
        for seg in reversed(state.segments):
            done = state.done_actions(seg)
            ks = [k for k, a in enumerate(done) if a.object == oid and a.kind == "move"]
            if ks:
                return plan_to_steps(seg.scene, done)[ks[-1]].place
        first, last = state.segments[0].scene, state.segments[-1].scene
        if first.obj(oid).start == last.obj(oid).start:
            o = next((p for p in pair.objects if p.id == oid), None)
            if o is not None:
                return (float(o.initial.xy[0]), float(o.initial.xy[1]))
        cell = last.obj(oid).start.at
        assert cell is not None  # only objects standing on the table are settled
        return last.cell_to_m(cell)

    def _settled_places(self) -> dict[str, tuple[float, float]]:
        """Where earlier passes set each object down (a second pass picks it there)."""
        out: dict[str, tuple[float, float]] = {}
        for r in self.host.state.settle_moves_done():
            if r.get("place"):
                out[str(r["object"])] = (float(r["place"][0]), float(r["place"][1]))
        return out

    def _arm_cell(self, scene: Scene) -> tuple[int, int]:
        """Where the plan's cost leaves the arm before it goes home: the last place of an
        earlier pass, else of the last done step, else home."""
        from drivers.steps import plan_to_steps

        state = self.host.state
        done_settles = state.settle_moves_done()
        if done_settles:
            return scene.m_to_cell(tuple(done_settles[-1]["place"]))
        for seg in reversed(state.segments):
            done = state.done_actions(seg)
            if done:
                return scene.m_to_cell(plan_to_steps(seg.scene, done)[-1].place)
        return scene.home_cell


def goal_fillers(scene: Scene, believed: Scene) -> tuple[dict[str, str], dict[str, str]]:
    """Which object fills each goal of ``scene`` in the believed arrangement (``believed``:
    ``scene`` with its start moved there): slot -> object. A goal is its own object's,
    except in an interchangeable group (docs/architecture.md, "Interchangeable objects"),
    where a plan may fill one member's goal with another: there each goal on the table
    is filled by the one member the belief has on the table at that goal's cell (members
    share a footprint, so two cannot stand there). Where some goal of a group has no
    such member (a step skipped), which fills which is not known: every member of the
    group is left out (the second value, id -> why)."""
    fill = {o.id: o.id for o in scene.objects}
    unsure: dict[str, str] = {}
    for group in scene.interchangeable:
        got: dict[str, str] = {}
        for slot in group:
            at = scene.obj(slot).goal.at
            if at is None:
                continue  # a goal on another object: not aligned on the table
            here = [m for m in group if _on_table_at(believed, m, at)]
            if len(here) != 1:
                break
            got[slot] = here[0]
        else:
            fill.update(got)
            continue
        for m in group:
            others = ", ".join(x for x in group if x != m)
            unsure[m] = f"interchangeable with {others}: which fills which goal is not known"
    return fill, unsure


def static_bases(planner: str, believed: Scene) -> dict[str, str]:
    """The objects on the table that carry another in the believed arrangement, each with
    why it may not move, where the executed plan's ``planner`` does not move stacks
    (``planning.api.stacking_of``: under static stacking, ``+ss``, an object that carries
    another may not move; without stacking, ``strap`` or ``mcts``, no stack is moved
    either; docs/architecture.md, "Stacking rules"): a settle move would carry the stack
    along. None under dynamic stacking (``+ds``), where a stack rides along as in a step."""
    try:
        mode: str | None = stacking_of(planner)
    except PlannerError:  # a plan from elsewhere: its stacking is not known
        mode = None
    if mode == "ds":
        return {}
    how = {"ss": "static stacking", "ns": "no stacking"}.get(mode or "", "stacking not known")
    who = planner or "the plan's planner"
    out: dict[str, str] = {}
    for o in believed.objects:
        base = o.start.on
        if base is not None and believed.obj(base).start.on is None and base not in out:
            out[base] = f"it carries {o.id}, and under {who} ({how}) a stack does not move"
    return out


def _on_table_at(scene: Scene, oid: str, cell: tuple[int, int]) -> bool:
    start = scene.obj(oid).start
    return start.on is None and start.at is not None and tuple(start.at) == tuple(cell)


def added_footprints(draft: Draft | None, known: set[str], cat: Catalogue) -> list[Footprint]:
    """Where the target image shows each target object of ``draft`` that is not in
    ``known`` (the pair reading's ids): the objects the operator added, as the draft puts
    them (its position and size, its class's heights on what it stands on)."""
    from vision.align import Footprint
    from vision.geometry import heights

    if draft is None:
        return []
    objs = [o for o in draft.target if o.cls in cat.classes]
    index = {o.id: k for k, o in enumerate(objs)}
    bottoms, tops = heights([o.cls for o in objs], [index.get(o.on or "") for o in objs], cat)
    return [
        Footprint((o.x, o.y), (o.w, o.h), bottoms[k], tops[k])
        for k, o in enumerate(objs)
        if o.id not in known
    ]


def _move_cost(
    scene: Scene, arm: tuple[int, int], pick: tuple[float, float], place: tuple[float, float]
) -> tuple[float, tuple[int, int]]:
    """A settle move's cost in the plan's model (docs/architecture.md, "Cost"), at the
    planner's resolution: the way from the arm to the pick and on to the place, the
    pick-and-place, and the longer (or shorter) way home from there, so that the moves
    of a pass sum to what they add to the plan's cost. Returns it and the arm's cell."""
    metric = make_metric(scene.mode, scene.grid)
    nu = normaliser(scene.grid)
    a, b, home = scene.m_to_cell(pick), scene.m_to_cell(place), scene.home_cell
    cost = nu * (metric.d(arm, a) + metric.d(a, b)) + scene.pick_place_cost
    cost += nu * (metric.d(b, home) - metric.d(arm, home))
    return cost, b


def settle_rows(settled: list[dict]) -> list[Settled]:
    """The settle moves of every pass, in order (the Execute screen's extra rows), from
    the session record."""
    return [r for r in map(_from_dict, settled) if r.acted]


def last_summary(
    settled: list[dict], corrected: dict[str, str], left_out: dict[str, str] | None = None
) -> str | None:
    """The summary line of the last pass (None before one), from the session record;
    ``corrected``: the objects left alone (:func:`corrected_objects`); ``left_out``: those
    the pass may not move (:meth:`Settler.last_summary` gives both)."""
    if not settled:
        return None
    last = max(int(r.get("pass_no", 1)) for r in settled)
    records = [_from_dict(r) for r in settled if int(r.get("pass_no", 1)) == last]
    return SettleResult(records, corrected, _stopped(records), dict(left_out or {})).summary()


def _stopped(records: list[Settled]) -> str | None:
    """Why the pass stopped early: its move that was sent and did not end done (a move
    the workspace check refused stops nothing: the pass goes on), or what its last
    record says stopped it (a look that failed)."""
    if said := next((r.stopped for r in reversed(records) if r.stopped), ""):
        return said
    bad = [r for r in records if r.acted and r.status not in ("done", "refused")]
    return f"{bad[-1].object}: {bad[-1].status}: {bad[-1].message}" if bad else None


def _from_dict(d: dict) -> Settled:
    shift = d.get("shift")
    pick, place = d.get("pick"), d.get("place")
    return Settled(
        object=str(d["object"]),
        look=int(d["look"]),
        shift=None if shift is None else (float(shift[0]), float(shift[1])),
        score=None if d.get("score") is None else float(d["score"]),
        trusted=bool(d.get("trusted")),
        # a refused move was never sent (records written before that was so said acted)
        acted=bool(d.get("acted")) and d.get("status") != "refused",
        status=str(d.get("status", "")),
        message=str(d.get("message", "")),
        pick=None if pick is None else (float(pick[0]), float(pick[1])),
        place=None if place is None else (float(place[0]), float(place[1])),
        cost=float(d.get("cost") or 0.0),
        pass_no=int(d.get("pass_no", 1)),
        stopped=str(d.get("stopped") or ""),
        slot=None if d.get("slot") is None else str(d["slot"]),
    )

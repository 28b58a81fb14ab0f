"""The closed loop (docs/architecture.md, "Closed loop"): after each step the camera
looks, the table it sees is compared with the arrangement the session believes, and a
difference stops the session until the operator (or ``--auto-replan K``) replans from
the seen table, or accepts the belief and goes on. A look's own miss of an object that an
earlier look saw at that very place, or that the robot has just set there, is noted but
does not stop the session (``lookcheck.as_misses``: a thin spoon behind a basket's wall
comes and goes between looks); so is a miss of an object that the capture's perception read
only faintly in the initial image, kept on the target image's word, where it still
stands (``lookcheck.faint_sightings``). Plain Python: the Execute screen only toggles it and
shows the differences."""

from __future__ import annotations

from dataclasses import asdict
from typing import TYPE_CHECKING, Protocol

from dbrp_console.lookcheck import (
    Difference,
    Sighting,
    TableObject,
    as_misses,
    believed_table,
    compare,
    faint_sightings,
    scene_from_seen,
    sighting,
    sightings,
)
from dbrp_console.model import ORACLE_TAG, SessionError, SessionState, StepState
from dbrp_console.wording import count
from drivers.base import StepStatus
from planning.scene import Scene, check_scene
from planning.separate import separate
from vision.consensus import KEEP

if TYPE_CHECKING:
    from dbrp_console.capture import CaptureFlow
    from dbrp_console.recording import Recorder


class Host(Protocol):
    state: SessionState
    recorder: Recorder
    capture: CaptureFlow

    def save(self) -> None: ...

    def decide(self, text: str, **data: object) -> None: ...

    def emit(self, kind: str, **data: object) -> None: ...


class ClosedLoop:
    def __init__(self, host: Host) -> None:
        self.host = host
        self.seen: list[TableObject] = []  # what the last look saw
        self.looks = 0
        # the last look's differences that did not stop the run (shown, dimmed, on the
        # Execute screen beside the serious ones; in memory only, as the sightings)
        self.notes: list[str] = []
        # believed objects a look found at their believed place, or the robot set there,
        # since the last replan from the seen table (in memory only: a resumed session
        # starts with none, so it shows more differences, never fewer)
        self.sighted: set[Sighting] = set()
        # the capture's faint readings (None: not taken from the draft yet; empty after a
        # replan from the seen table, whose readings are a look's own)
        self.faint: set[Sighting] | None = None

    @property
    def enabled(self) -> bool:
        return bool(self.host.state.config.verify_steps)

    def set_enabled(self, on: bool) -> None:
        self.host.state.config.verify_steps = on
        self.host.decide(f"look after every step: {'on' if on else 'off'}")
        self.host.save()

    def check(self, st: StepState, number: int) -> list[Difference]:
        """Look at the table after step ``number`` and compare it with the belief; the
        serious differences are kept in the session (``state.mismatch``) until dealt
        with and returned; the others (a class read otherwise within its stacking group,
        a look's own miss of a sighted object) are recorded as notes only."""
        placed = st.action.object if st.status is StepStatus.DONE else None
        diffs = self._compare(f"after step {number}", f"after-step-{number}", placed)
        self.host.emit("step", index=st.index)
        return diffs

    def look_now(self) -> list[Difference]:
        """Look at the table on the operator's word (``w`` on Execute), whether or not
        looking after steps is on: after an abort, a release or a hand that set something
        right, the belief may be wrong where no step says so. Its differences are kept
        just as a step's look's are, so a replan (``l``) then starts from the seen table
        and ``g`` accepts the belief."""
        taken = sum(name.startswith("look-") for name in self.host.state.images)
        diffs = self._compare("on request", f"look-{taken + 1}", None)
        self.host.emit("decision", text="looked on request")
        return diffs

    def _compare(self, when: str, image: str, placed: str | None) -> list[Difference]:
        """One look (stored as ``images/IMAGE.png``) against the belief, recorded as
        ``verify`` events that begin with ``when``; ``placed``: the object the robot has
        just let go of, sighted where it stands."""
        state = self.host.state
        self.seen = self.host.capture.look(image)
        self.looks += 1
        believed = believed_table(state.believed_scene(), self.corrected_classes())
        if placed is not None:  # the robot held the object and let go there
            self.sighted |= {sighting(b) for b in believed if b.id == placed}
        if self.faint is None:
            self.faint = self._capture_faint()
        found = as_misses(compare(self.seen, believed), believed, self.sighted, self.faint)
        self.sighted |= sightings(believed, found)
        diffs = [d for d in found if d.serious]
        state.mismatch = [asdict(d) for d in diffs]
        rec = self.host.recorder
        who = self.who()
        if diffs:
            rec.event(
                "verify",
                f"{when}: {who} sees {count(len(diffs), 'difference')} from the "
                "believed arrangement; stopped",
                level="WARN",
                differences=[d.message for d in diffs],
            )
            for d in diffs:
                rec.event("verify", f"  {d.kind}: {d.message}", level="WARN")
        else:
            rec.event(
                "verify",
                f"{when}: {who} sees the believed arrangement ({count(len(self.seen), 'object')})",
            )
        tag = f" [{ORACLE_TAG}]" if self._oracle() else ""
        self.notes = [f"not stopping for ({d.kind}): {d.message}" for d in found if not d.serious]
        for note in self.notes:
            rec.event("verify", f"  {note}{tag}")
        self.host.save()
        return diffs

    def _oracle(self) -> bool:
        return getattr(self.host.state.config, "perception", "vision") == "oracle"

    def who(self) -> str:
        """Who looks, as the verify lines say it: the camera, or the named oracle."""
        return f"the camera ({ORACLE_TAG})" if self._oracle() else "the camera"

    def forget(self) -> None:
        """Drop the sightings: after a replan from the seen table, its readings are the
        belief and nothing is sighted yet."""
        self.sighted = set()
        self.faint = set()
        self.notes = []

    def corrected_classes(self) -> dict[str, set[str]]:
        """Per initial object whose class the operator corrected, the class the capture's
        detector gave it: a look (the same detector) sees it so, and must still know it
        as the corrected object (an apple corrected to a pear is read as an apple)."""
        draft = self.host.state.draft
        if draft is None:
            return {}
        return {
            o.id: {str(o.detected["cls"])}
            for o in draft.initial
            if o.detected is not None and o.detected.get("cls") not in (None, o.cls)
        }

    def _capture_faint(self) -> set[Sighting]:
        """The objects that the capture's perception scored below a look's threshold in
        the initial image, at their places, where the operator left them where they were
        detected; only while the first plan runs (a replan's readings are a look's own)."""
        state = self.host.state
        if state.draft is None or len(state.segments) != 1:
            return set()
        scores = {
            o.id: float(o.detected["score"])
            for o in state.draft.initial
            if o.detected is not None
            and "score" in o.detected
            and (o.x, o.y, o.on) == (o.detected.get("x"), o.detected.get("y"), o.detected.get("on"))
        }
        return faint_sightings(believed_table(state.segments[0].scene), scores, KEEP)

    @property
    def differences(self) -> list[str]:
        return [str(d.get("message", d)) for d in self.host.state.mismatch]

    def accept(self) -> None:
        """Go on with the belief as it is (the operator judged the look wrong)."""
        if not self.host.state.mismatch:
            raise SessionError("no difference to accept")
        self.host.decide(
            "the operator accepts the believed arrangement over the camera's look",
            differences=self.differences,
        )
        self.host.state.mismatch = []
        self.host.save()

    def seen_scene(self) -> Scene:
        """The believed scene with its start moved to what the last look saw; stacks
        the look put a cell or two into each other are moved apart, and said so."""
        if not self.host.state.mismatch:
            raise SessionError("the camera saw no difference: nothing to replan from")
        if not self.seen:
            raise SessionError("no look to replan from (look again: the step toggle on Execute)")
        try:
            scene = scene_from_seen(
                self.host.state.believed_scene(), self.seen, self.corrected_classes()
            )
        except ValueError as exc:
            raise SessionError(str(exc)) from None
        scene, mended = separate(scene, "start")  # a look's few millimetres of overlap
        for note in mended:
            self.host.decide(f"the seen table mended: {note}")
        problems = check_scene(scene)
        if problems:
            raise SessionError("the seen table is not a valid start: " + "; ".join(problems))
        return scene

"""The settle pass: after the plan has run, each object standing on the table is
compared with the target image by its pixels (``vision.align``), and one that lies
visibly off where the target image shows it is picked where the robot set it down and
set down again by that shift (docs/architecture.md, "Settling to the target image").

The plan puts each object at perception's reading of the target image. Where that
reading is off (a knife 38 % visible behind a basket's wall, read 1.4 cm off: task 20 of
seed 12), the plan's goal is off too, and neither the plan nor a reading of the final
look can tell. The alignment of the two images can: a correctly placed object looks in
the final look as it does in the target image.

Only shifts the alignment is sure of are acted on: at least :data:`MIN_SHIFT` (half the
goal check's 1 cm), a correlation of at least :data:`MIN_SCORE`, and inside the search
(a best shift on the search's border is a sign of a wrong match, not of a far move).
The stand-in keeps the offset of its grip, so picking an object exactly where it was
released and setting it down ``-shift`` further moves it by ``-shift``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from drivers.base import DriverError, Step, StepStatus
from drivers.steps import plan_to_steps
from planning.catalogue import Catalogue, default_catalogue
from planning.plan import Action
from planning.scene import Scene, resolve_positions
from vision.align import RESOLUTION, SEARCH, Alignment, Footprint, align
from vision.perceived import PerceivedObject, PerceivedScene

MIN_SHIFT = 0.005  # m: a shift below half the goal tolerance is left alone
MIN_SCORE = 0.7  # least correlation of the object's pixels for a shift to be acted on
ROUNDS = 2  # looks that may move objects (the last look only checks)


@dataclass(frozen=True)
class Settled:
    """One object's alignment in one look: the shift (m) and how sure it is, and
    whether it was acted on (and how that step ended)."""

    object: str
    look: int
    shift: tuple[float, float] | None
    score: float | None
    acted: bool
    status: str = ""

    def to_dict(self) -> dict:
        shift = None if self.shift is None else [round(v * 100, 2) for v in self.shift]
        return {
            "object": self.object,
            "look": self.look,
            "shift_cm": shift,
            "score": None if self.score is None else round(self.score, 3),
            "acted": self.acted,
            "status": self.status,
        }


def footprint(o: PerceivedObject, cat: Catalogue) -> Footprint:
    """Where the target image shows ``o``: its reading, footprint and height."""
    v = o.target
    return Footprint(tuple(v.xy), tuple(o.size), max(0.0, v.top_z - cat.get(o.cls).height), v.top_z)


def trusted(a: Alignment | None) -> bool:
    """Whether ``a`` is sure enough, and far enough, to act on."""
    if a is None or a.score < MIN_SCORE or a.distance < MIN_SHIFT:
        return False
    edge = SEARCH - 2 * RESOLUTION
    return abs(a.shift[0]) < edge and abs(a.shift[1]) < edge


def alignments(
    pair: PerceivedScene,
    target: np.ndarray,
    target_camera,
    look: np.ndarray,
    look_camera,
    cat: Catalogue | None = None,
) -> dict[str, Alignment | None]:
    """Every object of ``pair`` that stands on the table in the target image, aligned
    between the target image and ``look``."""
    cat = cat or default_catalogue()
    feet = {o.id: footprint(o, cat) for o in pair.objects}
    out: dict[str, Alignment | None] = {}
    for o in pair.objects:
        if o.target.on is not None:
            continue
        others = [f for k, f in feet.items() if k != o.id]
        out[o.id] = align(target, target_camera, look, look_camera, feet[o.id], others)
    return out


def settle_step(
    scene: Scene, actions: list[Action], steps: list[Step], oid: str, pair: PerceivedScene, shift
) -> Step:
    """The pick-and-place that moves ``oid`` (and what stands on it) by ``-shift`` after
    ``actions`` have run: picked where the robot last let it go (where it was read at
    the start, if the plan never moved it), set down ``-shift`` from there."""
    goal = resolve_positions(scene, "goal")[oid]
    step = plan_to_steps(scene, [*actions, Action("move", oid, to=goal)])[-1]
    moved = [s for s in steps if s.object == oid and s.kind == "move"]
    if moved:
        pick = moved[-1].place
    else:
        pick = tuple(next(o.initial.xy for o in pair.objects if o.id == oid))
    place = (pick[0] - shift[0], pick[1] - shift[1])
    return replace(
        step,
        index=len(steps),
        pick=(float(pick[0]), float(pick[1])),
        place=(float(place[0]), float(place[1])),
        description=f"settle {oid} by ({-shift[0] * 100:+.1f}, {-shift[1] * 100:+.1f}) cm",
    )


def settle(
    sim, rig, rng, target: np.ndarray, target_camera, scene: Scene, actions, steps, pair
) -> list[Settled]:
    """Align, move what is sure and off, and look again (up to :data:`ROUNDS` looks
    that move; the look after the last moves only checks). Returns every alignment."""
    cat = default_catalogue()
    log: list[Settled] = []
    done: list[Step] = list(steps)
    for look_no in range(1, ROUNDS + 2):
        look = sim.shoot(rig, rng)
        found = alignments(pair, target, target_camera, look, rig.camera, cat)
        acting = look_no <= ROUNDS
        moved = 0
        for oid, a in found.items():
            if a is None:
                log.append(Settled(oid, look_no, None, None, False, "too little of it in view"))
                continue
            if not (acting and trusted(a)):
                log.append(Settled(oid, look_no, a.shift, a.score, False))
                continue
            step = settle_step(scene, actions, done, oid, pair, a.shift)
            try:
                sim.check_steps([step])
            except DriverError as exc:  # the workspace refuses it
                log.append(Settled(oid, look_no, a.shift, a.score, False, f"refused: {exc}"))
                continue
            rep = sim.execute(step)
            if sim.holding is not None:
                sim.release()
            log.append(Settled(oid, look_no, a.shift, a.score, True, rep.status.value))
            if rep.status != StepStatus.DONE:
                return log
            done.append(step)
            moved += 1
        if not moved:
            break
    return log

"""The settle pass of the pipeline benchmark: after the plan has run, each object
standing on the table is compared with the target image by its pixels
(``vision.align``), and one that lies visibly off where the target image shows it is
picked where the robot set it down and set down again by that shift
(docs/architecture.md, "Settling to the target image").

The plan puts each object at perception's reading of the target image. Where that
reading is off (a knife 38 % visible behind a basket's wall, read 1.4 cm off: task 20 of
seed 12), the plan's goal is off too, and neither the plan nor a reading of the final
look can tell. The alignment of the two images can: a correctly placed object looks in
the final look as it does in the target image. Only a trusted shift is acted on
(``vision.align.Alignment.trusted``); the stand-in keeps the offset of its grip, so
picking an object exactly where it was released and setting it down ``-shift`` further
moves it by ``-shift``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drivers.base import DriverError, Step, StepReport, StepStatus
from drivers.steps import shift_step
from planning.catalogue import default_catalogue
from planning.plan import Action
from planning.scene import Scene
from vision.align import align_pair
from vision.perceived import PerceivedScene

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


def pick_point(steps: list[Step], oid: str, pair: PerceivedScene) -> tuple[float, float]:
    """Where the robot last let ``oid`` go (where it was read at the start, if no step
    moved it): gripped there again, it is held with the same offset."""
    moved = [s for s in steps if s.object == oid and s.kind == "move"]
    if moved:
        return moved[-1].place
    x, y = next(o.initial.xy for o in pair.objects if o.id == oid)
    return (x, y)


def settle(
    sim,
    rig,
    rng,
    target: np.ndarray,
    target_camera,
    scene: Scene,
    actions: list[Action],
    steps: list[Step],
    pair: PerceivedScene,
    run_step: Callable[[Step], StepReport],
) -> list[Settled]:
    """Align, move what is trusted (each move through ``run_step``, which runs and
    referees it as the plan's steps are), and look again: up to :data:`ROUNDS` looks
    that move, then one that only checks. Returns every alignment."""
    cat = default_catalogue()
    log: list[Settled] = []
    done: list[Step] = list(steps)
    for look_no in range(1, ROUNDS + 2):
        look = sim.shoot(rig, rng)
        found = align_pair(pair, target, target_camera, look, rig.camera, cat)
        moved = 0
        for oid, a in found.items():
            if a is None:
                log.append(Settled(oid, look_no, None, None, False, "too little of it in view"))
                continue
            if look_no > ROUNDS or not a.trusted:
                log.append(Settled(oid, look_no, a.shift, a.score, False))
                continue
            back = (-a.shift[0], -a.shift[1])
            step = shift_step(scene, actions, oid, pick_point(done, oid, pair), back, len(done))
            try:
                sim.check_steps([step])
            except DriverError as exc:  # the workspace refuses it
                log.append(Settled(oid, look_no, a.shift, a.score, False, f"refused: {exc}"))
                continue
            rep = run_step(step)
            log.append(Settled(oid, look_no, a.shift, a.score, True, rep.status.value))
            if rep.status != StepStatus.DONE:
                return log
            done.append(step)
            moved += 1
        if not moved:
            break
    return log

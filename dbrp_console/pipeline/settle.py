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

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from dbrp_console.settle import ROUNDS, Settled
from drivers.base import DriverError, Step, StepReport, StepStatus
from drivers.steps import shift_step
from planning.api import stacking_of
from planning.catalogue import default_catalogue
from planning.plan import Action
from planning.scene import Scene
from vision.align import align_pair, confirmed
from vision.perceived import PerceivedScene

SAME_PLACE = 0.015  # m: a reading this close to a release point is of what was let go there


def pick_point(
    steps: list[Step], earlier: Sequence[Step], oid: str, pair: PerceivedScene
) -> tuple[float, float]:
    """Where the robot last let ``oid`` go, gripped there again so that it is held with
    the same offset: the place of its last move in ``steps`` (the current plan's, and
    the pass's own moves); else, for an object the current plan never moved, a release
    point of ``earlier`` plans' steps that nothing picked from since and that lies within
    :data:`SAME_PLACE` of where ``pair`` reads it (a replan renames the objects, so an
    earlier step knows it by another id); else that reading."""
    moved = [s for s in steps if s.object == oid and s.kind == "move"]
    if moved:
        return moved[-1].place
    x, y = next(o.initial.xy for o in pair.objects if o.id == oid)
    released: list[tuple[float, float]] = []
    for s in [*earlier, *steps]:
        released = [
            p for p in released if np.hypot(p[0] - s.pick[0], p[1] - s.pick[1]) > SAME_PLACE
        ]
        if s.kind == "move":
            released.append(s.place)
    near = [p for p in released if np.hypot(p[0] - x, p[1] - y) <= SAME_PLACE]
    if near:
        return min(near, key=lambda p: np.hypot(p[0] - x, p[1] - y))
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
    earlier: Sequence[Step] = (),
    planner: str = "strap+ds",
) -> list[Settled]:
    """Align, move what is trusted (each move through ``run_step``, which runs and
    referees it as the plan's steps are), and look again: up to :data:`ROUNDS` looks
    that move, then one that only checks. Each look first checks the moves of the one
    before (``vision.align.confirmed``): a move it does not confirm is undone, picked
    where it was set down and set back where it was picked, and that object is not
    moved again. Under a ``planner`` that does not move stacks (static or no stacking),
    a base that carries something is not moved either (status ``carries``). Returns
    every alignment (``acted``: a move ran; ``refused`` by the workspace check, it did
    not; an undo is ``undone``)."""
    cat = default_catalogue()
    log: list[Settled] = []
    done: list[Step] = list(steps)
    unsure: dict[str, tuple[float, Step]] = {}  # moved by the last look: (how far, step)
    left: set[str] = set()  # undone: not moved again
    if stacking_of(planner) != "ds":  # the table now is the goal: its stacks stay put
        left |= {o.target.on for o in pair.objects if o.target.on is not None}
    for look_no in range(1, ROUNDS + 3):  # a look after a set-back, at most
        look = sim.shoot(rig, rng)
        found = align_pair(pair, target, target_camera, look, rig.camera, cat)
        for oid, (far, step) in unsure.items():
            a = found.pop(oid, None)
            if confirmed(far, a):
                found[oid] = a  # type: ignore[assignment]  (confirmed: a is not None)
                continue
            back = replace(step, pick=step.place, place=step.pick, index=len(done))
            back = replace(back, description=f"undo: {step.description}")
            rep = run_step(back)
            shift, score = (None, None) if a is None else (a.shift, a.score)
            why = "the look after the move does not confirm it: set back"
            if rep.status != StepStatus.DONE:
                why, status = rep.message, f"undo {rep.status.value}"
            else:
                status = "undone"
            log.append(
                Settled(oid, look_no, shift, score, False, True, status, why, back.pick, back.place)
            )
            if rep.status != StepStatus.DONE:
                return log
            done.append(back)
            left.add(oid)  # looked at again, not moved again
        set_back = any(r.status == "undone" and r.look == look_no for r in log)
        unsure = {}
        for oid, a in found.items():
            if a is None:
                log.append(Settled(oid, look_no, None, None, status="too little of it in view"))
                continue
            if look_no > ROUNDS or not a.trusted or oid in left:
                carries = oid in left and not any(r.object == oid for r in log if r.acted)
                why = "carries" if carries and a.trusted else ""
                log.append(Settled(oid, look_no, a.shift, a.score, a.trusted, status=why))
                continue
            back = (-a.shift[0], -a.shift[1])
            pick = pick_point(done, earlier, oid, pair)
            step = shift_step(scene, actions, oid, pick, back, len(done))
            try:
                sim.check_steps([step])
            except DriverError as exc:  # the workspace refuses it
                said = f"the workspace check refuses it: {exc}"
                log.append(Settled(oid, look_no, a.shift, a.score, True, False, "refused", said))
                continue
            rep = run_step(step)
            log.append(
                Settled(
                    oid, look_no, a.shift, a.score, True, True, rep.status.value, rep.message,
                    step.pick, step.place,
                )
            )  # fmt: skip
            if rep.status != StepStatus.DONE:
                return log
            done.append(step)
            unsure[oid] = (a.distance, step)
        if not unsure and not set_back:  # a set-back is looked at once more
            break
    return log

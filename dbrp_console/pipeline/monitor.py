"""What really happened during a step, from the stand-in's physics (the benchmark's
referee, not something the robot knows): a grasp lost, a collision, a stack fallen.
And the executed cost, from where the arm really gripped and let go.
"""

from __future__ import annotations

import math

from dbrp_console.pipeline.classify import Fault
from drivers.base import Step, StepReport, StepStatus
from drivers.sim import Arrangement
from planning.cost import make_metric, normaliser
from planning.scene import Scene

BUMP = 0.005  # m: an object outside the moving stack that moved this far was hit
RIDER_SHIFT_Z = 0.01  # m a rider may rise or sink on its base while carried
RIDER_SHIFT_XY = 0.015  # m it may slide on it
BASE_BUMP = 0.01  # m: the stack a child is put on gives a little as it lands (by design)


def _riders(arr: Arrangement, oid: str) -> list[str]:
    out, cur = [], oid
    for _ in range(len(arr.on)):
        nxt = next((k for k, b in arr.on.items() if b == cur), None)
        if nxt is None:
            break
        out.append(nxt)
        cur = nxt
    return out


def _under(arr: Arrangement, scene: Scene, xy: tuple[float, float], skip: set[str]) -> str | None:
    """The topmost object (outside ``skip``) whose footprint holds the point ``xy``."""
    from drivers.heights import size_m

    best, top = None, -1.0
    for oid, (x, y, z) in arr.positions.items():
        if oid in skip:
            continue
        sx, sy = size_m(scene, oid)
        if abs(xy[0] - x) <= sx / 2 and abs(xy[1] - y) <= sy / 2 and z > top:
            best, top = oid, z
    return best


def step_faults(
    scene: Scene,
    step: Step,
    report: StepReport,
    picked: str | None,
    before: Arrangement,
    after: Arrangement,
) -> list[Fault]:
    """The execution faults of one step (``scene``: the true scene the stand-in holds;
    ``picked``: what its grip really took)."""
    k = step.index + 1
    out: list[Fault] = []
    if report.status != StepStatus.DONE:
        out.append(Fault("execution", "grasp lost", f"step {k}: {report.message}"))
    moving = {picked, *_riders(before, picked)} if picked else set()
    landing: set[str] = set()  # the stack a stack action puts the child on
    if step.kind == "stack":
        cur = _under(before, scene, step.place, moving)
        while cur is not None and cur not in landing and cur != "?":
            landing.add(cur)
            cur = before.on.get(cur)
    for oid in _riders(before, picked) if picked else []:
        base = before.on[oid]
        if after.on.get(oid) != base:
            out.append(
                Fault(
                    "execution",
                    "stack fallen",
                    f"step {k}: {oid} fell off {base} while {picked} was carried",
                )
            )
            continue
        b0, b1 = before.positions[base], after.positions[base]
        o0, o1 = before.positions[oid], after.positions[oid]
        dz = (o1[2] - b1[2]) - (o0[2] - b0[2])
        dxy = math.hypot((o1[0] - b1[0]) - (o0[0] - b0[0]), (o1[1] - b1[1]) - (o0[1] - b0[1]))
        if abs(dz) > RIDER_SHIFT_Z or dxy > RIDER_SHIFT_XY:
            out.append(
                Fault(
                    "execution",
                    "stack fallen",
                    f"step {k}: {oid} shifted on {base} while {picked} was carried "
                    f"({dxy * 1000:.0f} mm across, {dz * 1000:+.0f} mm up)",
                )
            )
    for oid, (x, y, _) in before.positions.items():
        if oid in moving:
            continue
        ax, ay, _ = after.positions[oid]
        d = math.hypot(ax - x, ay - y)
        limit = BASE_BUMP if oid in landing else BUMP
        if d > limit or after.on.get(oid) != before.on.get(oid):
            out.append(
                Fault(
                    "execution",
                    "collision",
                    f"step {k}: {oid} was pushed {d * 1000:.0f} mm"
                    + (
                        f" and now stands on {after.on.get(oid) or 'the table'}"
                        if after.on.get(oid) != before.on.get(oid)
                        else ""
                    )
                    + (f" while {picked} was carried" if picked else ""),
                )
            )
    if picked and report.status == StepStatus.DONE:
        want = _under(before, scene, step.place, moving) if step.kind == "stack" else None
        got = after.on.get(picked)
        if got != want:
            kind = "stack fallen" if step.kind == "stack" else "collision"
            where = f"on {want}" if want else "on the table"
            out.append(
                Fault(
                    "execution",
                    kind,
                    f"step {k}: {picked} should have come to stand {where}, stands on "
                    f"{got or 'the table'}",
                )
            )
    return out


def executed_cost(
    scene: Scene, contacts: list[tuple[str, tuple[float, float, float]]], home: bool
) -> float:
    """The cost model of docs/architecture.md ("Cost") over the points where the arm
    really gripped and released, at the planner's resolution (the nearest cell: the
    model is defined on cells), plus the way home when the run ended there."""
    metric = make_metric(scene.mode, scene.grid)
    nu = normaliser(scene.grid)
    res = scene.resolution

    def cell(xyz: tuple[float, float, float]) -> tuple[int, int]:
        return (int(round(xyz[0] / res)), int(round(xyz[1] / res)))

    arm = scene.home_cell
    total = 0.0
    grip = None
    for kind, xyz in contacts:
        if kind == "grip":
            grip = cell(xyz)
        elif grip is not None:
            place = cell(xyz)
            total += nu * (metric.d(arm, grip) + metric.d(grip, place)) + scene.pick_place_cost
            arm, grip = place, None
    if home:
        total += nu * metric.d(arm, scene.home_cell)
    return total

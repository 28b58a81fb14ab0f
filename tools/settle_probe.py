"""Would settling each object to the target image's *reading* mend a pipeline task? (A
probe, not a product feature: docs/benchmarks/pipeline/report.md, notes. It does not:
a half-hidden object's reading is biased by what hides it, and servoing on readings
stalls. The settle pass that was built aligns pixels instead: ``bench pipeline --settle``,
``vision/align.py``.)

    PYTHONPATH=$PWD python tools/settle_probe.py [--seed 12] [--task 20] [--objects 10] [--servo N]

Runs one task of ``dbrp bench pipeline`` closed loop (the campaign's options), then
looks once more. For every table-level object it prints the final look's reading, the
target image's reading of the same object (the nearest perceived goal of its class) and
how far the object truly lies from its true goal. An object whose two readings differ by
more than ``--min-cm`` is nudged once, from the place the plan set it by that difference,
and the probe says where it truly lands and whether the next look sees it.

With ``--servo N`` it servos instead, for up to N looks: an object whose readings differ
by more than ``--min-cm`` (and less than 1.5 cm, the closed loop's tolerance) is picked
at the look's reading and set at the target image's reading. The jaws keep an offset
along them, so the object moves by the readings' difference; the readings agree again
only where the object lies as the target image shows it. The truth is read only to
report, never to decide.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

from dbrp_console.pipeline.bench import make_eyes
from dbrp_console.pipeline.runner import RunOptions, TaskTrace, run_task
from drivers.render import KitchenRenderer
from planning.scene import resolve_positions


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--task", type=int, default=20)
    ap.add_argument("--objects", type=int, default=10)
    ap.add_argument("--min-cm", type=float, default=0.4)
    ap.add_argument("--servo", type=int, default=0, metavar="N", help="servo for N looks")
    args = ap.parse_args()
    opts = RunOptions(
        objects=args.objects, seed=args.seed, jitter="none", planner="strap+ds",
        time_limit=5.0, verify_steps=True, auto_replan=2, perception="vision",
    )  # fmt: skip
    eyes = make_eyes("vision", None)
    trace = TaskTrace()
    row = run_task(args.task, opts, eyes, KitchenRenderer(), trace)
    print(f"task {args.task}: solved {row['solved']}: {row['goal']}")
    staged, sim = trace.staged, trace.staged.sim
    cam = staged.rigs["initial"].camera
    truth = staged.scene
    goals = {oid: truth.cell_to_m(c) for oid, c in resolve_positions(truth, "goal").items()}
    target = [(o.cls, o.target.scene_xy) for o in trace.perceived.objects]
    seg = trace.segments[-1]

    def true_id(cls: str, xy) -> str:
        pos = sim.read_arrangement().positions
        same = [o.id for o in truth.objects if o.cls == cls]
        return min(same, key=lambda oid: math.dist(pos[oid][:2], xy))

    if args.servo:
        for look in range(args.servo):
            moved = 0
            for seen in eyes.view(sim.shoot(staged.rigs["initial"], staged.rng), cam):
                mates = [xy for cls, xy in target if cls == seen.cls]
                if seen.on is not None or not mates:
                    continue
                goal_read = min(mates, key=lambda xy: math.dist(xy, seen.scene_xy))
                diff = math.dist(goal_read, seen.scene_xy) * 100
                moves = [s for s in seg.steps if s.object == true_id(seen.cls, seen.scene_xy)]
                if not args.min_cm < diff < 1.5 or not moves:
                    continue
                oid = true_id(seen.cls, seen.scene_xy)
                off = math.dist(sim.read_arrangement().positions[oid][:2], goals[oid]) * 100
                step = replace(moves[-1], pick=tuple(seen.scene_xy), place=tuple(goal_read))
                rep = sim.execute(step)
                if sim.holding is not None:
                    sim.release()
                now = math.dist(sim.read_arrangement().positions[oid][:2], goals[oid]) * 100
                print(
                    f"look {look + 1}: {oid} readings differ by {diff:.2f} cm; "
                    f"{rep.status.value}: {off:.2f} -> {now:.2f} cm from its goal"
                )
                moved += 1
            if not moved:
                break
        goal = sim.check_goal()
        print(f"after servoing: solved {goal.ok}: {goal.message}")
        return
    for seen in eyes.view(sim.shoot(staged.rigs["initial"], staged.rng), cam):
        if seen.on is not None:
            continue
        mates = [xy for cls, xy in target if cls == seen.cls]
        if not mates:
            continue
        goal_read = min(mates, key=lambda xy: math.dist(xy, seen.scene_xy))
        oid = true_id(seen.cls, seen.scene_xy)
        lies = sim.read_arrangement().positions[oid][:2]
        dx, dy = goal_read[0] - seen.scene_xy[0], goal_read[1] - seen.scene_xy[1]
        off = math.dist(lies, goals[oid]) * 100
        diff = math.hypot(dx, dy) * 100
        print(f"{oid:12s} lies {off:.2f} cm from its goal; the readings differ by {diff:.2f} cm")
        moves = [s for s in seg.steps if s.object == oid]
        if diff <= args.min_cm or not moves:
            continue
        last = moves[-1]
        place = (last.place[0] + dx, last.place[1] + dy)
        rep = sim.execute(replace(last, pick=tuple(seen.scene_xy), place=place))
        if sim.holding is not None:
            sim.release()
        lies = sim.read_arrangement().positions[oid][:2]
        again = eyes.view(sim.shoot(staged.rigs["initial"], staged.rng), cam)
        near = [s for s in again if s.cls == seen.cls and math.dist(s.scene_xy, place) < 0.03]
        print(
            f"  nudged by ({dx * 100:+.2f}, {dy * 100:+.2f}) cm ({rep.status.value}): now "
            f"{math.dist(lies, goals[oid]) * 100:.2f} cm from its goal; the next look "
            f"{'sees it' if near else 'does not see it'}"
        )


if __name__ == "__main__":
    main()

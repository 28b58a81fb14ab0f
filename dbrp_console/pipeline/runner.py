"""One benchmark task end to end: stage, perceive, plan, execute (open or closed loop),
read back, classify. Returns one row (plain JSON-able dict) and, given a folder, writes
the task's images, scenes and Rerun recording there.

Safety (issue 12): the plan's steps pass the driver's workspace check before anything
moves; a step that fails stops the run with its reason; the closed loop stops at the
first look that disagrees with the believed table; and every run ends with the
stand-in's read-back against the true goal, so a mismatch is never silent.
"""

from __future__ import annotations

import random
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from dbrp_console.pipeline.classify import Fault, first_cause, perception_faults
from dbrp_console.pipeline.monitor import executed_cost, step_faults
from dbrp_console.pipeline.settle import settle
from dbrp_console.pipeline.stage import StagedTask, stage_task
from dbrp_console.pipeline.tasks import TaskSpec, draw_task_scene, task_seed
from dbrp_console.pipeline.verify import (
    Sighting,
    as_misses,
    believed_after,
    compare,
    confirmed,
    faint_sightings,
    seen_table,
    sighting,
    sightings,
    without_unseen,
)
from drivers.base import DriverError, StepStatus
from drivers.render import KitchenRenderer, variation
from drivers.steps import plan_to_steps
from planning.api import plan as run_planner
from planning.plan import Action
from planning.scene import Scene, SceneError, resolve_positions
from planning.separate import separate
from planning.validate import PlanError
from vision.consensus import KEEP
from vision.perceived import PerceivedScene


@dataclass(frozen=True)
class RunOptions:
    """A benchmark run's options (everything a task's outcome depends on besides its
    index and the weights)."""

    objects: int = 10
    seed: int = 0
    jitter: str = "none"
    planner: str = "strap+ds"
    time_limit: float = 5.0
    budget: int | None = None
    verify_steps: bool = False
    auto_replan: int = 0
    settle: bool = False  # after the plan, align with the target image and mend (settle.py)
    perception: str = "vision"  # "vision" or "oracle"
    speed: float = 0.3  # m/s travel (the bundled delta profile's travel speed)
    sim_hz: int = 240  # the stand-in's physics steps per second (SimDriver's default)
    solver_iterations: int = 80  # the stand-in's constraint solver (SimDriver's default)

    @property
    def loop(self) -> str:
        return "closed" if self.verify_steps else "open"

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Segment:
    """A plan and its steps on the scene it was made from (the first perception, or a
    replan's)."""

    scene: Scene
    actions: list[Action]
    steps: list
    cost: float


@dataclass
class TaskTrace:
    """Everything a task produced, for the files, the recording and the contact sheet."""

    staged: StagedTask | None = None
    perceived: PerceivedScene | None = None
    perceived_scene: Scene | None = None
    segments: list[Segment] = field(default_factory=list)
    step_log: list[dict] = field(default_factory=list)
    final: np.ndarray | None = None
    looks: list[dict] = field(default_factory=list)


SECOND_LOOK_KEEP = 0.2  # detection score a second look accepts (a pair's keep: 0.3)


class _Stop(Exception):
    def __init__(self, fault: Fault) -> None:
        super().__init__(str(fault))
        self.fault = fault


def _plan(scene: Scene, opts: RunOptions, seed: int, checker=None, perceived=None) -> Segment:
    """Plan ``scene`` and turn the plan into steps the driver accepts (with
    ``perceived``: at perception's own estimates, :func:`precise_points`); a planning
    fault (:class:`_Stop`) says why not."""
    try:
        res = run_planner(
            scene, opts.planner, time_limit=opts.time_limit, seed=seed, budget=opts.budget
        )
    except SceneError as exc:
        raise _Stop(
            Fault("planning", "refused", f"the perceived scene is invalid: {exc}")
        ) from None
    if not res.solved or res.plan is None:
        msg = res.message or "no plan within the limits"
        raise _Stop(Fault("planning", "none found", msg))
    try:
        steps = plan_to_steps(scene, res.plan.actions, speed=opts.speed)
    except PlanError as exc:
        raise _Stop(Fault("planning", "refused", f"the plan breaks a rule: {exc}")) from None
    if perceived is not None:
        steps = precise_points(steps, perceived)
    if checker is not None:
        try:
            checker(steps)
        except DriverError as exc:
            raise _Stop(Fault("planning", "refused", f"workspace check: {exc}")) from None
    return Segment(scene, list(res.plan.actions), steps, float(res.plan.cost))


def _settle_pass(
    sim, staged, truth: Scene, seg, pair, earlier: list, executed: int, trace, planner: str
) -> tuple:
    """The settle pass after a complete plan (``settle.py``): each move run and refereed
    as the plan's steps are, and logged after them in ``trace.step_log``. Returns the
    alignments, the moves' faults and, per move that ran, the truth to report (how far
    the picked object stood from a goal of its class before and after; None where it
    picked nothing), never used to decide."""
    truth_cm: list[dict | None] = []
    faults_all: list[Fault] = []

    def run_step(step):
        was = sim.read_arrangement().positions
        rep, picked, faults = _execute(sim, truth, step)
        faults_all.extend(faults)
        if picked in was:
            now = sim.read_arrangement().positions
            truth_cm.append(
                {
                    "object": picked,
                    "before_cm": round(_off_goal(truth, picked, was) * 100, 2),
                    "after_cm": round(_off_goal(truth, picked, now) * 100, 2),
                }
            )
        else:
            truth_cm.append(None)
        settled = sum(e["segment"] == "settle" for e in trace.step_log)
        trace.step_log.append(
            {
                "step": executed + settled + 1,
                "segment": "settle",
                "action": step.description,
                "status": rep.status.value,
                "message": rep.message,
                "picked": picked,
                "faults": [str(f) for f in faults],
            }
        )
        return rep

    log = settle(
        sim, staged.rigs["initial"], staged.rng, staged.images["target"],
        staged.rigs["target"].camera, seg.scene, seg.actions, seg.steps, pair, run_step, earlier,
        planner,
    )  # fmt: skip
    return log, faults_all, truth_cm


def _execute(sim, truth: Scene, step) -> tuple:
    """Run ``step`` on the stand-in and referee it from the physics: its report, what
    the gripper picked, and the faults (``monitor.step_faults``)."""
    before = sim.read_arrangement()
    rep = sim.execute(step)
    picked = sim.last_picked
    if sim.holding is not None:
        sim.release()
    after = sim.read_arrangement()
    return rep, picked, step_faults(truth, step, rep, picked, before, after)


def _off_goal(truth: Scene, oid: str, positions: dict) -> float:
    """How far (m) ``oid`` stands from the nearest goal of its class (the goal check
    fills goals by class, not by id)."""
    cls = truth.obj(oid).cls
    goals = resolve_positions(truth, "goal")
    xy = positions[oid][:2]
    return min(
        float(np.hypot(*(np.array(xy) - np.array(truth.cell_to_m(goals[o.id])))))
        for o in truth.objects
        if o.cls == cls
    )


def precise_points(steps: list, perceived) -> list:
    """Grip and stack on what has not moved yet at perception's own estimate of where it
    stands (sub-centimetre), not at the centre of the 1 cm cell the planner rounded it
    to: a held object keeps the offset it was gripped with, so the rounding would be
    carried to the goal. Moves still go to their planned cells (the goal is on the
    grid). The rounded cells are what the planner costed; the estimates round to them."""
    from dataclasses import replace

    where = {o.id: tuple(o.initial.scene_xy) for o in perceived.objects}
    touched: set[str] = set()
    out = []
    for st in steps:
        pick = where[st.object] if st.object not in touched else st.pick
        place = st.place
        if st.kind == "stack" and st.on is not None and st.on not in touched:
            place = where[st.on]
        out.append(replace(st, pick=pick, place=place))
        touched |= {st.object, *st.carried}
    return out


def _faint(seg: Segment, perceived: PerceivedScene) -> set[Sighting]:
    """The objects of a plan's start that its reading found below a look's threshold in
    the image of the table (kept on the target image's word), at their places."""
    scores = {o.id: o.initial.score for o in perceived.objects}
    return faint_sightings(believed_after(seg.scene, seg.actions, 0), scores, KEEP)


def _to_scene(perceived, truth: Scene, name: str) -> tuple[Scene, list[str]]:
    """The planner's scene of a perception, with stacks that a reading put a cell or two
    into each other moved apart (``planning.separate``), and a sentence per move."""
    table = (truth.grid[0] * truth.resolution, truth.grid[1] * truth.resolution)
    scene = perceived.to_scene(table, truth.resolution, name, truth.mode)
    mended: list[str] = []
    for which in ("start", "goal"):
        scene, said = separate(scene, which)
        mended += [f"{name}: {s}" for s in said]
    return scene, mended


def run_task(
    index: int,
    opts: RunOptions,
    eyes,
    renderer: KitchenRenderer,
    trace: TaskTrace | None = None,
) -> dict:
    """Run task ``index`` of the run ``opts`` with perception ``eyes``; returns its row."""
    trace = trace if trace is not None else TaskTrace()
    spec = TaskSpec(opts.seed, index, opts.objects, opts.jitter)
    secs: dict[str, float] = {}
    row: dict = {
        "index": index,
        "name": spec.name,
        "objects": opts.objects,
        "jitter": opts.jitter,
        "loop": opts.loop,
        "perception": opts.perception,
    }
    t = time.perf_counter()
    staged = stage_task(
        lambda a: draw_task_scene(spec, a, renderer.catalogue),
        lambda a: task_seed(opts.seed, index, a),
        renderer,
        variation(opts.jitter),
        1.0 / opts.sim_hz,
        opts.solver_iterations,
    )
    trace.staged = staged
    secs["stage"] = time.perf_counter() - t
    row["attempts"] = staged.attempts
    try:
        return _run(row, secs, spec, opts, eyes, staged, trace)
    finally:
        row["seconds"] = {k: round(v, 3) for k, v in secs.items()}


def _run(row, secs, spec, opts, eyes, staged: StagedTask, trace: TaskTrace) -> dict:
    truth, sim = staged.scene, staged.sim
    cam_i, cam_t = staged.rigs["initial"].camera, staged.rigs["target"].camera
    eyes.bind(staged)
    t = time.perf_counter()
    perceived = eyes.pair(staged.images["initial"], staged.images["target"], cam_i, cam_t)
    pscene, row["mended"] = _to_scene(perceived, truth, spec.name + "-perceived")
    secs["perceive"] = time.perf_counter() - t
    trace.perceived, trace.perceived_scene = perceived, pscene
    p_faults = perception_faults(pscene, truth)
    row["perceived_objects"] = len(pscene.objects)
    row["perception_ok"] = not p_faults
    row["perception_faults"] = [f.to_dict() for f in p_faults]
    row["perception_warnings"] = list(perceived.warnings)
    plan_seed = task_seed(opts.seed, spec.index, 1000)
    # the planner on the true scene: what the task costs without perception's errors
    t = time.perf_counter()
    try:
        true_seg = _plan(truth, opts, plan_seed)
        row["cost_true"] = round(true_seg.cost, 6)
        row["actions_true"] = len(true_seg.actions)
    except _Stop as exc:
        row["cost_true"], row["actions_true"] = None, None
        row["true_plan_fault"] = str(exc.fault)
    secs["plan_true"] = time.perf_counter() - t
    plan_fault: Fault | None = None
    verify_fault: Fault | None = None
    exec_faults: list[Fault] = []
    t = time.perf_counter()
    try:
        seg = _plan(pscene, opts, plan_seed, sim.check_steps, perceived)
    except _Stop as exc:
        seg, plan_fault = None, exc.fault
    secs["plan"] = time.perf_counter() - t
    row["actions_planned"] = len(seg.actions) if seg else 0
    row["cost_planned"] = round(seg.cost, 6) if seg else None
    executed = replans = 0
    pair = perceived  # the pair reading the current plan was made from
    earlier: list = []  # the steps done under earlier plans (before a replan)
    seg_done: list = []  # the steps done under the current plan
    sighted: set[Sighting] = set()  # believed objects a look has seen where they stand
    stopped: str | None = plan_fault.message if plan_fault else None
    secs["execute"] = secs["verify"] = 0.0
    if seg is not None:
        trace.segments.append(seg)
        faint = _faint(seg, perceived) if opts.verify_steps else set()
        sim.home()
        sim.contacts.clear()
        i = 0
        while i < len(seg.steps):
            step = seg.steps[i]
            t = time.perf_counter()
            rep, picked, faults = _execute(sim, truth, step)
            secs["execute"] += time.perf_counter() - t
            exec_faults += faults
            trace.step_log.append(
                {
                    "step": executed + 1,
                    "segment": len(trace.segments) - 1,
                    "action": step.description,
                    "status": rep.status.value,
                    "message": rep.message,
                    "picked": picked,
                    "faults": [str(f) for f in faults],
                }
            )
            if rep.status != StepStatus.DONE:
                stopped = f"step {executed + 1} {rep.status.value}: {rep.message}"
                break
            executed += 1
            seg_done.append(step)
            i += 1
            if not opts.verify_steps:
                continue
            t = time.perf_counter()
            look = sim.shoot(staged.rigs["initial"], staged.rng)
            believed = believed_after(seg.scene, seg.actions, i)
            # the robot held the step's object and let go at its place (the step is done):
            # it stands there unless a look sees otherwise, so a look that only misses it
            # is not a difference (a spoon set at the table's edge behind a basket's wall,
            # task 21 of 10 objects, seed 12: the replan from that look was refused)
            placed = seg.actions[i - 1].object
            sighted |= {sighting(b) for b in believed if b.id == placed}
            found = as_misses(
                compare(seen_table(eyes.view(look, cam_i)), believed), believed, sighted, faint
            )
            sighted |= sightings(believed, found)
            record = {"step": executed, "differences": [d.message for d in found]}
            diffs = [d for d in found if d.serious]
            if diffs:
                # look again, more willing to see what is faint, before calling the table
                # different: only what both looks find counts
                again = sim.shoot(staged.rigs["initial"], staged.rng)
                found2 = compare(seen_table(eyes.view(again, cam_i, SECOND_LOOK_KEEP)), believed)
                diffs = confirmed(diffs, [d for d in found2 if d.serious])
                record["second_look"] = [d.message for d in found2]
                record["confirmed"] = [d.message for d in diffs]
            trace.looks.append(record)
            if diffs:
                what = "; ".join(d.message for d in diffs[:4])
                if replans >= opts.auto_replan:
                    verify_fault = Fault("verify", "mismatch", f"after step {executed}: {what}")
                    stopped = f"closed loop: the table differs from the plan after step {executed}"
                    secs["verify"] += time.perf_counter() - t
                    break
                replans += 1
                perceived2 = without_unseen(
                    eyes.pair(look, staged.images["target"], cam_i, cam_t), diffs, believed
                )
                scene2, mended = _to_scene(perceived2, truth, f"{spec.name}-replan{replans}")
                row["mended"] += mended
                try:
                    seg = _plan(scene2, opts, plan_seed + replans, sim.check_steps, perceived2)
                except _Stop as exc:
                    verify_fault = Fault(
                        "verify", "replan failed", f"after step {executed} ({what}): {exc.fault}"
                    )
                    stopped = f"closed loop: replanning after step {executed} failed"
                    secs["verify"] += time.perf_counter() - t
                    break
                trace.segments.append(seg)
                pair = perceived2
                earlier, seg_done = earlier + seg_done, []
                sighted = set()  # the replan's objects are new ones
                faint = _faint(seg, perceived2)
                i = 0
            secs["verify"] += time.perf_counter() - t
        complete = stopped is None
        planned_contacts = list(sim.contacts)
        if complete and opts.settle:
            t = time.perf_counter()
            log, faults, truth_cm = _settle_pass(
                sim, staged, truth, seg, pair, earlier, executed, trace, opts.planner
            )
            exec_faults += faults
            secs["settle"] = time.perf_counter() - t
            row["settle"] = [s.to_dict() for s in log]
            row["settle_actions"] = sum(s.acted for s in log)
            row["settle_truth"] = truth_cm
            failed = [s for s in log if s.acted and s.status not in ("done", "undone")]
            if failed:  # a settle move that did not end done stops the run with its reason
                stopped = (
                    f"settle move for {failed[-1].object} {failed[-1].status}: {failed[-1].message}"
                )
        if stopped is None:
            sim.home()
        # the plan's steps as they ran; the settle pass's moves are costed apart
        row["cost_executed"] = round(executed_cost(truth, planned_contacts, complete), 6)
        if opts.settle:  # as though home after the moves, as the plan's cost is
            whole = executed_cost(truth, sim.contacts, complete)
            row["settle_cost"] = round(whole - row["cost_executed"], 6) if complete else 0.0
    else:
        row["cost_executed"] = None
    row["actions_executed"] = executed
    row["replans"] = replans
    row["stopped"] = stopped
    t = time.perf_counter()
    goal = sim.check_goal()
    trace.final = sim.shoot(staged.rigs["initial"], random.Random(spec.index))
    secs["readback"] = time.perf_counter() - t
    row["solved"] = bool(goal.ok)
    row["goal"] = goal.message
    row["execution_faults"] = [f.to_dict() for f in exec_faults]
    row["planning_fault"] = plan_fault.to_dict() if plan_fault else None
    row["verify_fault"] = verify_fault.to_dict() if verify_fault else None
    cause = None if goal.ok else first_cause(p_faults, plan_fault, exec_faults, verify_fault)
    if not goal.ok and cause is None:
        cause = Fault("execution", "goal missed", goal.message)
    row["cause"] = cause.to_dict() if cause else None
    # an incident (something hit, a stack dropped) that neither stopped the run nor shows
    # in the read-back would be silent: the safety target is that this never happens
    incident = any(f.kind in ("collision", "stack fallen") for f in exec_faults)
    row["silent"] = bool(incident and stopped is None and goal.ok)
    return row

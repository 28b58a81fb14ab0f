"""Planning inside a session: run a planner (wall clock or an expansion budget, stoppable),
check and keep every plan it returns, and make a chosen plan the next segment once the
whole of it passes the driver's workspace check."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Protocol

from dbrp_console.model import PlanSettings, Segment, SessionError, SessionState, StepState
from drivers.base import DriverError
from planning.bound import Bound
from planning.bound_groups import bound_over_assignments
from planning.interchange import duplicate_groups
from planning.plan import Action, Plan, PlanResult, Progress
from planning.scene import Scene, SceneError, resolve_positions
from planning.validate import PlanError, replay

# the console's bound: at most this many assignments bounded exactly (the rest by h(s0))
CONSOLE_BOUNDED = 4

if TYPE_CHECKING:
    from dbrp_console.executor import Executor
    from dbrp_console.recording import Recorder
    from dbrp_console.store import SessionStore

PlannerFn = Callable[..., PlanResult]  # planning.plan's signature


class Host(Protocol):
    """What the planner needs from the session that owns it."""

    state: SessionState
    store: SessionStore
    recorder: Recorder
    executor: Executor

    def save(self) -> None: ...

    def decide(self, text: str, **data: object) -> None: ...


class SessionPlanner:
    def __init__(
        self, host: Host, settings: PlanSettings, planner_fn: PlannerFn | None = None
    ) -> None:
        self.host = host
        self.settings = settings
        self.planner_fn = planner_fn  # None: planning.plan
        self._bounds: dict[Scene, Bound] = {}  # lower bounds by start scene (with groups)
        self._bounds_lock = threading.Lock()

    def _fn(self) -> PlannerFn:
        if self.planner_fn is not None:
            return self.planner_fn
        import planning

        return planning.plan

    def plan(
        self,
        planner: str | None = None,
        time_limit: float | None = None,
        seed: int | None = None,
        on_progress: Callable[[Progress], None] | None = None,
        scene: Scene | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> PlanResult:
        """Run one planner (blocking; the TUI calls it from a worker thread). Unset
        arguments come from the session's :class:`PlanSettings`; ``should_stop`` returning
        True ends the search early with the incumbent (the console's "stop planning")."""
        host, cfg = self.host, self.settings
        planner = planner or cfg.planner
        time_limit = cfg.time_limit if time_limit is None else time_limit
        seed = cfg.seed if seed is None else seed
        scene = scene or host.state.current_start_scene()
        if scene is None:
            raise SessionError("confirm the scene before planning")
        bound = f"{time_limit:g} s" + (f", budget {cfg.budget}" if cfg.budget is not None else "")
        host.recorder.event("plan", f"planning with {planner}, {bound}, seed {seed}")

        def progress(p: Progress) -> None:
            host.recorder.progress(p.elapsed, p.expansions, p.incumbent_cost, planner)
            if on_progress is not None:
                on_progress(p)

        try:
            result = self._fn()(
                scene,
                planner=planner,
                time_limit=time_limit,
                seed=seed,
                on_progress=progress,
                budget=cfg.budget,
                should_stop=should_stop,
            )
        except (ValueError, SceneError) as exc:
            raise SessionError(f"planner {planner}: {exc}") from None
        if result.plan is None:
            host.recorder.event("plan", f"{planner}: no plan ({result.message})", level="WARN")
            return result
        try:
            rp = replay(scene, result.plan.actions)
        except PlanError as exc:
            raise SessionError(f"planner {planner} returned an invalid plan: {exc}") from None
        fname = host.store.save_new_plan(planner, result.plan, scene)
        host.state.plans[planner] = result.plan
        host.state.plan_files[planner] = fname
        host.recorder.event(
            "plan",
            f"{planner}: {len(result.plan.actions)} actions, cost {rp.cost:.3f}, "
            f"{result.seconds:.2f} s",
            actions=[a.describe(scene) for a in result.plan.actions],
            costs=[round(c, 4) for c in rp.action_costs],
        )
        host.save()
        return result

    def known_bound(self, scene: Scene | None) -> Bound | None:
        """The lower bound already computed for ``scene`` (never computes: for the UI)."""
        with self._bounds_lock:
            return self._bounds.get(scene) if scene is not None else None

    def lower_bound(self, scene: Scene | None = None) -> Bound:
        """A proven lower bound on every plan from ``scene`` (default: where a new plan
        starts), over every assignment of its interchangeable groups; computed once per
        scene (blocking, up to seconds: the TUI calls it from a worker) and recorded."""
        scene = scene or self.host.state.current_start_scene()
        if scene is None:
            raise SessionError("confirm the scene before asking for a bound")
        got = self.known_bound(scene)
        if got is not None:
            return got
        b = bound_over_assignments(scene, max_bounded=CONSOLE_BOUNDED)
        with self._bounds_lock:
            self._bounds[scene] = b
        self.host.recorder.event(
            "plan", f"lower bound {b.value:.3f} ({b.method})", bound=b.value, method=b.method
        )
        return b

    def set_interchangeable(self, on: bool) -> tuple[tuple[str, ...], ...]:
        """Treat the confirmed scene's look-alike duplicates (same class and footprint) as
        interchangeable, or not; saved with the scene and recorded. Refused once
        execution began (the segments' goals are fixed)."""
        state = self.host.state
        if state.scene is None:
            raise SessionError("confirm the scene first")
        if state.segments:
            raise SessionError(
                "execution has begun: the goals are fixed; choose this before executing"
            )
        groups = duplicate_groups(state.scene) if on else ()
        if on and not groups:
            raise SessionError("the scene has no look-alike duplicates (same class and size)")
        state.scene = replace(state.scene, interchangeable=groups)
        self.host.store.save_scene(state.scene)
        what = "; ".join("/".join(g) for g in groups)
        self.host.decide(
            f"duplicates interchangeable: {what}" if on else "duplicates keep their own goals",
            groups=[list(g) for g in groups],
        )
        self.host.save()
        return groups

    def check_reach(self, planner: str, scene: Scene, plan: Plan) -> None:
        """Every point and segment of the plan against the driver's workspace, before
        anything is sent (a driver that knows no workspace refuses nothing)."""
        drv = self.host.executor.driver
        if drv is None or not plan.actions:
            return
        from drivers.steps import plan_to_steps

        try:
            drv.check_steps(plan_to_steps(scene, plan.actions))
        except DriverError as exc:
            self.host.recorder.event(
                "plan", f"{planner} plan refused by the workspace check: {exc}", level="WARN"
            )
            raise SessionError(
                f"the {planner} plan leaves the robot's reach, nothing was sent: {exc}; "
                "move the objects or plan again"
            ) from None

    def choose(self, planner: str, scene: Scene | None = None) -> Segment:
        """Make this planner's plan (from ``scene``, default the believed arrangement)
        the next segment; the caller holds the executor's lock and has refused a busy
        robot."""
        host, state = self.host, self.host.state
        if planner not in state.plans:
            raise SessionError(f"no plan from {planner!r} yet")
        scene = scene or state.current_start_scene()
        assert scene is not None  # a plan exists, so a scene was confirmed
        plan = state.plans[planner]
        try:
            rp = replay(scene, plan.actions)
        except PlanError as exc:
            raise SessionError(
                f"the {planner} plan does not fit the current arrangement: {exc}; plan again"
            ) from None
        self.check_reach(planner, scene, plan)
        steps = [StepState(k, a, c) for k, (a, c) in enumerate(zip(plan.actions, rp.action_costs))]
        seg = Segment(scene, plan, steps)
        k = len(state.segments)
        host.store.save_segment(k, seg)
        state.segments.append(seg)
        host.recorder.plan_paths(
            scene,
            arm_paths(scene, plan.actions),
            rp.action_costs,
            first_step=state.step_number(seg.steps[0]) if seg.steps else 1,
        )
        host.decide(
            f"execute the {planner} plan ({len(plan.actions)} actions, cost {rp.cost:.3f})",
            segment=k,
        )
        state.stage = "execute"
        host.save()
        return seg


def arm_paths(scene: Scene, actions: list[Action]) -> list[list[tuple[float, float]]]:
    """Each action's arm path in table metres: from where the arm was, to the pick, to
    the place (what the recording draws)."""
    rp = replay(scene, actions, require_goal=False)
    res = scene.resolution
    before = resolve_positions(scene, "start")
    arm = scene.home
    assert arm is not None  # Scene fills in the default home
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


def gap_line(cost: float, bound: Bound | None) -> str:
    """``at most 12.3 % above optimal (bound: dp)``: how far a plan of ``cost`` can be
    from the optimum, by the proven lower bound; empty while none is known."""
    if bound is None:
        return ""
    if bound.value <= 1e-12:
        return f"gap unknown (bound {bound.value:.3f}: {bound.method})"
    pct = max(0.0, (cost - bound.value) / bound.value * 100.0)
    return f"at most {pct:.1f} % above optimal (bound: {bound.method})"


def duplicates_line(scene: Scene | None) -> str:
    """What the Plan screen says about look-alike duplicates: the offer, or the state."""
    if scene is None:
        return ""
    if scene.interchangeable:
        return "duplicates interchangeable (i: off)"
    if duplicate_groups(scene):
        return "i: duplicates interchangeable?"
    return ""

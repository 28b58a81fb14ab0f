"""4. Plan: planner and time limit, progress while it runs (a worker posts it as
messages), ``s`` to stop planning and keep the best plan so far, the plan's actions with
costs, the arrangement before and after the selected action, and every planner's result
side by side."""

from __future__ import annotations

import math
import threading

from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, DataTable, Input, Label, ProgressBar, Select, Static

from dbrp_console.mapview import before_after, items_from_scene, keys_for, legend
from dbrp_console.model import ORACLE_TAG
from dbrp_console.planner import duplicates_line, gap_line
from dbrp_console.screens.base import FAILED, StageScreen
from dbrp_console.screens.messages import PlanFinished, PlanProgress, WorkerDone
from dbrp_console.session import SessionError
from planning import PLANNERS
from planning.plan import Progress
from planning.scene import resolve_positions
from planning.validate import PlanError, replay


def planner_names() -> list[str]:
    return list(PLANNERS)


def compact(a, scene) -> str:
    """A short action label for the side-by-side view."""
    if a.kind == "stack":
        return f"{a.object} on {a.on}"
    x, y = scene.cell_to_m(a.to)
    return f"{a.object} > {x:.2f},{y:.2f}"


class PlanScreen(StageScreen):
    stage = "plan"
    BINDINGS = [
        ("p", "plan", "plan"),
        ("s", "stop_planning", "stop"),
        ("o", "next_planner", "planner"),
        ("v", "compare", "compare"),
        ("x", "execute", "execute plan"),
        ("n", "next", "next"),
        Binding("i", "interchangeable", "duplicates", show=False),  # offered in #plan-gap
    ]

    def __init__(self) -> None:
        super().__init__()
        self.shown: str | None = None
        self.comparing = False
        self.planning = False
        self._stop = threading.Event()  # set by s: the planner returns its incumbent

    def body(self) -> ComposeResult:
        with Horizontal(id="plan-controls"):
            yield Select(
                [(p, p) for p in planner_names()], value="strap+ds", allow_blank=False, id="planner"
            )
            yield Input("5", id="time-limit", type="number")
            yield Button("Plan (p)", id="plan", variant="primary")
            yield Button("Execute (x)", id="execute")
        with Horizontal(id="plan-progress"):
            yield ProgressBar(total=100, show_eta=False, id="bar")
            yield Label("", id="incumbent")
            yield Label("", id="plan-gap")
        with Horizontal(id="plan-main"):
            with Vertical(id="plan-left"):
                yield DataTable(id="compare", cursor_type="row")
                yield DataTable(id="actions", cursor_type="row", zebra_stripes=True)
                yield Static("", id="plan-legend")
            yield Static("", id="before-after")
            with Vertical(id="plan-right"):
                yield Label("", id="other-title")
                yield DataTable(id="other-actions", cursor_type="none", zebra_stripes=True)

    def on_mount(self) -> None:
        cmp_ = self.query_one("#compare", DataTable)
        for c in ("planner", "actions", "cost", "seconds"):
            cmp_.add_column(c, key=c)
        act = self.query_one("#other-actions", DataTable)
        for c in ("#", "action", "cost", "total"):
            act.add_column(c, key=c)
        super().on_mount()

    # ------------------------------------------------------------------ view

    def refresh_view(self) -> None:
        s = self.session
        cmp_ = self.query_one("#compare", DataTable)
        cmp_.clear()
        scene = s.current_start_scene()
        for name, pl in s.plans.items():
            try:
                cost = f"{replay(scene, pl.actions).cost:.3f}" if scene else "-"
            except PlanError:
                cost = f"{pl.cost:.3f} (stale)"
            cmp_.add_row(name, str(len(pl.actions)), cost, f"{pl.seconds:.2f}", key=name)
        if self.shown is None and s.plans:
            self.shown = next(reversed(s.plans))
        if self.shown in s.plans:  # the cursor on the shown plan's row, never another's
            cmp_.move_cursor(row=list(s.plans).index(self.shown))
        self.show_plan()
        self.show_other()
        self.show_gap()

    def show_gap(self) -> None:
        """The gap of the shown plan by the lower bound (computed by a worker after each
        plan, never here) and the offer to treat look-alike duplicates as interchangeable."""
        scene = self.session.current_start_scene()
        parts = [duplicates_line(scene)]
        shown = ""  # the shown plan's own cost, beside its own gap
        if scene is not None and self.shown in self.session.plans:
            bound = self.session.planner.known_bound(scene)
            try:
                cost = replay(scene, self.session.plans[self.shown].actions).cost
                shown = f"{self.shown}: cost {cost:.3f}"
                parts.insert(0, gap_line(cost, bound))
            except PlanError:
                shown = f"{self.shown}: stale"  # a stale plan has no gap
        if self.session.state.oracle_scene():  # the plan is of the oracle's scene
            parts.insert(0, f"scene: {ORACLE_TAG}")
        if not self.planning:  # while planning the label shows the planner's progress
            self.query_one("#incumbent", Label).update(shown)
        text = "  ".join(p for p in parts if p)
        label = self.query_one("#plan-gap", Label)
        label.update(text)
        label.display = bool(text)
        # room beside it for the cost and the gap at 80 columns
        self.query_one("#bar", ProgressBar).styles.width = 12 if text else 40

    @work(thread=True, exclusive=True, group="bound")
    def bound_worker(self) -> None:
        """The lower bound of the current start scene, off the UI thread (up to seconds)."""
        got = self.guarded("lower bound", lambda: self.session.lower_bound())
        if got is not FAILED:
            self.post_message(WorkerDone(self.show_gap))

    def action_interchangeable(self) -> None:
        """Toggle: the confirmed scene's look-alike duplicates interchangeable or not."""
        scene = self.session.scene
        on = scene is not None and not scene.interchangeable
        try:
            groups = self.session.set_interchangeable(on)
        except SessionError as exc:
            self.say(str(exc), True)
            return
        if on:
            what = "; ".join(" / ".join(g) for g in groups)
            self.say(
                f"interchangeable: {what}; p plans with them (the planner picks who goes where)"
            )
        else:
            self.say("duplicates keep their own goals; p plans again")
        self.show_gap()
        if self.session.plans:
            self.bound_worker()

    def show_plan(self) -> None:
        s = self.session
        act = self.query_one("#actions", DataTable)
        act.clear(columns=True)  # column widths follow the (long or compact) labels
        for c in ("#", "action", "cost", "total"):
            act.add_column(c, key=c)
        scene = s.current_start_scene()
        if self.shown is None or scene is None or self.shown not in s.plans:
            self.query_one("#before-after", Static).update(
                "no plan yet: p plans" if scene else "confirm the scene first (F4)"
            )
            return
        pl = s.plans[self.shown]
        try:
            rp = replay(scene, pl.actions, require_goal=False)
        except PlanError as exc:
            self.say(f"{self.shown} plan no longer fits: {exc}", True)
            return
        total = 0.0
        for k, (a, c) in enumerate(zip(pl.actions, rp.action_costs)):
            total += c
            label = compact(a, scene) if self.comparing else a.describe(scene)
            act.add_row(str(k + 1), label, f"{c:.3f}", f"{total:.3f}", key=str(k))
        act.add_row("", "return home", f"{rp.cost - total:.3f}", f"{rp.cost:.3f}", key="home")
        self.draw_before_after(0)
        keys = keys_for(scene.ids)
        self.query_one("#plan-legend", Static).update(
            legend(items_from_scene(scene, resolve_positions(scene, "start"), {}), keys, 58)
        )

    def draw_before_after(self, k: int) -> None:
        s = self.session
        scene = s.current_start_scene()
        if self.shown is None or scene is None:
            return
        pl = s.plans[self.shown]
        if not pl.actions:
            return
        out = before_after(scene, pl.actions, k)
        self.query_one("#before-after", Static).update(out)

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        if event.data_table.id == "actions" and event.row_key.value not in (None, "home"):
            self.draw_before_after(int(event.row_key.value))
        elif (
            event.data_table.id == "compare"
            and event.cursor_row == event.data_table.cursor_row  # not a stale highlight
            and event.row_key.value not in (None, self.shown)
        ):
            self.shown = event.row_key.value
            self.show_plan()
            self.show_other()
            self.show_gap()

    # ------------------------------------------------------------------ side by side

    def other_plan(self) -> str | None:
        """The plan shown beside the selected one: the most recent other planner's."""
        others = [name for name in self.session.plans if name != self.shown]
        return others[-1] if others else None

    def show_other(self) -> None:
        table = self.query_one("#other-actions", DataTable)
        table.clear()
        name, scene = self.other_plan(), self.session.current_start_scene()
        title = self.query_one("#other-title", Label)
        if name is None or scene is None:
            title.update("plan a second planner to compare (o, then p)")
            return
        pl = self.session.plans[name]
        try:
            rp = replay(scene, pl.actions, require_goal=False)
        except PlanError as exc:
            title.update(f"{name}: no longer fits ({exc})")
            return
        title.update(Text(f"{name}: {len(pl.actions)} actions, cost {rp.cost:.3f}", style="bold"))
        total = 0.0
        for k, (a, c) in enumerate(zip(pl.actions, rp.action_costs)):
            total += c
            table.add_row(str(k + 1), compact(a, scene), f"{c:.3f}", f"{total:.3f}")
        table.add_row("", "return home", f"{rp.cost - total:.3f}", f"{rp.cost:.3f}")

    def action_compare(self) -> None:
        """Toggle two plans' action lists side by side (in place of the maps)."""
        self.comparing = not self.comparing
        self.query_one("#plan-main").set_class(self.comparing, "comparing")
        self.show_plan()
        self.show_other()
        other = self.other_plan()
        if self.comparing and other is None:
            self.say("only one plan so far: choose another planner (o) and plan (p)")
        elif self.comparing:
            self.say(f"comparing {self.shown} (left) with {other} (right); v for the maps")

    # ------------------------------------------------------------------ actions

    async def on_button_pressed(self, event: Button.Pressed) -> None:
        await self.run_action(event.button.id)

    def action_next(self) -> None:
        self.app.goto("execute")

    def action_next_planner(self) -> None:
        names = planner_names()
        sel = self.query_one("#planner", Select)
        sel.value = (
            names[(names.index(str(sel.value)) + 1) % len(names)]
            if sel.value in names
            else names[0]
        )
        self.say(f"planner: {sel.value}")

    def settings(self) -> tuple[str, float] | None:
        planner = str(self.query_one("#planner", Select).value)
        raw = self.query_one("#time-limit", Input).value
        try:
            t = float(raw)
            if not math.isfinite(t) or t <= 0:
                raise ValueError
        except ValueError:
            self.say(f"time limit: expected a positive number of seconds, got {raw!r}", True)
            return None
        return planner, t

    def action_plan(self) -> None:
        got = self.settings()
        if got is None:
            return
        if self.session.current_start_scene() is None:
            self.say("confirm the scene first (F4)", True)
            return
        if self.planning:
            self.say("already planning: s stops it and keeps the best plan so far", True)
            return
        planner, t = got
        self.app.plan_choice = got
        bar = self.query_one("#bar", ProgressBar)
        bar.update(total=t, progress=0)
        self.say(f"planning with {planner} for up to {t:g} s… (s stops)")
        self._stop.clear()
        self.planning = True
        self.plan_worker(planner, t)

    def action_stop_planning(self) -> None:
        if not self.planning:
            self.say("not planning")
            return
        self._stop.set()
        self.say("stopping the planner: keeping the best plan so far…")

    @work(thread=True, exclusive=True, group="planner")
    def plan_worker(self, planner: str, t: float) -> None:
        def progress(p: Progress) -> None:
            self.post_message(PlanProgress(p, t))

        try:
            result = self.guarded(
                f"planner {planner}",
                lambda: self.session.plan(planner, t, 0, progress, should_stop=self._stop.is_set),
            )
        finally:
            self.planning = False
        if result is not FAILED:
            self.post_message(PlanFinished(planner, result))

    def on_plan_progress(self, message: PlanProgress) -> None:
        p, t = message.progress, message.time_limit
        self.query_one("#bar", ProgressBar).update(progress=min(t, p.elapsed))
        inc = "-" if p.incumbent_cost is None else f"{p.incumbent_cost:.3f}"
        self.query_one("#incumbent", Label).update(f"best {inc}  exp {p.expansions}")

    def on_plan_finished(self, message: PlanFinished) -> None:
        planner, result = message.planner, message.result
        bar = self.query_one("#bar", ProgressBar)
        bar.update(progress=bar.total)
        if result.plan is None:
            self.say(f"{planner}: no plan ({result.message})", True)
            return
        self.shown = planner
        self.refresh_view()
        self.bound_worker()
        stopped = " (stopped: best so far)" if self._stop.is_set() else ""
        self.say(
            f"{planner}: {len(result.plan.actions)} actions, cost {result.plan.cost:.3f} in "
            f"{result.seconds:.2f} s{stopped}; x executes it"
        )

    def action_execute(self) -> None:
        if self.shown is None:
            self.say("plan first (p)", True)
            return
        if self.session.segment is not None and self.session.current_step() is not None:
            self.say("a plan is being executed; replan from the Execute screen (l)", True)
            return
        try:
            self.session.choose_plan(self.shown)
        except SessionError as exc:
            self.say(str(exc), True)
            return
        self.app.goto("execute")

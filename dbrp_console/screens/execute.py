"""5. Execute: step, run, pause, abort (driver.stop() from the UI thread while the step
runs in a worker); each step's state; retry, skip or replan after a failure or abort, and
release (open the gripper) when an abort left something held; once every step is done,
settle (e: the table aligned with the target image, what lies off set down again; its
moves are extra rows after the plan's steps). The UI thread never talks to the robot: the
position shown is the last one the driver reported. Beside the steps, the map before and
after the selected step (the Plan screen's drawing); under them the last camera image a
look took (after a step with v, on request with w, or settling), so the operator sees the
table itself, not only the believed state."""

from __future__ import annotations

from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import DataTable, Static

from dbrp_console.imagemarks import (
    View,
    latest_step_image,
    project_marks,
    read_camera,
    read_image,
)
from dbrp_console.mapview import before_after, items_from_scene, keys_for, legend
from dbrp_console.model import ORACLE_TAG
from dbrp_console.screens.base import FAILED, StageScreen
from dbrp_console.screens.messages import Notice, WorkerDone
from dbrp_console.session import SessionError
from dbrp_console.settle import settle_rows
from dbrp_console.widgets.imagepair import ImagePanel
from dbrp_console.wording import count
from drivers.base import StepStatus
from planning.scene import resolve_positions

STATUS_STYLE = {
    StepStatus.PENDING: "grey70",
    StepStatus.RUNNING: "bold yellow reverse",
    StepStatus.DONE: "green",
    StepStatus.INTERRUPTED: "bold magenta",
    StepStatus.FAILED: "bold red",
    StepStatus.SKIPPED: "grey50 italic",
}


class ExecuteScreen(StageScreen):
    stage = "execute"
    # short labels, so that every key shows in the footer at 80 columns (F1 says more);
    # retry, skip, release, accept and settle show (and work) only when they apply
    # (check_action)
    BINDINGS = [
        Binding("s", "step", "step"),
        Binding("r", "run", "run"),
        Binding("space", "pause", "pause", key_display="spc"),
        Binding("a", "abort", "ABORT"),
        Binding("escape", "abort", "abort", show=False),
        Binding("t", "retry", "retry"),
        Binding("k", "skip", "skip"),
        Binding("l", "replan", "replan"),
        Binding("o", "release", "release"),
        Binding("v", "toggle_look", "look"),
        Binding("w", "look_now", "look now"),
        Binding("g", "accept", "accept"),
        Binding("e", "settle", "settle"),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.replanning = False

    def body(self) -> ComposeResult:
        with Horizontal(id="exec-main"):
            with Vertical(id="exec-left"):
                yield DataTable(id="steps", cursor_type="row")
                yield ImagePanel("no camera image after a step yet", id="exec-camera")
            yield Static("", id="believed")
        yield Static("", id="look-line")
        yield Static("", id="robot-line")

    def on_mount(self) -> None:
        t = self.query_one("#steps", DataTable)
        for c in ("#", "action", "cost", "state", "note"):
            t.add_column(c, key=c)
        super().on_mount()

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """Step and run only while a step is left, retry and skip only for a step that
        failed or was interrupted, release only while the gripper holds something, accept
        only when a look differs, settle only once every step is done with vision
        perception and a live camera: the footer shows the keys that do something now
        (all of them fit at 80 columns)."""
        s = self.session
        if action in ("step", "run"):  # nothing left to execute once every step is done
            return s.segment is None or s.current_step() is not None
        if action in ("retry", "skip"):
            st = s.current_step()
            return st is not None and st.status.stuck
        if action == "release":
            return s.held_object() is not None
        if action == "accept":
            return bool(s.state.mismatch)
        if action == "settle":
            return s.settle_refusal() is None
        return True

    def refresh_view(self) -> None:
        self.refresh_bindings()
        s = self.session
        t = self.query_one("#steps", DataTable)
        t.clear()
        seg = s.segment
        if seg is None:
            self.query_one("#believed", Static).update("no plan chosen yet (F5, x)")
            return
        for st in seg.steps:
            t.add_row(
                str(s.step_number(st)),
                st.describe(seg.scene),
                f"{st.cost:.3f}",
                Text(st.status.value, style=STATUS_STYLE[st.status]),
                "" if st.status is StepStatus.DONE else st.message[:24],
                key=str(st.index),
            )
        for k, r in enumerate(settle_rows(s.state.settled), start=1):
            done = r.status == "done"
            t.add_row(
                f"S{k}",
                r.label,
                f"{r.cost:.3f}",
                Text(r.status, style="green" if done else "bold red"),
                f"score {r.score or 0.0:.2f}" if done else r.message[:24],
                key=f"settle-{k}",
            )
        cur = s.current_step()
        if cur is not None:
            t.move_cursor(row=cur.index)
        elif t.row_count > len(seg.steps):  # the last settle move, in view
            t.move_cursor(row=t.row_count - 1)
        self.draw_step(cur.index if cur is not None else len(seg.steps) - 1)
        self.show_camera()
        look = self.query_one("#look-line", Static)
        look.update(self.look_text())
        look.set_class(bool(s.loop.differences), "mismatch")
        p = s.robot_position
        done = sum(1 for x in seg.steps if x.status is StepStatus.DONE)
        held = s.held_object()
        self.query_one("#robot-line", Static).update(
            f"robot {s.robot_state}"
            + (f" at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f})" if p else "")
            + f"   {done}/{len(seg.steps)} done"
            + ("   RUNNING" if s.running else "")
            + ("   REPLANNING" if self.replanning else "")
            + (f"   HOLDING {held} (o releases)" if held else "")
        )

    def look_text(self) -> Text:
        """The closed loop's state: the look's serious differences (each in full), or
        whether it looks at all; then, dimmed, what the last look noted without stopping
        (a miss of an object seen there before), so the operator sees that too."""
        s = self.session
        oracle = f" ({ORACLE_TAG})" if s.state.oracle_looks() else ""
        diffs = s.loop.differences
        t = Text()
        if diffs:
            t.append(
                f"LOOK{oracle}: the camera sees the table differ from the belief "
                "(l replans from what it sees, g accepts the belief):"
            )
            for d in diffs:
                t.append(f"\n  {d}")
        else:
            state = "ON (v turns it off)" if s.loop.enabled else "off (v turns it on)"
            t.append(f"look after every step{oracle}: {state}")
        for note in s.loop.notes:
            t.append(f"\n  {note}", style="dim not bold")
        settled = s.settler.last_summary()
        if settled is not None:
            t.append(f"\n{settled} (extra moves: S rows)")
        return t

    def draw_step(self, index: int) -> None:
        """The map before and after step ``index`` of the segment, and the legend."""
        s = self.session
        seg = s.segment
        box = self.query_one("#believed", Static)
        if seg is None or not seg.steps:
            return
        st = seg.steps[max(0, min(index, len(seg.steps) - 1))]
        actions = [x.action for x in seg.steps]
        skipped = frozenset(x.index for x in seg.steps if x.status is StepStatus.SKIPPED)
        m = before_after(
            seg.scene, actions, st.index, 20, 5, f"step {s.step_number(st)}", skipped=skipped
        )
        scene = seg.scene
        items = items_from_scene(scene, resolve_positions(scene, "start"), {})
        m.append("\n").append_text(legend(items, keys_for(scene.ids), 23))
        box.update(m)

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        key = event.row_key.value
        if event.data_table.id == "steps" and key is not None and key.isdigit():
            self.draw_step(int(key))  # a plan step (a settle row has no map of its own)

    def show_camera(self) -> None:
        """The last image a look took: after a step, or on request (``w``)."""
        s = self.session
        name = latest_step_image(s.store.root, s.images)
        img = read_image(s.store.root / s.images[name]) if name else None
        panel = self.query_one("#exec-camera", ImagePanel)
        self.set_class(img is not None, "has-camera")
        if img is None or name is None:
            panel.show(None)
            return
        oracle = f" · {ORACLE_TAG}" if s.state.oracle_looks() else ""
        after_step = name.startswith("after-step-")  # else w, or settling: the belief now
        step = int(name.removeprefix("after-step-")) if after_step else None
        marks, how = self._believed_marks(name, step)
        if name.startswith("settle-"):
            when = f"settle look {name.removeprefix('settle-')}"
        else:
            when = "on request" if step is None else f"after step {step}"
        panel.show(View(name, img, marks, f"CAMERA {when}{oracle}{how}"))

    def _believed_marks(self, name: str, step: int | None) -> tuple[tuple, str]:
        """Boxes where the belief puts each object, when the image was taken after the
        last step done (``step``; None: a look on request, of the belief as it is now),
        so that the belief and the picture are of the same moment."""
        s = self.session
        seg = s.segment
        done = [s.step_number(x) for x in seg.steps if x.status is StepStatus.DONE] if seg else []
        cam_file = s.state.cameras.get(name)
        cam = read_camera(s.store.root / cam_file) if cam_file else None
        if cam is None or not done or (step is not None and max(done) != step):
            return (), ""
        scene = s.believed_scene()
        bases = {o.id: o.start.on for o in scene.objects}
        items = items_from_scene(scene, resolve_positions(scene, "start"), bases)
        marks = tuple(project_marks(items, cam, keys_for(scene.ids)))
        return marks, " · boxes: where the belief puts them"

    # ------------------------------------------------------------------ actions

    def _busy(self) -> bool:
        if self.session.running is not None or self.app.robot_busy:
            self.say("the robot is moving: a or esc aborts", True)
            return True
        if self.replanning or self.session.replanning:
            self.say("replanning: wait for the new plan", True)
            return True
        return False

    def action_step(self) -> None:
        if not self._busy():
            self.session.arm()
            self.execute_worker(False)

    def action_run(self) -> None:
        if not self._busy():
            self.session.arm()
            self.execute_worker(True)

    @work(thread=True, exclusive=True, group="robot")
    def execute_worker(self, run_all: bool) -> None:
        self.app.robot_busy = True
        self.post_message(Notice("running…" if run_all else "one step…"))
        try:
            st = self.guarded(
                "run" if run_all else "step",
                self.session.run_all if run_all else self.session.execute_next,
            )
        finally:
            self.app.robot_busy = False
            self.changed()
        if st is not FAILED:
            self.post_message(WorkerDone(self._after, st))

    def _after(self, st) -> None:
        if st is None:
            self.say("nothing was executed")
        elif st.status is StepStatus.DONE and not self.session.state.mismatch:
            if self.session.current_step() is None:
                self.say("every step done: F7 for the summary")
                self.app.goto("finish")
            else:
                self.say(f"step {self.session.step_number(st)} done")
        else:
            self.say(
                f"step {self.session.step_number(st)} {st.status.value}: {st.message}  "
                "(t retry, k skip, l replan)",
                True,
            )
        if st is not None and self.session.state.mismatch:
            self.say("the camera sees a difference: l replans from what it sees, g accepts", True)

    def action_pause(self) -> None:
        self.session.pause()
        self.say("pausing after the current step")

    def action_abort(self) -> None:
        self.session.abort()
        self.say("ABORT sent to the robot", True)

    def action_retry(self) -> None:
        if self._busy():
            return
        try:
            self.session.retry()
        except SessionError as exc:
            self.say(str(exc), True)
            return
        self.refresh_view()
        self.action_step()

    def action_skip(self) -> None:
        if self._busy():
            return
        try:
            st = self.session.skip()
        except SessionError as exc:
            self.say(str(exc), True)
            return
        self.refresh_view()
        self.say(
            f"step {self.session.step_number(st)} skipped: not done, so the belief (look, goal "
            f"check) keeps {st.action.object} where it was; l replans from there"
        )

    def action_toggle_look(self) -> None:
        self.session.loop.set_enabled(not self.session.loop.enabled)
        self.refresh_view()
        self.say("")  # the look line says it, once

    def action_look_now(self) -> None:
        if self._busy():
            return
        self.app.robot_busy = True  # set here, in the UI thread: no step may start meanwhile
        self.say("looking at the table…")
        self.look_worker()

    @work(thread=True, exclusive=True, group="robot")
    def look_worker(self) -> None:
        try:
            result = self.guarded("look", self.session.look_now)
        finally:
            self.app.robot_busy = False
        if result is FAILED:
            self.changed()
            return
        n = len(result)
        said = (
            f"the camera sees {count(n, 'difference')}: l replans from what it sees, "
            "g accepts the belief"
            if n
            else "the camera sees the believed arrangement"
        )
        self.post_message(Notice(said, bool(n)))
        self.changed()

    def action_accept(self) -> None:
        try:
            self.session.loop.accept()
        except SessionError as exc:
            self.say(str(exc), True)
            return
        self.refresh_view()
        self.say("the belief stands; s or r goes on")

    def action_replan(self) -> None:
        if self._busy():
            return
        self.replanning = True  # no step, retry or skip until the new plan is in
        seen = bool(self.session.state.mismatch)
        planner, t = self.replan_settings()
        where = "the table the camera sees" if seen else "the believed arrangement"
        self.say(f"replanning from {where} with {planner} (the executed plan's planner)…")
        self.replan_worker(planner, t, seen)

    def replan_settings(self) -> tuple[str, float]:
        """The planner of the plan being executed (a replan continues its work, whatever
        planner the Plan screen shows now) and the time limit last used."""
        default, t = self.app.planner_settings()
        seg = self.session.segment
        return (seg.plan.planner if seg is not None and seg.plan.planner else default), t

    @work(thread=True, exclusive=True, group="planner")
    def replan_worker(self, planner: str, t: float, seen: bool = False) -> None:
        how = self.session.replan_from_seen if seen else self.session.replan
        try:
            result = self.guarded("replan", lambda: how(planner, t))
        finally:
            self.replanning = False
            self.changed()
        if result is FAILED:
            return
        msg = (
            f"replanned with {planner}: {len(result.plan.actions)} actions, "
            f"cost {result.plan.cost:.3f}"
            if result.plan
            else f"no plan from {planner}: {result.message}"
        )
        self.post_message(Notice(msg, result.plan is None))

    def action_release(self) -> None:
        if self._busy():
            return
        self.say("opening the gripper where the arm stands: hold the object…")
        self.release_worker()

    @work(thread=True, exclusive=True, group="robot")
    def release_worker(self) -> None:
        self.app.robot_busy = True
        try:
            held = self.guarded("release", self.session.release)
        finally:
            self.app.robot_busy = False
            self.changed()
        if held is FAILED:
            return
        self.post_message(
            Notice(
                f"gripper open (was holding {held}); put the object back "
                "where the step picks it from, then t retries"
            )
        )

    def action_settle(self) -> None:
        if self._busy():
            return
        why = self.session.settle_refusal()
        if why is not None:
            self.say(why, True)
            return
        self.session.arm()
        self.app.robot_busy = True  # set here, in the UI thread: no step may start meanwhile
        self.say("settling: aligning the table with the target image…")
        self.settle_worker()

    @work(thread=True, exclusive=True, group="robot")
    def settle_worker(self) -> None:
        try:
            result = self.guarded("settle", self.session.settle)
        finally:
            self.app.robot_busy = False
            self.changed()
        if result is FAILED:
            return
        # the pass's summary stays on the look line; the message says what moved
        moves = "; ".join(r.line() for r in result.moves)
        if result.stopped is not None:
            said = f"settle STOPPED: {result.stopped}" + (f" ({moves})" if moves else "")
        else:
            said = f"settled: {moves}" if moves else "settle done: nothing to move"
        self.post_message(Notice(said, result.stopped is not None))

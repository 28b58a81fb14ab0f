"""6. Finish: actions, planned and executed cost, time, goal check, the recording."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.widgets import Static

from dbrp_console.screens.base import StageScreen


class FinishScreen(StageScreen):
    stage = "finish"
    BINDINGS = [("g", "check", "check goal")]

    def body(self) -> ComposeResult:
        yield Static("", id="summary")

    def refresh_view(self) -> None:
        s = self.session
        if s.segment is None:
            self.query_one("#summary", Static).update("nothing executed yet")
            return
        if s.current_step() is None and s.goal_result is None and s.running is None:
            s.finish()
        summ = s.summary()
        t = Text()
        for line in summ.lines():
            style = ""
            if line.startswith("goal"):
                style = "bold green" if summ.goal_reached else "bold red"
            elif line.startswith("perception: ORACLE"):
                style = "bold yellow"
            t.append(line + "\n", style=style)
        settled = s.settler.last_summary()
        if settled is not None:  # a pass ran: how it left the table, not the offer again
            t.append(
                f"\n{settled}\n",
                style="bold yellow" if settled.startswith("settle STOPPED") else "",
            )
        elif s.settle_refusal() is None:
            t.append(
                "\nsettle: on Execute (F6), e aligns the table with the target image and "
                "sets down again what lies 5 mm or more off\n"
            )
        t.append(f"\nsession folder: {s.store.root}\n")
        t.append(f"review: dbrp review {s.store.root}\nviewer: rerun {' '.join(summ.recording)}\n")
        self.query_one("#summary", Static).update(t)

    def action_check(self) -> None:
        ok, msg = self.session.check_goal()
        self.refresh_view()
        self.say(("goal reached: " if ok else "goal NOT reached: ") + msg, not ok)

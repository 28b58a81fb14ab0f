"""What every stage screen shares: header, stage bar, footer, a message line."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rich.text import Text
from textual.app import ComposeResult
from textual.screen import Screen
from textual.widgets import Footer, Header, Static

from dbrp_console.screens.messages import Notice, SessionChanged, WorkerDone
from dbrp_console.session import SessionError

FAILED = object()  # what :meth:`StageScreen.guarded` returns when its call did not succeed

STAGE_TITLES = [
    ("connect", "Connect"),
    ("capture", "Capture"),
    ("correct", "Correct"),
    ("plan", "Plan"),
    ("execute", "Execute"),
    ("finish", "Finish"),
]


class StageBar(Static):
    """``F2 Connect > F3 Capture > ...`` with the shown screen highlighted."""

    def show(self, current: str, reached: str) -> None:
        order = [k for k, _ in STAGE_TITLES]
        t = Text()
        for i, (key, title) in enumerate(STAGE_TITLES):
            if i:
                t.append(" › ", style="grey50")
            style = (
                "bold reverse"
                if key == current
                else ("" if order.index(key) <= order.index(reached) else "grey50")
            )
            t.append(f"F{i + 2} {title}", style=style)
        self.update(t)


class StageScreen(Screen):
    """Base for the six stage screens; subclasses fill ``body`` and ``refresh_view``."""

    stage = "connect"

    @property
    def session(self):
        return self.app.session

    def compose(self) -> ComposeResult:
        yield Header(show_clock=False)
        yield StageBar(id="stagebar")
        yield from self.body()
        yield Static("", id="message")
        yield Footer(compact=True, show_command_palette=False)

    def body(self) -> ComposeResult:
        yield from ()

    def on_mount(self) -> None:
        self.sync()

    def on_screen_resume(self) -> None:
        self.sync()

    def sync(self) -> None:
        self.query_one(StageBar).show(self.stage, self.session.stage if self.session else "connect")
        self.refresh_view()

    def refresh_view(self) -> None:
        pass

    def say(self, text: str, error: bool = False) -> None:
        """One line of feedback at the bottom; errors in red and also logged."""
        msg = self.query_one("#message", Static)
        msg.update(Text(text, style="bold red" if error else "green"))
        msg.set_class(error, "error")

    def on_notice(self, message: Notice) -> None:
        self.say(message.text, message.error)

    def on_worker_done(self, message: WorkerDone) -> None:
        message.then(*message.args)

    def changed(self) -> None:
        """From a worker: ask for a redraw of the shown screen (a message, not a call)."""
        self.app.post_message(SessionChanged("step", {}))

    def worker_failed(self, where: str, exc: Exception) -> None:
        """From a worker thread: an unexpected exception is recorded and shown, never fatal."""
        msg = self.session.record_error(where, exc)
        self.post_message(Notice(msg, True))

    def guarded(
        self,
        where: str,
        call: Callable[[], Any],
        expected: tuple[type[Exception], ...] = (SessionError,),
        hint: str = "",
    ) -> Any:
        """From a worker thread: run ``call``; an ``expected`` error is shown as it is
        (plus ``hint``), any other is recorded and shown by :meth:`worker_failed`. Either
        way the console stays up, and :data:`FAILED` comes back instead of a result."""
        try:
            return call()
        except expected as exc:
            self.post_message(Notice(f"{exc}{hint}", True))
        except Exception as exc:  # noqa: BLE001 - recorded and shown; the console stays up
            self.worker_failed(where, exc)
        return FAILED

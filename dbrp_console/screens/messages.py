"""Textual messages the console's workers post (``post_message`` is thread-safe), so a
worker never blocks on the UI thread: the session's changes and the planner's progress."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from textual.message import Message

from planning.plan import PlanResult, Progress


class SessionChanged(Message):
    """The session changed (``kind``: ``step`` or ``draft``); the shown screen redraws."""

    def __init__(self, kind: str, data: dict) -> None:
        super().__init__()
        self.kind = kind
        self.data = data


class PlanProgress(Message):
    """One progress report of the running planner (of at most ``time_limit`` seconds)."""

    def __init__(self, progress: Progress, time_limit: float) -> None:
        super().__init__()
        self.progress = progress
        self.time_limit = time_limit


class PlanFinished(Message):
    """The planner returned (``result.plan`` is None when it found none)."""

    def __init__(self, planner: str, result: PlanResult) -> None:
        super().__init__()
        self.planner = planner
        self.result = result


class Notice(Message):
    """A line for the message bar, from a worker."""

    def __init__(self, text: str, error: bool = False) -> None:
        super().__init__()
        self.text = text
        self.error = error


class WorkerDone(Message):
    """A worker finished: the screen runs ``then(*args)`` on the UI thread (the worker
    has already moved on, unlike ``call_from_thread``)."""

    def __init__(self, then: Callable[..., None], *args: Any) -> None:
        super().__init__()
        self.then = then
        self.args = args

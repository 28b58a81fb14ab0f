"""The ``dbrp bench pipeline`` progress bar (``rich.progress``) on stderr: tasks done,
solved, the last task's outcome; plain lines at most every ``every_s`` seconds when
stderr is a file."""

from __future__ import annotations

import time
from typing import TextIO

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


class PipelineProgress:
    """Callable as ``on_row(row, done, total)``; a context manager around the run."""

    def __init__(self, stream: TextIO | None = None, every_s: float = 30.0) -> None:
        self.console = Console(file=stream, stderr=stream is None, highlight=False)
        if not self.console.is_terminal:
            self.console.width = 200
        self.progress = Progress(
            TextColumn("pipeline"),
            BarColumn(bar_width=28),
            MofNCompleteColumn(),
            TextColumn("solved {task.fields[solved]} |"),
            TimeElapsedColumn(),
            TextColumn("elapsed, eta"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[last]}"),
            console=self.console,
        )
        self.every_s = every_s
        self.task: TaskID | None = None
        self.solved = 0
        self._last_line = time.monotonic()

    def __enter__(self) -> PipelineProgress:
        self.progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.stop()

    def __call__(self, row: dict, done: int, total: int) -> None:
        self.solved += bool(row.get("solved"))
        cause = row.get("cause") or {}
        what = "solved" if row.get("solved") else f"{cause.get('stage')}: {cause.get('kind')}"
        fields = {"solved": self.solved, "last": f"| {row.get('name')} {what}"}
        if self.task is None:
            self.task = self.progress.add_task("pipeline", total=total, **fields)
        self.progress.update(self.task, completed=done, **fields)
        now = time.monotonic()
        if not self.console.is_terminal and done < total and now - self._last_line >= self.every_s:
            self._last_line = now
            self.console.print(self.progress.make_tasks_table(self.progress.tasks))

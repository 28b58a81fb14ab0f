"""The ``dbrp bench`` progress bar on stderr, drawn by ``rich.progress`` (it comes with Textual).

The runner (``planning.bench.runner.run_bench``) draws nothing: it calls back with each finished
row, and this turns the calls into a live bar on a terminal, or into one plain line at most every
``every_s`` seconds (and a last one) when stderr is a file, so that a long campaign's log shows
how it went.
"""

from __future__ import annotations

import time
from types import TracebackType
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


class RowProgress:
    """A live bar over finished rows, callable as ``on_row(row, done, total)``; use it as a
    context manager around the run. A subclass names its ``label`` and ``counts`` column
    and turns each row into the bar's fields in :meth:`fields`."""

    label = "rows"
    counts = "solved {task.fields[solved]} |"

    def __init__(self, stream: TextIO | None = None, every_s: float = 30.0) -> None:
        self.console = Console(file=stream, stderr=stream is None, highlight=False)
        if not self.console.is_terminal:
            self.console.width = 200  # a log line is not cut at a guessed 80 columns
        self.progress = Progress(
            TextColumn(self.label),
            BarColumn(bar_width=28),
            MofNCompleteColumn(),
            TextColumn(self.counts),
            TimeElapsedColumn(),
            TextColumn("elapsed, eta"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[last]}"),
            console=self.console,
        )
        self.every_s = every_s
        self.task: TaskID | None = None
        self._last_line = time.monotonic()

    def __enter__(self) -> RowProgress:
        self.progress.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.progress.stop()  # on a file this prints the last state once

    def fields(self, row: dict) -> dict[str, object]:
        """The bar's fields after ``row`` (the counts so far and the ``last`` text)."""
        raise NotImplementedError

    def __call__(self, row: dict, done: int, total: int) -> None:
        fields = self.fields(row)
        if self.task is None:
            self.task = self.progress.add_task(self.label, total=total, **fields)
        self.progress.update(self.task, completed=done, **fields)
        now = time.monotonic()
        if not self.console.is_terminal and done < total and now - self._last_line >= self.every_s:
            self._last_line = now
            self.console.print(self.progress.make_tasks_table(self.progress.tasks))


class BenchProgress(RowProgress):
    """``dbrp bench``: solved and failed runs, the last run's planner, n and status."""

    label = "bench"
    counts = "solved {task.fields[solved]} failed {task.fields[failed]} |"

    def __init__(self, stream: TextIO | None = None, every_s: float = 30.0) -> None:
        super().__init__(stream, every_s)
        self.solved = self.failed = 0

    def fields(self, row: dict) -> dict[str, object]:
        self.solved += row.get("solved") == "1"
        self.failed += row.get("status") in ("invalid", "error")
        last = f"| {row.get('planner')} n={row.get('n')} {row.get('status')}"
        return {"solved": self.solved, "failed": self.failed, "last": last}

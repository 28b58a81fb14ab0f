"""The ``dbrp bench pipeline`` progress bar: tasks done, solved, the last task's outcome
(the shared bar and its plain-line log mode: :mod:`dbrp_console.commands.bench_progress`)."""

from __future__ import annotations

from typing import TextIO

from dbrp_console.commands.bench_progress import RowProgress


class PipelineProgress(RowProgress):
    """Callable as ``on_row(row, done, total)``; a context manager around the run."""

    label = "pipeline"

    def __init__(self, stream: TextIO | None = None, every_s: float = 30.0) -> None:
        super().__init__(stream, every_s)
        self.solved = 0

    def fields(self, row: dict) -> dict[str, object]:
        self.solved += bool(row.get("solved"))
        cause = row.get("cause") or {}
        what = "solved" if row.get("solved") else f"{cause.get('stage')}: {cause.get('kind')}"
        return {"solved": self.solved, "last": f"| {row.get('name')} {what}"}

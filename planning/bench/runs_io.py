"""The benchmark's files: ``runs.csv`` (one row per run, appended and flushed per run so a
crashed campaign resumes) and ``history.jsonl`` (each run's cost over time), read back
tolerantly (a torn last line is skipped). See docs/architecture.md, "Benchmarks".
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from planning.bench.runner import RunOutcome

RUNS_FILE = "runs.csv"
HISTORY_FILE = "history.jsonl"


RUN_COLUMNS = (
    "scene",
    "scene_name",
    "scene_id",
    "phi",
    "mode",
    "grid",
    "n",
    "planner",
    "seed",
    "time_limit",
    "budget",
    "buffers",
    "status",
    "solved",
    "cost",
    "cost_paper",
    "cost_reported",
    "actions",
    "seconds",
    "first_solution_seconds",
    "final_cost_seconds",
    "expansions",
    "reason",
    "plan",
    "refine",  # "1" or "0" (--no-refine); an older runs.csv lacks it: refined
    "scene_sha",  # the scene's content (planning.bench.campaign.scene_digest); older: none
)


class BenchError(ValueError):
    """Bad benchmark input; the message names the file, column or option."""


def read_runs(path: str | os.PathLike) -> list[dict]:
    """Rows of a ``runs.csv``; a torn last line (crash mid-write) is skipped."""
    p = Path(path)
    if not p.exists():
        return []
    try:
        with p.open(newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [
                c
                for c in ("scene", "planner", "seed", "time_limit", "mode", "solved")
                if c not in (reader.fieldnames or [])
            ]
            if missing:
                raise BenchError(f"{p}: not a runs.csv (missing columns: {', '.join(missing)})")
            rows = []
            for row in reader:
                if None in row.values() or row.get("plan") is None:
                    continue  # torn row
                if not _whole_row(row):
                    continue  # torn inside its last columns (a crash mid-write)
                rows.append(row)
            return rows
    except OSError as exc:
        raise BenchError(f"{p}: cannot read file: {exc.strerror}") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise BenchError(f"{p}: not a runs.csv (not CSV text: {exc})") from None


class RunLog:
    """Appends rows to ``runs.csv`` and histories to ``history.jsonl``, flushed per run."""

    def __init__(self, out_dir: str | os.PathLike) -> None:
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.runs_path = self.dir / RUNS_FILE
        self.history_path = self.dir / HISTORY_FILE
        fresh = not self.runs_path.exists() or self.runs_path.stat().st_size == 0
        _end_with_newline(self.runs_path)
        _end_with_newline(self.history_path)
        columns = RUN_COLUMNS if fresh else _header(self.runs_path)
        self._runs = self.runs_path.open("a", newline="")
        # an older runs.csv keeps its own columns (rows stay aligned with its header)
        self._writer = csv.DictWriter(self._runs, fieldnames=columns, extrasaction="ignore")
        if fresh:
            self._writer.writeheader()
            self._runs.flush()
        self._hist = self.history_path.open("a")

    def write(self, outcome: RunOutcome) -> None:
        self._writer.writerow(outcome.row)
        self._runs.flush()
        r = outcome.row
        rec = {
            "scene": r["scene"],
            "planner": r["planner"],
            "seed": int(r["seed"]),
            "time_limit": float(r["time_limit"]),
            "budget": r["budget"] or None,
            "mode": r["mode"],
            "phi": float(r["phi"]),
            "grid": r["grid"],
            "n": int(r["n"]),
            "solved": r["solved"] == "1",
            "history": [[round(t, 6), c] for t, c in outcome.history],
        }
        self._hist.write(json.dumps(rec) + "\n")
        self._hist.flush()

    def close(self) -> None:
        self._runs.close()
        self._hist.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _whole_row(row: dict) -> bool:
    """A row's last columns are whole: ``refine`` is 0 or 1 and ``scene_sha`` a whole
    digest, where the file has them (a row cut inside them still has every field)."""
    refine, sha = row.get("refine") or "", row.get("scene_sha") or ""
    if refine not in ("", "0", "1"):
        return False
    if sha == "":
        return refine == ""  # the runner writes both; an old file or a hand-made row neither
    return len(sha) == 16 and all(c in "0123456789abcdef" for c in sha)


def _header(p: Path) -> tuple[str, ...]:
    with p.open(newline="") as fh:
        return tuple(next(csv.reader(fh), RUN_COLUMNS))


def _end_with_newline(p: Path) -> None:
    if p.exists() and p.stat().st_size > 0:
        with p.open("rb+") as fh:
            fh.seek(-1, os.SEEK_END)
            if fh.read(1) != b"\n":
                fh.write(b"\n")


def read_histories(path: str | os.PathLike) -> list[dict]:
    p = Path(path)
    if not p.exists():
        return []
    out = []
    for line in p.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # torn line
    return out

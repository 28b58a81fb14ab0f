"""Read a session's ``.rrd`` back (``rerun.chunk.RrdReader``) and tell it step by
step: what was planned, sent, answered and decided, with images and costs.

Works on a file still being written or cut short by a crash (the reader falls
back to a whole-file scan when the footer is missing). A resumed session has several
parts (``recording.rrd``, ``recording.partN.rrd``) under one recording id: they are read
and told as one session, and ``rerun PART...`` opens them as one recording. A file a
viewer saved (``rerun URL --save FILE``) may hold other stores too: only the console's
(application id ``dbrp-console``) is read.
"""

from __future__ import annotations

import warnings
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

ORDER = {
    "calibration": -1,
    "capture": 0,
    "perception": 1,
    "correction": 2,
    "plan": 3,
    "decision": 4,
    "sent": 5,
    "reply": 6,
    "step": 7,
    "verify": 8,
    "settle": 9,
    "finish": 10,
    "error": 11,
}
# the session's stages as the review tells them, each with the event kinds it shows
STAGE_KINDS = (
    ("capture", "capture"),
    ("perception", "perception"),
    ("correction", "correction"),
    ("plan", "plan"),
    ("steps", "step"),
    ("looks", "verify"),
    ("settle", "settle"),
    ("goal", "finish"),
)


class ReviewError(ValueError):
    """A recording cannot be read; the message names the file."""


@dataclass(frozen=True)
class Event:
    step: int
    wall_ns: int
    kind: str
    level: str
    text: str


@dataclass
class Review:
    files: list[str]
    events: list[Event] = field(default_factory=list)
    images: dict[int, list[str]] = field(
        default_factory=lambda: defaultdict(list)
    )  # step -> descriptions
    action_costs: dict[int, float] = field(default_factory=dict)  # step -> planned cost
    incumbents: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    positions: int = 0
    entities: set[str] = field(default_factory=set)
    recording_ids: list[str] = field(default_factory=list)  # one per part, in order

    def by_step(self) -> dict[int, list[Event]]:
        out: dict[int, list[Event]] = defaultdict(list)
        for e in self.events:
            out[e.step].append(e)
        return dict(sorted(out.items()))

    def kinds(self) -> dict[str, int]:
        c: dict[str, int] = defaultdict(int)
        for e in self.events:
            c[e.kind] += 1
        return dict(c)


def _col(rb, name: str) -> list:
    return rb.column(name).to_pylist() if name in rb.schema.names else [None] * rb.num_rows


def read_recording(paths: list[str | Path]) -> Review:
    """Every event, image and cost in the given ``.rrd`` files (parts of one session)."""
    import rerun.chunk as rc

    review = Review(files=[str(p) for p in paths])
    for p in paths:
        p = Path(p)
        if not p.is_file():
            raise ReviewError(f"{p}: no such recording file")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                reader = rc.RrdReader(p)
                store = _console_store(reader)
                chunks = list(reader.stream(store=store))
        except Exception as exc:  # noqa: BLE001 - rerun raises assorted types for bad files
            raise ReviewError(f"{p}: not a readable Rerun recording ({exc})") from None
        review.recording_ids.append(store.recording_id if store is not None else "?")
        for ch in chunks:
            ent = ch.entity_path
            review.entities.add(ent)
            rb = ch.to_record_batch()
            steps = [s if s is not None else 0 for s in _col(rb, "step")]
            if "TextLog:text" in rb.schema.names and ent.startswith("/events/"):
                walls = (
                    rb.column("wall").cast("int64").to_pylist()
                    if "wall" in rb.schema.names
                    else [0] * rb.num_rows
                )
                for st, w, txt, lvl in zip(
                    steps, walls, _col(rb, "TextLog:text"), _col(rb, "TextLog:level")
                ):
                    for t, lv in zip(txt or [], lvl or ["INFO"] * len(txt or [])):
                        review.events.append(
                            Event(int(st), int(w or 0), ent.split("/")[2], str(lv), str(t))
                        )
            elif "Image:format" in rb.schema.names:
                for st, fmt in zip(steps, _col(rb, "Image:format")):
                    f = (fmt or [{}])[0]
                    review.images[int(st)].append(f"{ent} {f.get('width')}x{f.get('height')}")
            elif "Scalars:scalars" in rb.schema.names:
                vals = _col(rb, "Scalars:scalars")
                if ent == "/plan/cost":
                    for st, v in zip(steps, vals):
                        review.action_costs[int(st)] = float(v[0])
                elif ent.startswith("/planner/") and ent.endswith("/incumbent"):
                    review.incumbents[ent.split("/")[2].replace("\\", "")].extend(
                        float(v[0]) for v in vals
                    )
            elif ent == "/robot/position":
                review.positions += rb.num_rows
    review.events.sort(key=lambda e: (e.step, e.wall_ns))
    return review


def _console_store(reader):
    """The console's recording store in a file (the first, if none is the console's)."""
    from dbrp_console.recording import APP_ID

    stores = reader.recordings()
    ours = [s for s in stores if s.application_id == APP_ID]
    return (ours or stores or [None])[0]


def session_recordings(target: str | Path) -> list[Path]:
    """A ``.rrd`` file, or every recording part of a session folder."""
    from dbrp_console.store import SessionStore

    p = Path(target)
    if p.is_dir():
        parts = SessionStore(p).recordings()
        if not parts:
            raise ReviewError(f"{p}: no recording.rrd in this folder")
        return parts
    if not p.exists():
        raise ReviewError(f"{p}: no such file")
    return [p]


def stage_lines(review: Review) -> list[str]:
    """One line per stage of the session, in order: how many events, and the one that
    says most (the perception's stage times, the goal's verdict)."""
    out = []
    for stage, kind in STAGE_KINDS:
        events = [e for e in review.events if e.kind == kind]
        if not events:
            out.append(f"  {stage:<11} -")
            continue
        if stage == "perception":
            key = next((e for e in events if e.text.startswith(("perception:", "ORACLE"))), None)
        elif stage == "capture":
            key = next((e for e in events if e.text.startswith("objects from")), None)
        elif stage == "goal":
            key = next((e for e in events if e.text.startswith("goal")), None)
        elif stage == "steps":
            done = sum(" done" in e.text for e in events)
            key = Event(0, 0, kind, "INFO", f"{done} of {len(events)} step reports done")
        else:
            key = events[-1]
        text = (key or events[-1]).text
        out.append(f"  {stage:<11} {len(events):>3}  {text[:150]}")
    return out


def format_review(review: Review) -> str:
    kinds = ", ".join(f"{k} {v}" for k, v in sorted(review.kinds().items()))
    ids = list(dict.fromkeys(review.recording_ids))
    if len(review.files) > 1:
        one = len(ids) == 1
        head = (
            f"recording: {len(review.files)} parts of one session (recording id {ids[0]}): "
            if one
            else f"recording: {len(review.files)} files of DIFFERENT recordings "
            f"({', '.join(ids)}): "
        )
        lines = [head + ", ".join(review.files)]
    else:
        lines = [f"recording: {', '.join(review.files)}"]
    lines += [
        f"events: {len(review.events)} ({kinds}); "
        f"images: {sum(len(v) for v in review.images.values())}; "
        f"robot positions: {review.positions}",
    ]
    lines.append("stages:")
    lines.extend(stage_lines(review))
    for planner, inc in sorted(review.incumbents.items()):
        lines.append(
            f"planner {planner}: {len(inc)} progress reports, "
            f"incumbent {inc[0]:.3f} -> {inc[-1]:.3f}"
        )
    for step, events in review.by_step().items():
        if step == 0:
            head = "setup (before execution)"
        elif all(e.kind == "finish" for e in events):
            head = "finish"
        elif any(e.kind == "settle" for e in events) and not any(e.kind == "step" for e in events):
            head = "settle (after the plan's steps)"
            if any(e.kind == "finish" for e in events):
                head += " and finish"
        else:
            head = f"step {step}"
        if step in review.action_costs:
            head += f"  [planned cost {review.action_costs[step]:.3f}]"
        lines.append("")
        lines.append(f"== {head}")
        for img in review.images.get(step, []):
            lines.append(f"   image    {img}")
        for e in events:
            mark = "!" if e.level in ("WARN", "ERROR") else " "
            lines.append(f" {mark} {e.kind:<10} {e.text}")
    lines.append("")
    opener = "open in the Rerun viewer: rerun " + " ".join(review.files)
    if len(review.files) > 1 and len(ids) == 1:
        opener += "  (one recording id: the viewer joins the parts into one recording)"
    lines.append(opener)
    return "\n".join(lines)

"""The pipeline benchmark's report (``docs/benchmarks/pipeline/report.md``): solved
counts beside the paper's, actions per task, executed cost beside the planner's cost on
the true scenes and a lower bound on their optimum, open and closed loop side by side,
the failure table with causes, and a contact sheet (initial, target, final image) of
every failed task.
"""

from __future__ import annotations

import json
import statistics
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from dbrp_console.pipeline.artifacts import load_rows, task_dir
from dbrp_console.pipeline.bench import ROWS_FILE, RUN_FILE
from planning.numbers import is_number

# the paper's full-pipeline results (Experiments: the full system)
PAPER = {10: ("39/40 simulated tasks", 7.6), 5: ("18/20 real tasks", 5.1)}
COST_TOLERANCE = 1e-6
STAGES = ("stage", "perceive", "plan", "execute", "verify", "settle", "readback")


@dataclass
class Run:
    path: Path
    header: dict
    rows: list[dict]

    @property
    def opts(self) -> dict:
        return self.header.get("options", {})

    @property
    def label(self) -> str:
        o = self.opts
        return (
            f"{o.get('objects')} objects, jitter {o.get('jitter')}, {o.get('perception')}, "
            f"{'closed' if o.get('verify_steps') else 'open'} loop"
            + (f" (auto-replan {o['auto_replan']})" if o.get("auto_replan") else "")
            + (", settled to the target image" if o.get("settle") else "")
        )

    @property
    def key(self) -> tuple:
        o = self.opts
        return (o.get("objects"), o.get("jitter"), o.get("seed"), o.get("perception"))


def load_run(path: str | Path) -> Run:
    path = Path(path)
    try:
        header = json.loads((path / RUN_FILE).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path / RUN_FILE}: not a pipeline run folder ({exc})") from None
    rows = load_rows(path / ROWS_FILE)
    for k, r in enumerate(rows):
        _check_row(r, f"{path / ROWS_FILE}: row {k + 1}")
    rows.sort(key=lambda r: r["index"])
    for r in rows:
        r["cause"] = row_cause(r) if not r.get("solved") else None
    return Run(path, header, rows)


# a row's numeric fields (each a number or null) and its one required field
NUMBER_FIELDS = (
    "cost_true", "cost_planned", "cost_executed", "actions_true", "actions_planned",
    "actions_executed", "replans", "perceived_objects",
)  # fmt: skip


def _check_row(row: object, where: str) -> None:
    """A ``tasks.jsonl`` row the report can read, or ``ValueError`` naming the field."""
    if not isinstance(row, dict):
        raise ValueError(f"{where}: expected a JSON object, got {type(row).__name__}")
    index = row.get("index")
    if isinstance(index, bool) or not isinstance(index, int):
        raise ValueError(f'{where}: "index" must be a task number, got {index!r}')
    for name in NUMBER_FIELDS:
        v = row.get(name)
        if v is not None and not is_number(v):
            raise ValueError(f'{where} (task {index}): "{name}" must be a number, got {v!r}')
    if not isinstance(row.get("seconds", {}), dict):
        raise ValueError(f'{where} (task {index}): "seconds" must be an object')


def true_bounds(run: Run) -> dict[int, float]:
    """Per task index, a lower bound on the optimal cost of its TRUE scene
    (``tasks/NNNN/scene.json``; :mod:`planning.bench.bounds`, dynamic stacking, the
    scene's own metric), computed once and cached in the run folder's ``bounds.jsonl``
    like ``dbrp bench``'s. A task whose scene is missing or unreadable has none."""
    from planning.bench.bounds import SceneBound, compute_bound, ensure_bounds

    keys: dict[int, tuple[str, str]] = {}
    for r in run.rows:
        idx = r.get("index")
        rel = task_dir(Path("."), int(idx)) / "scene.json" if idx is not None else None
        if rel is None or not (run.path / rel).exists():
            continue
        try:
            mode = str(json.loads((run.path / rel).read_text())["robot"]["mode"])
        except (OSError, json.JSONDecodeError, KeyError, TypeError):
            continue
        keys[int(idx)] = (rel.as_posix(), mode)

    def compute(scene: str, mode: str) -> SceneBound:
        got = compute_bound(str(run.path / scene), mode)
        return SceneBound(scene, mode, got.bound, got.method, got.seconds)

    have = ensure_bounds(run.path, keys.values(), compute)
    return {i: b.bound for i, k in keys.items() if (b := have[k]).bound is not None}


def _mean(xs) -> float | None:
    xs = [x for x in xs if x is not None]
    return statistics.fmean(xs) if xs else None


def _f(x, nd: int = 2) -> str:
    return "–" if x is None else f"{x:.{nd}f}"


def row_cause(row: dict) -> dict | None:
    """A failed row's first cause, recomputed from its stored faults with the current
    rule (:func:`classify.first_cause`), so rows written by earlier code read alike."""
    if row.get("solved"):
        return None
    if row.get("error"):
        return row.get("cause")
    from dbrp_console.pipeline.classify import Fault, first_cause

    per = [Fault.from_dict(f) for f in row.get("perception_faults", [])]
    ex = [Fault.from_dict(f) for f in row.get("execution_faults", [])]
    old = row.get("cause") or {}
    pf = row.get("planning_fault") or (old if old.get("stage") == "planning" else None)
    vf = row.get("verify_fault") or (old if old.get("stage") == "verify" else None)
    plan = Fault.from_dict(pf) if pf else None
    ver = Fault.from_dict(vf) if vf else None
    got = first_cause(per, plan, ex, ver)
    return got.to_dict() if got else old or None


def summary(run: Run, bounds: dict[int, float] | None = None) -> dict:
    """The figures of one run; ``bounds`` (task index to the true scene's lower bound,
    :func:`true_bounds`) add the bound columns."""
    rows = run.rows
    solved = [r for r in rows if r.get("solved")]
    bounds = bounds or {}
    with_bound = [r for r in solved if r.get("index") in bounds]
    same = [r for r in solved if not r.get("replans")]
    equal = [
        r
        for r in same
        if r.get("cost_executed") is not None
        and abs(r["cost_executed"] - r["cost_planned"]) <= COST_TOLERANCE
    ]
    return {
        "tasks": len(rows),
        "solved": len(solved),
        "perception_ok": sum(bool(r.get("perception_ok")) for r in rows),
        "actions_planned": _mean(r.get("actions_planned") for r in rows),
        "actions_executed": _mean(r.get("actions_executed") for r in rows),
        "actions_solved": _mean(r.get("actions_executed") for r in solved),
        "cost_executed": _mean(r.get("cost_executed") for r in solved),
        "cost_true": _mean(r.get("cost_true") for r in solved),
        "bound_true": _mean(bounds[r["index"]] for r in with_bound),
        "bound_over_true": _mean(
            bounds[r["index"]] / r["cost_true"] for r in with_bound if r.get("cost_true")
        ),
        "bound_over_executed": _mean(
            bounds[r["index"]] / r["cost_executed"] for r in with_bound if r.get("cost_executed")
        ),
        "cost_equal": (len(equal), len(same)),
        "replans": sum(r.get("replans", 0) or 0 for r in rows),
        "incidents": sum(
            any(f["kind"] in ("collision", "stack fallen") for f in r.get("execution_faults", []))
            for r in rows
        ),
        "silent": sum(bool(r.get("silent")) for r in rows),
        # None for rows written before the runner recorded its mending
        "mended": [r["name"] for r in rows if r.get("mended")]
        if any("mended" in r for r in rows)
        else None,
        "seconds": {s: _mean((r.get("seconds") or {}).get(s) for r in rows) for s in STAGES},
        "wall": _mean(r.get("wall_seconds") for r in rows),
    }


FONT = cv2.FONT_HERSHEY_SIMPLEX
TITLE_SCALE = 0.45
CAPTION_SCALE = 0.42
CAPTION_LINES = 4  # a longer cause is cut at the last line's end, with an ellipsis
LINE_PX = 16


def _title(img: np.ndarray, text: str) -> None:
    """White text on a dark band across the top of a tile (readable on any table; an
    outline drawn under the text blurred into a second, offset title)."""
    band = img[:20].astype(np.float32)
    img[:20] = (band * 0.35).astype(np.uint8)
    cv2.putText(img, text, (5, 14), FONT, TITLE_SCALE, (255, 255, 255), 1, cv2.LINE_AA)


def wrap(text: str, width_px: int, scale: float = CAPTION_SCALE) -> list[str]:
    """``text`` in lines that fit ``width_px`` at ``scale`` (broken at spaces, a word
    longer than a line broken where it must), at most :data:`CAPTION_LINES`."""

    def fits(s: str) -> bool:
        return cv2.getTextSize(s, FONT, scale, 1)[0][0] <= width_px

    lines: list[str] = []
    line = ""
    for word in text.split():
        cand = f"{line} {word}" if line else word
        if fits(cand):
            line = cand
            continue
        if line:
            lines.append(line)
        while not fits(word):
            cut = len(word) - 1
            while cut > 1 and not fits(word[:cut]):
                cut -= 1
            lines.append(word[:cut])
            word = word[cut:]
        line = word
    if line:
        lines.append(line)
    if len(lines) > CAPTION_LINES:
        last = lines[CAPTION_LINES - 1]
        while last and not fits(last + " ..."):
            last = last[:-1]
        lines = lines[: CAPTION_LINES - 1] + [last + " ..."]
    return lines


def caption(row: dict) -> str:
    """What a failed task's row of the contact sheet says under its images: the first
    cause, and perception's warnings about the images themselves where it gave any."""
    cause = row.get("cause") or {}
    text = f"{cause.get('stage', '?')}: {cause.get('kind', '?')}: {cause.get('message', '')}"
    warned = row.get("perception_warnings") or []
    if warned:
        text += " | perception warned: " + "; ".join(warned)
    return text


def contact_sheet(run: Run, out: Path, width: int = 200) -> Path | None:
    """One row per failed task: its initial, target and final image, titled, and the
    first cause below them in full (wrapped to the row's width)."""
    failed = [r for r in run.rows if not r.get("solved")]
    if not failed:
        return None
    tiles = []
    for r in failed:
        d = task_dir(run.path, r["index"])
        row = []
        for name in ("initial", "target", "final"):
            img = cv2.imread(str(d / f"{name}.png"))
            if img is None:
                img = np.full((width, width, 3), 40, np.uint8)
            img = cv2.resize(img, (width, width), interpolation=cv2.INTER_AREA)
            _title(img, f"{r['name']} {name}")
            row.append(img)
        lines = wrap(caption(r), width * 3 - 12)
        strip = np.full((8 + LINE_PX * len(lines), width * 3, 3), 255, np.uint8)
        for k, line in enumerate(lines):
            y = 4 + LINE_PX * k + 12
            cv2.putText(strip, line, (6, y), FONT, CAPTION_SCALE, (0, 0, 0), 1, cv2.LINE_AA)
        tiles.append(np.vstack([np.hstack(row), strip]))
    sheet = (np.vstack(tiles) // 8 * 8).astype(np.uint8)  # fewer levels: a smaller PNG
    out.mkdir(parents=True, exist_ok=True)
    name = (
        "contact-"
        + "-".join(
            str(v)
            for v in (
                run.opts.get("objects"),
                run.opts.get("jitter"),
                f"s{run.opts.get('seed')}",
                (
                    f"closed{run.opts.get('auto_replan') or 0}"
                    if run.opts.get("verify_steps")
                    else "open"
                )
                + ("-settle" if run.opts.get("settle") else ""),
                run.opts.get("perception"),
            )
        )
        + ".png"
    )
    if not cv2.imwrite(str(out / name), sheet, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise OSError(f"{out / name}: OpenCV could not write the contact sheet")
    return out / name


def _settle_table(runs: list[Run]) -> list[str]:
    """The settle pass per run (``settle.py``): which tasks it moved objects in, how
    far, at what cost, and how those tasks ended."""
    if not runs:
        return []
    lines = [
        "",
        "## The settle pass (`--settle`)",
        "",
        "After the plan, each object on the table is aligned with the target image by its "
        "pixels, and one that lies at least 5 mm off (and is matched surely) is set down "
        'again by the shift (docs/architecture.md, "Settling to the target image"). '
        "Settle moves are not in the executed cost above; their own cost is here.",
        "",
        "| run | tasks settled | moves | moved (task: object by cm, score; the truth, read only "
        "to report: how far from a goal of its class before and after) | settle cost (mean) "
        "| settled tasks solved | alignments (not acted on / too little in view) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        settled = [x for x in r.rows if x.get("settle_actions")]
        moved = []
        for x in settled:
            acted = [m for m in x.get("settle", []) if m.get("acted")]
            truth = x.get("settle_truth") or []
            for k, m in enumerate(acted):
                t = truth[k] if k < len(truth) else None
                if m.get("status") == "undone":
                    said = f"{x['index']}: {m['object']} set back (the next look did not confirm)"
                else:
                    said = f"{x['index']}: {m['object']} by ({-m['shift_cm'][0]:+.2f}, "
                    said += f"{-m['shift_cm'][1]:+.2f}), {m['score']:.2f}"
                if t is not None:
                    said += f" (truly {t['before_cm']:.2f} -> {t['after_cm']:.2f} cm off)"
                moved.append(said)
        every = [m for x in r.rows for m in x.get("settle", [])]
        blind = sum(m.get("shift_cm") is None for m in every)
        lines.append(
            f"| {r.label} | {len(settled)}/{len(r.rows)} | "
            f"{sum(x['settle_actions'] for x in settled)} | {'; '.join(moved) or 'none'} | "
            f"{_f(_mean(x.get('settle_cost') for x in settled), 3)} | "
            f"{sum(bool(x.get('solved')) for x in settled)}/{len(settled)} | "
            f"{len(every)} ({len(every) - blind - len(moved)} / {blind}) |"
        )
    return lines


def write_report(
    runs: list[str | Path], out: str | Path, command: str = "", notes: str = ""
) -> Path:
    """``OUT/report.md`` (and the contact sheets beside it) for the given run folders;
    ``notes`` (Markdown) goes after the tables: what the failures say, what was changed."""
    out = Path(out)
    loaded = [load_run(p) for p in runs]
    lines = ["# Full pipeline on the stand-in (`dbrp bench pipeline`)", ""]
    lines += [
        "Each task: a random start and goal by the catalogue's rules (duplicates, stacks in "
        "both), laid out and photographed on the stand-in, perceived from the two images "
        "with no human correction, planned from the perceived scene, run on the stand-in "
        "robot (it grips by position), read back and compared with the TRUE goal (every "
        "object of the right class within 1 cm of its goal, the same stacks).",
        "",
    ]
    if command:
        lines += ["Commands:", "", "```", command, "```", ""]
    lines += [
        "## Solved",
        "",
        "| run | weights | solved | paper | perception exact | actions/task (planned, "
        "executed) | paper actions | executed cost (solved) | planner on the true scene | "
        "bound on the true scene | bound / cost (true, executed) | executed = planned |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    sums = {id(r): summary(r, true_bounds(r)) for r in loaded}
    for r in loaded:
        s = sums[id(r)]
        paper, pa = PAPER.get(r.opts.get("objects"), ("–", None))
        w = r.header.get("sha256")
        weights = f"`{w[:10]}`" if w else r.header.get("perception", "?")
        eq = s["cost_equal"]
        lines.append(
            f"| {r.label} | {weights} | **{s['solved']}/{s['tasks']}** | {paper} | "
            f"{s['perception_ok']}/{s['tasks']} | {_f(s['actions_planned'], 1)}, "
            f"{_f(s['actions_executed'], 1)} | {_f(pa, 1)} | {_f(s['cost_executed'], 3)} | "
            f"{_f(s['cost_true'], 3)} | {_f(s['bound_true'], 3)} | "
            f"{_f(s['bound_over_true'], 3)}, {_f(s['bound_over_executed'], 3)} | "
            f"{eq[0]}/{eq[1]} |"
        )
    lines += [
        "",
        "Executed cost is measured from where the stand-in's arm really gripped and let go "
        '(the cost model of docs/architecture.md); "planner on the true scene" plans the '
        "same task from the true scene with the same planner, seed and limits, so the gap "
        "between the two columns is what perception's errors cost. \"Bound on the true "
        'scene" is a proven lower bound on the optimal cost of the true task '
        "(`planning.bound`, dynamic stacking; cached in each run folder's `bounds.jsonl`): "
        "a plan of cost C is at most C / bound - 1 above the optimum. "
        '"executed = planned" '
        f"counts solved tasks without a replan whose two costs agree within {COST_TOLERANCE:g}.",
        "",
        "## Seconds per task and stage (mean)",
        "",
        "| run | " + " | ".join(STAGES) + " | wall |",
        "|---|" + "---|" * (len(STAGES) + 1),
    ]
    for r in loaded:
        s = sums[id(r)]
        lines.append(
            f"| {r.label} | "
            + " | ".join(_f(s["seconds"][k]) for k in STAGES)
            + f" | {_f(s['wall'], 1)} |"
        )
    # each closed-loop run beside the open-loop run of the same tasks (a run folder each;
    # two closed-loop runs that allow different numbers of replans get a row each)
    opened = {
        r.key: r for r in loaded if not r.opts.get("verify_steps") and not r.opts.get("settle")
    }
    pairs = [
        (r.key, {"open": opened[r.key], "closed": r})
        for r in loaded
        if r.opts.get("verify_steps") and r.key in opened
    ]
    if pairs:
        lines += [
            "",
            "## Open loop and closed loop, the same tasks",
            "",
            "| tasks | open loop solved | closed loop solved | extra actions (closed - open, "
            "mean) | replans | closed-loop stops | incidents open / closed | silent |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for k, v in pairs:
            o, c = v["open"], v["closed"]
            common = {r["index"] for r in o.rows} & {r["index"] for r in c.rows}
            oi = {r["index"]: r for r in o.rows if r["index"] in common}
            ci = {r["index"]: r for r in c.rows if r["index"] in common}
            extra = [
                (ci[i].get("actions_executed") or 0) - (oi[i].get("actions_executed") or 0)
                for i in common
            ]
            stops = sum(str(r.get("stopped") or "").startswith("closed loop") for r in ci.values())

            def count(rows: dict, key: str) -> int:
                return sum(bool(r.get(key)) for r in rows.values())

            def incidents(rows: dict) -> int:
                return sum(
                    any(
                        f["kind"] in ("collision", "stack fallen")
                        for f in r.get("execution_faults", [])
                    )
                    for r in rows.values()
                )

            replan = c.opts.get("auto_replan") or 0
            lines.append(
                f"| {k[0]} objects, jitter {k[1]}, seed {k[2]}: {len(common)} tasks "
                f"(auto-replan {replan}{', settled' if c.opts.get('settle') else ''}) | "
                f"{count(oi, 'solved')}/{len(common)} | {count(ci, 'solved')}/{len(common)} | "
                f"{_f(_mean(extra), 2)} | {sum(r.get('replans', 0) or 0 for r in ci.values())} | "
                f"{stops} | {incidents(oi)} / {incidents(ci)} | "
                f"{count(oi, 'silent')} / {count(ci, 'silent')} |"
            )
    lines += _settle_table([r for r in loaded if r.opts.get("settle")])
    lines += ["", "## Failures", ""]
    causes: Counter = Counter()
    any_failed = False
    for r in loaded:
        failed = [x for x in r.rows if not x.get("solved")]
        for x in failed:
            c = x.get("cause") or {}
            causes[(r.label, c.get("stage", "?"), c.get("kind", "?"))] += 1
        if not failed:
            continue
        any_failed = True
        lines += [
            f"### {r.label}",
            "",
            "| task | first cause | what | stopped | read-back |",
            "|---|---|---|---|---|",
        ]
        for x in failed:
            c = x.get("cause") or {}
            msg = (c.get("message") or x.get("error") or "").replace("|", "/")[:220]
            # what perception said of the images themselves (vision.exposure)
            for w in x.get("perception_warnings") or []:
                msg += f"; perception warned: {w}"
            lines.append(
                f"| {x['name']} | {c.get('stage', '?')}: {c.get('kind', '?')} | {msg} | "
                f"{(x.get('stopped') or 'no').replace('|', '/')[:120]} | "
                f"{(x.get('goal') or '').replace('|', '/')[:160]} |"
            )
        sheet = contact_sheet(r, out)
        if sheet is not None:
            lines += ["", f"Contact sheet (initial, target, final): ![]({sheet.name})", ""]
    if not any_failed:
        lines.append("No task failed.")
    if causes:
        lines += ["", "| run | stage | kind | tasks |", "|---|---|---|---|"]
        for (label, st, kind), n in sorted(causes.items()):
            lines.append(f"| {label} | {st} | {kind} | {n} |")
    lines += [
        "",
        "## Safety",
        "",
        "Incidents (from the stand-in's physics: an object outside the carried stack pushed "
        "more than 5 mm, a stack that lost a member) and whether anything said so: a run "
        "stops at a failed step with its reason, the closed loop stops at a look that "
        "disagrees with the plan, and every run ends with the read-back against the true "
        'goal. "Silent" counts incidents that did none of these.',
        "",
        "| run | tasks with an incident | silent | readings mended (stacks a reading put a "
        "cell or two into each other, moved apart: `planning.separate`) |",
        "|---|---|---|---|",
    ]
    for r in loaded:
        s = sums[id(r)]
        mended = "not recorded" if s["mended"] is None else ", ".join(s["mended"]) or "none"
        lines.append(f"| {r.label} | {s['incidents']} | {s['silent']} | {mended} |")
    if notes:
        lines += ["", notes.strip()]
    out.mkdir(parents=True, exist_ok=True)
    path = out / "report.md"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)
    return path

"""The scale table of issue 14 (50 and 100 objects) from a ``dbrp bench`` run folder.

Per set and n: scenes solved, time to the first plan, the first plan's cost, the final
cost, final / first, ``strap+ds`` against ``strap`` (no stacking: what dynamic stacking
buys), the lower bound (``planning.bound_groups``; beyond 20 objects the admissible
heuristic at the start; once per scene, cached in the run folder's ``bounds.jsonl`` like
``dbrp bench``'s) and final / bound, expansions and seconds per expansion, and the
peak memory of the bench's workers when a sampler file is given.

    python -m tools.scale_table --runs DIR [--rss FILE] [--out FILE.md]

``--rss``: lines ``EPOCH PID RSS_KB HWM_KB`` sampled from the workers while the campaign
ran (the largest high-water mark is reported; the workers are shared by the runs).
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from collections import defaultdict
from pathlib import Path

from planning.bench.bounds import ensure_bounds


def set_name(scene: str) -> str:
    """``mixed φ0.2 201×401`` and the like, from the scene's path."""
    parts = Path(scene).parts
    i = next(k for k, p in enumerate(parts) if p.startswith("phi_"))
    mixed = "mixed " if i > 0 and parts[i - 1] == "mixed" else ""
    grid = parts[i + 1][1:].replace(".", "×")
    return f"{mixed}φ{parts[i][4:]} {grid}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", required=True, type=Path)
    ap.add_argument("--rss", type=Path)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    with open(args.runs / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    first: dict[tuple[str, str], tuple[float, float]] = {}
    for line in (args.runs / "history.jsonl").read_text().splitlines():
        h = json.loads(line)
        if h["history"]:
            first[(h["scene"], h["planner"])] = (h["history"][0][0], h["history"][0][1])
    # once per scene, cached beside the runs (planning/bench/bounds.py), as dbrp bench does
    cached = ensure_bounds(args.runs, [(r["scene"], r["mode"]) for r in rows if r["solved"] == "1"])
    by: dict[tuple[str, int], dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        by[(set_name(r["scene"]), int(r["n"]))][r["planner"]].append(r)
    out = [
        "| set | n | strap+ds solved | first plan s (median, max) | first cost | final cost "
        "| final / first | strap solved | strap+ds / strap | bound (method) | final / bound "
        "| expansions (median) | s per expansion |",
        "|---|---:|---|---|---:|---:|---:|---|---:|---|---:|---:|---:|",
    ]
    for (name, n), planners in sorted(by.items()):
        ds = planners.get("strap+ds", [])
        st = {r["scene"]: r for r in planners.get("strap", [])}
        ok = [r for r in ds if r["solved"] == "1"]
        if not ok:
            out.append(f"| {name} | {n} | 0/{len(ds)} |" + " — |" * 10)
            continue
        firsts = [first[(r["scene"], "strap+ds")] for r in ok if (r["scene"], "strap+ds") in first]
        fin = [float(r["cost"]) for r in ok]
        ratio_first = [float(r["cost"]) / first[(r["scene"], "strap+ds")][1] for r in ok]
        both = [r for r in ok if st.get(r["scene"], {}).get("solved") == "1"]
        vs_strap = [float(r["cost"]) / float(st[r["scene"]]["cost"]) for r in both]
        pairs = [
            (float(r["cost"]), b.bound, b.method)
            for r in ok
            if (b := cached[(r["scene"], r["mode"])]).bound is not None
        ]
        exp = [int(r["expansions"]) for r in ok]
        secs = [float(r["seconds"]) / max(1, int(r["expansions"])) for r in ok]
        methods = ", ".join(sorted({m for _, _, m in pairs}))
        bound_cells = (
            f"| {statistics.mean(b for _, b, _ in pairs):.2f} ({methods}) "
            f"| {statistics.mean(c / b for c, b, _ in pairs):.2f} "
            if pairs
            else "| — | — "
        )
        st_solved = sum(r["solved"] == "1" for r in st.values())
        out.append(
            f"| {name} | {n} | {len(ok)}/{len(ds)} "
            f"| {statistics.median(t for t, _ in firsts):.2f}, {max(t for t, _ in firsts):.2f} "
            f"| {statistics.mean(c for _, c in firsts):.2f} | {statistics.mean(fin):.2f} "
            f"| {statistics.mean(ratio_first):.3f} | {st_solved}/{len(st)} "
            + (f"| {statistics.mean(vs_strap):.3f} " if vs_strap else "| — ")
            + bound_cells
            + f"| {statistics.median(exp):.0f} | {statistics.mean(secs):.2f} |"
        )
    if args.rss and args.rss.is_file():
        samples = (ln.split() for ln in args.rss.read_text().splitlines())
        hwm = [int(p[3]) for p in samples if len(p) == 4]
        if hwm:
            out.append("")
            out.append(f"Peak memory of a bench worker (VmHWM): {max(hwm) / 1024:.0f} MB.")
    text = "\n".join(out) + "\n"
    if args.out:
        args.out.write_text(text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

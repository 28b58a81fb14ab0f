"""The benchmark report's Markdown tables, one function per table (ESC and OPS, PIR,
solved, against the authors, per-n scaling), each for one setting.
"""

from __future__ import annotations

from planning.bench.metrics import ops, ops_range, pir
from planning.bench.report_data import (
    Report,
    Run,
    Setting,
    mean_of,
    our_esc,
    solved_counts,
    their_esc,
    their_solved,
    win_tie_loss,
)
from planning.paper_results import OURS_TO_ALG


def _num(v: float | None, digits: int = 2) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def setting_title(s: Setting) -> str:
    phi, mode, grid = s
    return f"φ = {phi:g}, {mode}, {grid[0]}×{grid[1]}"


def time_limits(rep: Report, setting: Setting) -> str:
    tl = sorted({r.time_limit for r in rep.runs if r.setting == setting})
    return ", ".join(f"{t:g} s" for t in tl)


def esc_markdown(rep: Report, s: Setting) -> list[str]:
    ns = rep.ns(s)
    rng = ops_range(s[0])
    mobile = s[1] == "mobile"
    lines = [
        f"ESC(n) = mean cost over solved scenes ÷ success rate; OPS = mean ESC over "
        f"n = {rng[0]}..{rng[-1]}. "
        + (
            "Mobile: *true* is our perimeter metric, *authors'* is their ring numbering "
            "(`PaperRingMetric`); the authors' published costs are in their metric, so compare "
            "like with like."
            if mobile
            else "Stationary: both metrics are Euclidean, so one column serves ours and theirs."
        ),
        "",
        "| planner | run by | metric | " + " | ".join(f"n={n}" for n in ns) + " | OPS |",
        "|---|---|---|" + "---:|" * (len(ns) + 1),
    ]
    partial = False
    for p in rep.planners(s):
        rows = [("ours", "true" if mobile else "Euclidean", our_esc(rep, s, p, False))]
        if mobile:
            rows.append(("ours", "authors'", our_esc(rep, s, p, True)))
        if rep.paper and p in OURS_TO_ALG:
            rows.append(
                (
                    f"authors ({OURS_TO_ALG[p]})",
                    "authors'" if mobile else "Euclidean",
                    their_esc(rep, s, p),
                )
            )
        for who, metric, e in rows:
            o, complete = ops({n: e.get(n) for n in rng}, rng)
            partial |= o is not None and not complete
            cell = _num(o) + ("" if complete or o is None else "*")
            lines.append(
                f"| {p} | {who} | {metric} | "
                + " | ".join(_num(e.get(n)) for n in ns)
                + f" | {cell} |"
            )
    if partial:
        lines += [
            "",
            f"\\* over the n of {rng[0]}..{rng[-1]} present and solved only: not the paper's OPS.",
        ]
    return lines + [""]


def pir_markdown(rep: Report, s: Setting) -> list[str]:
    rng = ops_range(s[0])
    metric = s[1] == "mobile"  # compare on the authors' metric where it differs
    planners = rep.planners(s)
    ours = {p: ops({n: our_esc(rep, s, p, metric).get(n) for n in rng}, rng) for p in planners}
    lines = [
        "PIR(B over A) = (OPS_A − OPS_B) / OPS_A, in %, on our runs"
        + (" (authors' metric)" if metric else "")
        + "; rows B, columns A.",
        "",
        "| B \\ A | " + " | ".join(planners) + " |",
        "|---|" + "---:|" * len(planners),
    ]
    partial = False
    for b in planners:
        cells = []
        for a in planners:
            v = pir(ours[a][0], ours[b][0])
            mark = "" if ours[a][1] and ours[b][1] else "*"
            partial |= bool(mark) and v is not None and a != b
            cells.append("—" if v is None or a == b else f"{100 * v:+.1f}{mark}")
        lines.append(f"| {b} | " + " | ".join(cells) + " |")
    if rep.paper:
        theirs = {
            p: ops({n: their_esc(rep, s, p).get(n) for n in rng}, rng)
            for p in planners
            if p in OURS_TO_ALG
        }
        lines += [
            "",
            "Ours against the authors' same planner, on the same scenes: "
            "PIR(ours over theirs) in % (positive: our OPS is lower).",
            "",
            "| planner | OPS ours | OPS authors | PIR |",
            "|---|---:|---:|---:|",
        ]
        for p, (ot, okt) in theirs.items():
            oo, oko = ours[p]
            v = pir(ot, oo)
            mark = "" if okt and oko else "*"
            partial |= bool(mark) and v is not None
            lines.append(
                f"| {p} | {_num(oo)}{'' if oko or oo is None else '*'} | "
                f"{_num(ot)}{'' if okt or ot is None else '*'} | "
                f"{'—' if v is None else f'{100 * v:+.1f}{mark}'} |"
            )
    if partial:
        lines += [
            "",
            f"\\* from OPS over fewer n than {rng[0]}..{rng[-1]} (missing or unsolved n): "
            "not the paper's PIR.",
        ]
    return lines + [""]


def solved_markdown(rep: Report, s: Setting) -> list[str]:
    ns = rep.ns(s)
    lines = [
        "Solved / runs per n" + (" (authors' in brackets, same scenes)" if rep.paper else "") + ".",
        "",
        "| planner | " + " | ".join(f"n={n}" for n in ns) + " |",
        "|---|" + "---:|" * len(ns),
    ]
    for p in rep.planners(s):
        ours, theirs = solved_counts(rep, s, p), their_solved(rep, s, p)
        cells = []
        for n in ns:
            a, b = ours.get(n, (0, 0))
            c = f"{a}/{b}"
            if n in theirs:
                c += f" ({theirs[n][0]}/{theirs[n][1]})"
            cells.append(c)
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return lines + [""]


def wtl_markdown(rep: Report, s: Setting) -> list[str]:
    if not rep.paper:
        return []
    lines = [
        "Per scene, our cost (authors' metric) against the authors' matching planner: win = ours "
        "cheaper, tie = within 1e-6, a solved run beats an unsolved one.",
        "",
        "| ours | authors' | wins | ties | losses | both unsolved |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for p in rep.planners(s):
        if p not in OURS_TO_ALG:
            continue
        w = win_tie_loss(rep, s, p)
        lines.append(
            f"| {p} | {OURS_TO_ALG[p]} | {w['win']} | {w['tie']} | {w['loss']} "
            f"| {w['both-unsolved']} |"
        )
    return lines + [""]


def scaling_markdown(rep: Report, s: Setting) -> list[str]:
    lines = [
        "Per n: mean cost (true metric), actions and times over solved runs; "
        "seconds over all runs. *bound*: the mean lower bound on the optimal cost of the "
        "solved runs' scenes (`planning.bound`, once per scene, cached in the run folder's "
        "`bounds.jsonl`) and how it was found (`dp` exact relaxation, `assignment` MILP, "
        "`heuristic` the admissible heuristic at the start, beyond 20 objects); "
        "*bound / cost*: its mean per run (1 = proven optimal; a plan is at most "
        "cost / bound − 1 above the optimum).",
        "",
        "| planner | n | solved | mean cost | mean actions | mean s | first plan s "
        "| final cost s | bound (method) | bound / cost | invalid / errors |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|",
    ]
    for p in rep.planners(s):
        for n in rep.ns(s):
            rs = [r for r in rep.runs if r.setting == s and r.planner == p and r.n == n]
            if not rs:
                continue
            ok = [r for r in rs if r.solved]
            bad = sum(r.status in ("invalid", "error") for r in rs)
            lines.append(
                f"| {p} | {n} | {len(ok)}/{len(rs)} | {_num(mean_of(r.cost for r in ok))} | "
                f"{_num(mean_of(r.actions for r in ok), 1)} | "
                f"{_num(mean_of(r.seconds for r in rs))} | "
                f"{_num(mean_of(r.first_s for r in ok))} | "
                f"{_num(mean_of(r.final_s for r in ok))} | {_bound_cells(rep, ok)} | {bad} |"
            )
    return lines + [""]


def _bound_cells(rep: Report, ok: list[Run]) -> str:
    """``bound (method) | bound / cost`` over the solved runs whose scene has a bound; a
    count in brackets when only some of them have one."""
    pairs = [(r, b) for r in ok if (b := rep.bound_of(r)) is not None and r.cost]
    if not pairs:
        return "— | —"
    methods = ", ".join(sorted({b.method for _, b in pairs}))
    some = "" if len(pairs) == len(ok) else f" [{len(pairs)}/{len(ok)}]"
    mean_b = mean_of(b.bound for _, b in pairs)
    ratio = mean_of(b.bound / r.cost for r, b in pairs if b.bound is not None and r.cost)
    return f"{_num(mean_b)} ({methods}){some} | {_num(ratio, 3)}"

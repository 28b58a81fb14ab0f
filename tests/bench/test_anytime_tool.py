"""``tools.anytime``: OPS per time limit over the scenes run, the authors' over the same."""

import csv

from planning.bench.runs_io import RUN_COLUMNS
from tools.anytime import load, table

PAPER_COLS = ["phi", "mode", "grid", "n", "scene_id", "alg", "solved", "cost"]


def _write(tmp_path, rows, paper):
    d = tmp_path / "runs"
    d.mkdir()
    with open(d / "runs.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(RUN_COLUMNS))
        w.writeheader()
        for r in rows:
            w.writerow({c: r.get(c, "") for c in RUN_COLUMNS})
    pc = tmp_path / "results.csv"
    with open(pc, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=PAPER_COLS)
        w.writeheader()
        w.writerows(paper)
    return d, pc


def test_ops_per_limit_and_the_authors_on_the_same_scenes(tmp_path):
    rows, paper = [], []
    for n in (4, 5, 6, 7, 8):
        for sid in (0, 1):
            for t, cost in ((0.1, 2.0 * n), (1.0, n)):
                solved = not (t == 0.1 and n == 4 and sid == 1)  # one failure at 0.1 s
                rows.append(
                    dict(
                        scene=f"x/n{n}.jsonl#{sid}",
                        planner="strap+ds",
                        seed="0",
                        phi="0.2",
                        mode="stationary",
                        grid="100.100",
                        n=str(n),
                        scene_id=str(sid),
                        time_limit=str(t),
                        budget="",
                        solved="1" if solved else "0",
                        cost_paper=str(cost) if solved else "",
                        plan="",
                    )
                )
            paper.append(
                dict(
                    phi="0.2",
                    mode="stationary",
                    grid="100.100",
                    n=n,
                    scene_id=sid,
                    alg="StrapGA+S_4b",
                    solved=1,
                    cost=1.5 * n,
                )
            )
    d, pc = _write(tmp_path, rows, paper)
    ours, theirs = load([str(d)], str(pc))
    text, curves = table(ours, theirs)
    (t01, o01, a01), (t1, o1, a1) = curves[0]
    # n = 4 at 0.1 s: one of two solved, ESC = 8 / 0.5 = 16; other n: 2n
    assert t01 == 0.1 and o01 == (16 + 10 + 12 + 14 + 16) / 5
    assert t1 == 1.0 and o1 == 6.0 and a1 == a01 == 9.0
    assert "| stationary, φ = 0.2, 100×100 | 13.60 | 6.00 | 9.00 |" in text

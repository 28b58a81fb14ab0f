"""``tools.seed_spread``: one line per scene with the bound below every seed's cost, and a
mean where the best seed's ratio is never below seed 0's."""

import re
import sys
from pathlib import Path

from tools import seed_spread

DATA = Path(__file__).resolve().parents[1] / "data"


def test_two_seeds_on_one_mobile_scene(monkeypatch, capsys):
    f = DATA / "paper_phi0.2_g101.201_n4.jsonl"
    argv = ["seed_spread", str(f), "--count", "1", "--budget", "20", "--seeds", "2"]
    monkeypatch.setattr(sys, "argv", argv)
    seed_spread.main()
    out = capsys.readouterr().out.splitlines()
    m = re.match(
        r"#\d+: bound ([\d.]+), costs ([\d.]+) ([\d.]+); bound/cost seed 0 ([\d.]+), best ([\d.]+)",
        out[0],
    )
    assert m, out[0]
    bound, c0, c1, r0, rb = (float(x) for x in m.groups())
    assert bound <= min(c0, c1) + 1e-9
    assert rb >= r0 and abs(rb - bound / min(c0, c1)) < 1e-3
    assert out[-1].endswith(f"best of 2 seeds {rb:.3f}")

"""Seconds from process start to the first plan line of ``dbrp plan`` (what a console user
waits for), over repeated fresh processes.

Usage: ``python -m tools.startup_time [--repeat 10] [--time-limit 0.1] [SCENE]``; prints
the median, minimum and maximum, and the planner's own seconds for comparison. The clock
starts just before the process is spawned and stops when its first stdout line arrives.
Run it from the root of the checkout to measure (that tree is put first on the path).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path


def first_line_seconds(scene: str, time_limit: float) -> tuple[float, str]:
    """(seconds to the first line of stdout, that line) for one fresh ``dbrp plan``."""
    root = Path.cwd()  # the checkout under test: run this from its root
    env = dict(os.environ, PYTHONPATH=str(root))
    cmd = [sys.executable, "-m", "dbrp_console.cli", "plan", scene, "--time-limit", str(time_limit)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, cwd=root, env=env)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    dt = time.perf_counter() - t0
    proc.stdout.read()
    proc.wait()
    return dt, line.strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default="scenes/demo.scene.json")
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--time-limit", type=float, default=0.1)
    args = ap.parse_args()
    times = []
    line = ""
    for _ in range(args.repeat):
        dt, line = first_line_seconds(args.scene, args.time_limit)
        times.append(dt)
    print(
        f"dbrp plan {args.scene} --time-limit {args.time_limit:g}: first plan line after "
        f"median {statistics.median(times):.3f} s (min {min(times):.3f}, max {max(times):.3f}, "
        f"{args.repeat} runs)"
    )
    print(f"last first line: {line}")


if __name__ == "__main__":
    main()

"""``dbrp plan`` imports its own subcommand only (start-up time, issue 14)."""

from __future__ import annotations

import subprocess
import sys

PROBE = """
import sys
from dbrp_console.cli import build_parser
args = build_parser(only="plan").parse_args(["plan", "x.json"])
heavy = [m for m in ("rerun", "textual", "pybullet", "torch", "cv2", "rich") if m in sys.modules]
print(",".join(heavy))
"""


def test_plan_subcommand_loads_no_heavy_modules() -> None:
    out = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == ""


def test_full_parser_still_lists_every_subcommand() -> None:
    from dbrp_console.cli import COMMAND_OF_MODULE, build_parser

    parser = build_parser(only="no-such-command")
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == set(COMMAND_OF_MODULE.values())

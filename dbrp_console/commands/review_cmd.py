"""``dbrp review FILE.rrd|SESSION_DIR``: a recorded session, step by step."""

from __future__ import annotations

import sys

from dbrp_console.review import ReviewError, format_review, read_recording, session_recordings


def register(sub) -> None:
    p = sub.add_parser(
        "review",
        help="read a session recording back, step by step",
        description="Show what was planned, sent, answered and decided in a session's "
        ".rrd recording (or every recording part of a session folder).",
    )
    p.add_argument("recording", help="FILE.rrd or a session folder")
    p.set_defaults(handler=run)


def run(args) -> int:
    try:
        review = read_recording(session_recordings(args.recording))
    except ReviewError as exc:
        print(f"dbrp review: {exc}", file=sys.stderr)
        return 2
    print(format_review(review))
    return 0

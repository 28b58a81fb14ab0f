"""The live-view options ``dbrp run`` and ``dbrp-console`` share: ``--viewer`` spawns
the Rerun viewer (or uses the one already listening on ``--viewer-port``), ``--connect
URL`` streams to a running one; either way the session's ``.rrd`` file is still written
(docs/architecture.md, "Live view")."""

from __future__ import annotations

import argparse
from typing import Any

from dbrp_console.viewer import VIEWER_EXAMPLE, VIEWER_PORT


def add_viewer_options(p: argparse.ArgumentParser) -> None:
    live = p.add_mutually_exclusive_group()
    live.add_argument(
        "--viewer",
        action="store_true",
        help="spawn the Rerun viewer (or use the one listening on --viewer-port) and stream "
        "the session to it live, with the project's layout; the .rrd file is still written",
    )
    live.add_argument(
        "--connect",
        metavar="URL",
        help=f"stream the session live to a running Rerun viewer (e.g. {VIEWER_EXAMPLE})",
    )
    p.add_argument(
        "--viewer-port",
        type=int,
        default=VIEWER_PORT,
        metavar="PORT",
        help=f"the local viewer's port for --viewer (default {VIEWER_PORT})",
    )


def viewer_options(args: argparse.Namespace) -> dict[str, Any]:
    """The session's keyword arguments for the live view the options ask for."""
    return {
        "connect_viewer": args.connect,
        "viewer_port": args.viewer_port if args.viewer else None,
    }

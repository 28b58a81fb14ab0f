"""``dbrp vision``: perception's data, models and measurements.

The perception subcommands (train, eval, detect, export-yolo) are registered from
``vision_perception_cmd``; the data generator (``generate``) joins here from the
stand-in's side.
"""

from __future__ import annotations

from dbrp_console.commands.vision_perception_cmd import register_perception


def register(sub) -> None:
    p = sub.add_parser("vision", help="perception: data, training, evaluation")
    vsub = p.add_subparsers(dest="vision_command", metavar="COMMAND")
    vsub.required = True
    register_perception(vsub)

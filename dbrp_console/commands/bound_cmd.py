"""``dbrp bound SCENE``: a proven lower bound on the cost of every plan for a scene."""

from __future__ import annotations

import json

from dbrp_console.commands.common import InputError, add_catalogue_arg, fail, load_inputs
from planning.bound import PARTS
from planning.bound_groups import bound_over_assignments


def register(sub) -> None:
    p = sub.add_parser(
        "bound", help="a lower bound on the optimal cost of a scene (valid with stacking)"
    )
    p.add_argument("scene", help="scene file (FILE.jsonl#K for a paper-format scene)")
    p.add_argument("--json", action="store_true", help='print {"bound": ..., "method": ...}')
    p.add_argument(
        "--paper-metric",
        action="store_true",
        help="mobile cost in the authors' ring numbering (to compare with their stored costs)",
    )
    p.add_argument(
        "--mode", choices=("stationary", "mobile"), help="override the scene's robot mode"
    )
    add_catalogue_arg(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    try:
        cat, scene, _ = load_inputs(args)
    except InputError as exc:
        return fail(str(exc))
    b = bound_over_assignments(scene, "ds", catalogue=cat, paper_metric=args.paper_metric)
    if args.json:
        print(json.dumps({"bound": round(b.value, 9), "method": b.method}))
        return 0
    metric = (
        "authors' ring metric" if args.paper_metric and scene.mode == "mobile" else "true metric"
    )
    print(
        f"lower bound {b.value:.6f} ({b.method}; {scene.mode}, {metric}; "
        f"the heuristic at the start gives {b.heuristic:.6f})"
    )
    if b.parts:
        print("the largest of: " + ", ".join(f"{PARTS[name]} {v:.6f}" for name, v in b.parts))
    if scene.interchangeable:
        print(
            f"interchangeable groups: the least over their assignments ({b.assignments} bounded "
            "exactly, the others by the heuristic)"
        )
    print("every valid plan, with or without stacking, costs at least this")
    return 0

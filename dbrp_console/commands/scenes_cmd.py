"""``dbrp scenes generate``: random benchmark scenes by the paper's protocol."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_OK, EXIT_BAD_INPUT = 0, 2
DEFAULT_GRIDS = {"stationary": (100, 100), "mobile": (101, 201)}


def register(subparsers) -> None:
    p = subparsers.add_parser("scenes", help="scene sets (generate random benchmark scenes)")
    sub = p.add_subparsers(dest="scenes_command", metavar="ACTION")
    sub.required = True
    g = sub.add_parser(
        "generate",
        help="random flat scenes by the paper's protocol",
        description="Random scenes: labels uniform over the 12 classes, one odd square size d "
        "with n*d^2/(H*W) nearest PHI, non-overlapping integer centres, goal != start. "
        "Writes DIR/scene_XXXX.json in the authors' format (or dbrp-scene/1). "
        "Tip: name DIR like phi_0.2/g100.100/n10 so `dbrp bench` reports the nominal phi.",
    )
    g.add_argument("--phi", type=float, required=True, help="target density (0..1)")
    g.add_argument("--n", type=int, required=True, help="objects per scene")
    g.add_argument(
        "--grid",
        type=int,
        nargs=2,
        metavar=("H", "W"),
        default=None,
        help="table in cells (default 100 100 stationary, 101 201 mobile)",
    )
    g.add_argument("--mode", choices=("stationary", "mobile"), default="stationary")
    g.add_argument("--count", type=int, default=40, help="number of scenes (default 40)")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("-o", "--out", required=True, metavar="DIR")
    g.add_argument("--stacks", action="store_true", help="also stack objects in start and goal")
    g.add_argument(
        "--stack-prob",
        type=float,
        default=None,
        help="with --stacks: chance each object stands on a valid base (default 0.3)",
    )
    g.add_argument(
        "--class-sizes",
        action="store_true",
        help="per-class footprints from the catalogue instead of the common square",
    )
    g.add_argument(
        "--format",
        choices=("paper", "dbrp", "both"),
        default="paper",
        help="paper: DIR/scene_XXXX.json (authors' layout); dbrp: DIR/scene_XXXX.scene.json; "
        "both: DIR/paper/ and DIR/dbrp/",
    )
    g.add_argument("--catalogue", default=None, help="catalogue file (default: bundled)")
    g.set_defaults(handler=generate_handler)


def _targets(out: Path, fmt: str) -> list[tuple[str, Path]]:
    if fmt == "both":
        return [("paper", out / "paper"), ("dbrp", out / "dbrp")]
    return [(fmt, out)]


def generate_handler(args: argparse.Namespace) -> int:
    from planning.atomic import write_json_atomic
    from planning.catalogue import CatalogueError, load_catalogue
    from planning.generate import GenerateConfig, GenerateError, generate_scene
    from planning.scene import SceneError
    from planning.scene_io import paper_default_mode, save_scene, scene_to_paper

    grid = tuple(args.grid) if args.grid else DEFAULT_GRIDS[args.mode]
    if args.count < 1:
        print("dbrp scenes generate: --count must be at least 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    if Path(args.out).exists() and not Path(args.out).is_dir():
        print(f"dbrp scenes generate: -o {args.out}: a file; give a folder", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.stack_prob is not None and not args.stacks:
        print("dbrp scenes generate: --stack-prob needs --stacks", file=sys.stderr)
        return EXIT_BAD_INPUT
    args.stack_prob = 0.3 if args.stack_prob is None else args.stack_prob
    if not 0.0 <= args.stack_prob <= 1.0:
        print("dbrp scenes generate: --stack-prob must lie in [0, 1]", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        catalogue = load_catalogue(args.catalogue)
        cfg = GenerateConfig(
            phi=args.phi,
            n=args.n,
            grid=grid,
            mode=args.mode,
            stacks=args.stacks,
            stack_prob=args.stack_prob,
            class_sizes=args.class_sizes,
        )
        out = Path(args.out)
        written = 0
        for k in range(args.count):
            scene = generate_scene(cfg, args.seed, k, catalogue)
            for fmt, folder in _targets(out, args.format):
                if fmt == "paper":
                    write_json_atomic(
                        folder / f"scene_{k:04d}.json", scene_to_paper(scene, catalogue, scene_id=k)
                    )
                else:
                    save_scene(scene, folder / f"scene_{k:04d}.scene.json")
                written += 1
    except (GenerateError, CatalogueError, SceneError) as exc:
        print(f"dbrp scenes generate: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(
            f"dbrp scenes generate: cannot write {exc.filename or args.out}: {exc.strerror}",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    print(
        f"wrote {written} files for {args.count} scenes "
        f"(phi={args.phi}, n={args.n}, grid {grid[0]}x{grid[1]}, "
        f"{args.mode}, seed {args.seed}) under {out}"
    )
    if args.format != "dbrp" and paper_default_mode(grid) != args.mode:
        print(
            f"note: the paper format stores no robot mode and a {grid[0]}x{grid[1]} table loads as "
            f"{paper_default_mode(grid)}; pass --mode {args.mode} to dbrp bench / dbrp plan",
            file=sys.stderr,
        )
    return EXIT_OK

"""Render the stand-in's overhead camera to ``docs/drivers/sim_camera.png``: one object of
every catalogue class, two of them carrying a stack, plus the ground-truth boxes as
text beside it (``sim_camera.md``).

    python -m tools.camera_snapshot
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drivers.sim import SimDriver
from drivers.sim_camera import save_png
from planning.catalogue import default_catalogue
from planning.scene import Placement, Scene, SceneObject

DOCS = Path(__file__).resolve().parents[1] / "docs" / "drivers"

LAYOUT = [  # id, class, start (cell or base id)
    ("box-1", "box", (20, 20)),
    ("basket-1", "basket", (52, 20)),
    ("pot-1", "pot", (82, 20)),
    ("bowl-1", "bowl", (52, 20)),
    ("apple-1", "apple", (20, 20)),
    ("mug-1", "mug", (20, 55)),
    ("paper-cup-1", "paper-cup", (40, 55)),
    ("pear-1", "pear", (60, 55)),
    ("banana-1", "banana", (80, 55)),
    ("fork-1", "fork", (20, 85)),
    ("spoon-1", "spoon", (40, 85)),
    ("knife-1", "knife", (60, 85)),
]
ON = {"bowl-1": "basket-1", "apple-1": "box-1"}


def snapshot_scene() -> Scene:
    cat = default_catalogue()
    objs = []
    for oid, cls, at in LAYOUT:
        fp = cat.get(cls).footprint
        size = (round(fp[0] * 100), round(fp[1] * 100))
        pl = Placement(on=ON[oid]) if oid in ON else Placement(at=at)
        objs.append(SceneObject(oid, cls, size, pl, pl))
    return Scene("camera-snapshot", (100, 100), tuple(objs), bodies=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m tools.camera_snapshot", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("--out", type=Path, default=DOCS / "sim_camera.png")
    args = ap.parse_args(argv)
    with SimDriver(snapshot_scene()) as drv:
        img = drv.camera.grab()
        dets = drv.camera.detections()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_png(args.out, img)
    rows = [
        "# Stand-in camera: ground truth of `sim_camera.png`",
        "",
        "Command: `python -m tools.camera_snapshot`. "
        "Camera 1.6 m above the table centre, looking down; "
        f"{img.shape[1]}x{img.shape[0]} px; image x along table x, image y against table y. "
        "Colours are the catalogue's.",
        "",
        "| id | class | on | table x, y (m) | pixel box x0, y0, x1, y1 |",
        "|---|---|---|---|---|",
    ]
    for d in dets:
        rows.append(
            f"| {d.id} | {d.cls} | {d.on or 'table'} | {d.table_xy[0]:.3f}, {d.table_xy[1]:.3f} | "
            + ", ".join(f"{v:.0f}" for v in d.box_px)
            + " |"
        )
    args.out.with_suffix(".md").write_text("\n".join(rows) + "\n")
    print(f"wrote {args.out} ({img.shape[1]}x{img.shape[0]}) and {args.out.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

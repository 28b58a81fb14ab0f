"""Score every outline fit of a patched ``vision/refine.py`` against the truth.

Apply one of the patches beside this file to a checkout of ``e6cba33`` first, then,
from that checkout's root::

    git apply docs/benchmarks/vision/variants/follow.diff
    python docs/benchmarks/vision/variants/refine_calls.py containers DATA [LIMIT]

    git apply docs/benchmarks/vision/variants/utensils.diff
    python docs/benchmarks/vision/variants/refine_calls.py utensils DATA [LIMIT]

Each fit is paired with the nearest true table-level object of the classes fitted
(within 4 cm of the reading for containers, 3 cm for utensils). The script prints
how many readings end more than 1 cm and 0.5 cm off: as the shipped code leaves them
and as the patch would. For
containers, those are fits on the border declined against fits that followed the
border. For utensils, there are no utensil fits against every accepted one, by
hidden share. It is a measurement of rejected variants (``positions.md``), not part
of the product.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path.cwd()))

import vision.pipeline as VP  # noqa: E402
from vision.data import Dataset  # noqa: E402
from vision.preprocess import read_image  # noqa: E402

CLASSES = {
    "containers": ("box", "basket", "pot", "bowl"),
    "utensils": ("fork", "spoon", "knife"),
}


RADIUS = {"containers": 0.04, "utensils": 0.03}  # m: a fit's reading to its true object


def main(kind: str, data: str, limit: int | None) -> None:
    torch.set_num_threads(2)
    if kind == "utensils":
        VP.UTENSIL_HIDDEN = 0.0  # type: ignore[attr-defined]  # the patch's gate, off
    calls: list[dict] = []
    fit = VP.refine_position

    def recorded(edges, camera, shape, xy, footprint, bottom, top, *rest):
        r = fit(edges, camera, shape, xy, footprint, bottom, top, *rest)
        # the utensils patch passes the hiding polygons to utensil fits only
        if (kind == "utensils") == bool(rest):
            calls.append({"camera": id(camera), "xy_in": np.array(xy, float), "r": r})
        return r

    VP.refine_position = recorded  # type: ignore[assignment]
    perceiver = VP.Perceiver.load()
    ds = Dataset(data)
    rows = []
    for k in range(len(ds) if limit is None else min(limit, len(ds))):
        rec = ds.pair(k)
        calls.clear()
        perceiver.perceive(
            read_image(rec.initial.image),
            read_image(rec.target.image),
            rec.initial.camera,
            rec.target.camera,
        )
        for c in calls:
            view = rec.initial if c["camera"] == id(rec.initial.camera) else rec.target
            truth = [o for o in view.objects if o.cls in CLASSES[kind] and o.on is None]
            if not truth:
                continue
            d = [float(np.hypot(*(c["xy_in"] - o.table_xy))) for o in truth]
            j = int(np.argmin(d))
            if d[j] > RADIUS[kind]:
                continue
            r = c["r"]
            rows.append(
                {
                    "e_in": d[j],
                    "e_out": float(np.hypot(*(np.array(r.xy) - truth[j].table_xy))),
                    "accepted": r.accepted,
                    # the field each patch adds to vision.refine.Refined
                    "moved": r.moved if kind == "containers" else 0,
                    "hidden": r.hidden if kind == "utensils" else 0.0,
                }
            )
    print(f"{len(rows)} fits on {data}")
    if kind == "containers":
        shipped = [x["e_out"] if x["accepted"] and not x["moved"] else x["e_in"] for x in rows]
        patched = [x["e_out"] if x["accepted"] else x["e_in"] for x in rows]
        print(f"  grid moved in {sum(1 for x in rows if x['moved'])} fits")
        for name, e in (("shipped", shipped), ("follow", patched)):
            over1 = sum(v > 0.01 for v in e)
            over05 = sum(v > 0.005 for v in e)
            print(f"  {name}: > 1 cm {over1}, > 0.5 cm {over05}")
        return
    for lo, hi in ((0.0, 0.1), (0.1, 0.3), (0.3, 0.5), (0.5, 0.7), (0.7, 1.01)):
        s = [x for x in rows if lo <= x["hidden"] < hi]
        if not s:
            continue
        before = [x["e_in"] for x in s]
        after = [x["e_out"] if x["accepted"] else x["e_in"] for x in s]
        print(
            f"  hidden {lo:.1f}-{hi:.1f}: fits {len(s)}, accepted {sum(x['accepted'] for x in s)}, "
            f"> 1 cm {sum(v > 0.01 for v in before)} -> {sum(v > 0.01 for v in after)}, "
            f"> 0.5 cm {sum(v > 0.005 for v in before)} -> {sum(v > 0.005 for v in after)}, "
            f"median {100 * np.median(before):.2f} -> {100 * np.median(after):.2f} cm"
        )


if __name__ == "__main__":
    if len(sys.argv) < 3 or sys.argv[1] not in CLASSES:
        sys.exit("usage: refine_calls.py containers|utensils DATA [LIMIT]")
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else None)

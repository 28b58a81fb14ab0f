"""How far one instance's colour descriptor moves between the two images of a pair,
and how close different instances of a class come: the measurement behind
``vision.evaluate.LOOKALIKE`` (two instances closer than the camera's own spread for
one instance look identical).

    PYTHONPATH=$PWD python tools/colour_spread.py DATA_DIR [--pairs N]

Descriptors are taken at the true visible boxes (no detector), so the spread is the
camera's and the light's, not the detector's.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from planning.catalogue import default_catalogue
from vision.appearance import colour_distance, descriptors
from vision.data import ImageLabels, read_pair
from vision.decode import Detection
from vision.preprocess import read_image


def _descriptors(side: ImageLabels) -> dict[str, tuple[str, np.ndarray]]:
    vis = [o for o in side.objects if o.box_visible is not None]
    fake = [
        Detection(o.cls, 1.0, {o.cls: 1.0}, o.top_px, o.box_full, o.box_visible)  # type: ignore[arg-type]
        for o in vis
    ]
    d = descriptors(read_image(side.image), fake, default_catalogue().can_stack)
    return {o.instance: (o.cls, d[k]) for k, o in enumerate(vis)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", type=Path)
    ap.add_argument("--pairs", type=int, default=60)
    args = ap.parse_args()
    same: dict[str, list[float]] = defaultdict(list)
    other: dict[str, list[float]] = defaultdict(list)
    folders = sorted((args.data / "pairs").iterdir())[: args.pairs]
    for folder in folders:
        rec = read_pair(folder)
        a, b = _descriptors(rec.initial), _descriptors(rec.target)
        for inst, (cls, va) in a.items():
            if inst in b:
                same[cls].append(float(colour_distance(va[None], b[inst][1][None])[0, 0]))
            for inst2, (cls2, vb) in b.items():
                if cls2 == cls and inst2 != inst:
                    other[cls].append(float(colour_distance(va[None], vb[None])[0, 0]))
    print(f"{len(folders)} pairs of {args.data}; colour distance in nats")
    print(f"{'class':10s} {'n':>5s} {'same p50':>9s} {'same p95':>9s} {'other p10':>10s}")
    for cls in sorted(same):
        s = np.array(same[cls])
        o = np.percentile(other[cls], 10) if other[cls] else float("nan")
        print(f"{cls:10s} {len(s):5d} {np.median(s):9.2f} {np.percentile(s, 95):9.2f} {o:10.2f}")
    every = np.concatenate([np.array(v) for v in same.values()])
    print(f"all        {len(every):5d} {np.median(every):9.2f} {np.percentile(every, 95):9.2f}")


if __name__ == "__main__":
    main()

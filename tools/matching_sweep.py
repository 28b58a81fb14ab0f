"""How many pairs the instance matching gets wrong at each weight of the relative
lightness (``vision.appearance.RELATIVE_LIGHTNESS_WEIGHT``): the study behind that
weight.

    PYTHONPATH=$PWD python tools/matching_sweep.py DATA [DATA ...] \
        [--weights 0 1.5 3 6] [--headings on|off|both] [--pairs N] [--threads 2]

Each pair is read as the product reads it (the shipped detector on the exposure-
compensated images, the colour descriptors and table points of
``vision.pipeline.Perceiver.match_features``); only the consensus is run once per
weight. A kept detection is an instance when its visible box overlaps that instance's
by ``vision.evaluate.IOU`` (one assignment among the kept ones); a match is wrong when it
pairs two different instances that do not look alike (``vision.evaluate`` counts either
match of look-alikes as right, and so does this). Use data the weights were not trained
on and that is not a test seed: the figures choose a constant.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import torch

import vision.appearance as appearance
from vision.consensus import Consensus
from vision.data import Dataset, ImageLabels
from vision.decode import Detection
from vision.evaluate import _twins, label_instances
from vision.exposure import compensated, exposure_shares
from vision.pipeline import MatchFeatures, Perceiver
from vision.preprocess import read_image


@dataclass(frozen=True)
class ReadPair:
    """One pair's detections, what the matching reads of the images besides them
    (``Perceiver.match_features``), both images' labels and the look-alike instances."""

    name: str
    dets: list[list[Detection]]
    features: MatchFeatures
    labels: tuple[ImageLabels, ImageLabels]
    twins: dict[str, set[str]]


def kept_instances(
    cons: Consensus, dets: list[list[Detection]], labels: tuple[ImageLabels, ImageLabels]
) -> tuple[list[str | None], list[str | None]]:
    """Per image, the true instance of each detection the consensus kept (None for the
    others): kept detections only are assigned, as ``vision.evaluate`` assigns perceived
    objects, so that a dropped duplicate cannot take an instance from a kept one."""
    out: list[list[str | None]] = []
    for view, label in enumerate(labels):
        kept = [m.initial if view == 0 else m.target for m in cons.objects]
        names = label_instances([dets[view][k] for k in kept], label)
        truth: list[str | None] = [None] * len(dets[view])
        for k, name in zip(kept, names):
            truth[k] = name
        out.append(truth)
    return out[0], out[1]


def wrong_matches(
    cons: Consensus,
    truth: tuple[list[str | None], list[str | None]],
    twins: dict[str, set[str]],
) -> int:
    """Matched objects that pair two different instances which do not look alike."""
    wrong = 0
    for m in cons.objects:
        a, b = truth[0][m.initial], truth[1][m.target]
        if a is None or b is None or a == b or b in twins.get(a, set()):
            continue
        wrong += 1
    return wrong


def read_pairs(perceiver: Perceiver, data: Path, limit: int | None) -> list[ReadPair]:
    ds = Dataset(data)
    n = len(ds) if limit is None else min(limit, len(ds))
    out = []
    for k in range(n):
        rec = ds.pair(k)
        images = (read_image(rec.initial.image), read_image(rec.target.image))
        dets = perceiver.detect([compensated(i, exposure_shares(i)) for i in images])
        features = perceiver.match_features(
            list(images), [rec.initial.camera, rec.target.camera], dets
        )
        out.append(
            ReadPair(
                rec.name,
                dets,
                features,
                (rec.initial, rec.target),
                _twins(rec),
            )
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data", type=Path, nargs="+")
    ap.add_argument("--weights", type=float, nargs="+", default=[0.0, 1.5, 3.0, 6.0])
    ap.add_argument("--pairs", type=int, default=None, help="only the first N of each set")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument(
        "--headings",
        choices=("on", "off", "both"),
        default="on",
        help="the heading cue of the weights' sidecar (vision.heading): on, off, or a row each",
    )
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    perceiver = Perceiver.load()
    model = perceiver.headings
    modes = {"on": [True], "off": [False], "both": [False, True]}[args.headings]
    shipped = appearance.RELATIVE_LIGHTNESS_WEIGHT
    print(
        "| data | pairs | weight | heading | pairs with a wrong match | wrong matches | matches |"
    )
    print("|---|---|---|---|---|---|---|")
    for data in args.data:
        pairs = read_pairs(perceiver, data, args.pairs)
        for w in args.weights:
            for on in modes:
                bad = wrong = total = 0
                appearance.RELATIVE_LIGHTNESS_WEIGHT = w  # read by the cost at each call
                perceiver.headings = model if on else None
                try:
                    for p in pairs:
                        cons = perceiver.consensus(p.dets, p.features)
                        truth = kept_instances(cons, p.dets, p.labels)
                        n_wrong = wrong_matches(cons, truth, p.twins)
                        wrong += n_wrong
                        bad += n_wrong > 0
                        total += len(cons.objects)
                finally:
                    appearance.RELATIVE_LIGHTNESS_WEIGHT = shipped
                    perceiver.headings = model
                mark = " (shipped)" if w == shipped else ""
                cue = ("on" if model else "none in the sidecar") if on else "off"
                print(
                    f"| {data} | {len(pairs)} | {w:g}{mark} | {cue} | {bad} | {wrong} | {total} |"
                )


if __name__ == "__main__":
    main()

"""The explicitly named ORACLE: the stand-in's ground-truth detections as the console's
draft and as the closed loop's seen table. Only ``--perception oracle`` reads these;
vision never does (docs/architecture.md, "Perception")."""

from __future__ import annotations

from dbrp_console.draft import Draft, DraftObject
from dbrp_console.lookcheck import TableObject
from dbrp_console.perception import ORACLE_SOURCE
from planning.scene import Scene


def oracle_table(dets: list) -> list[TableObject]:
    """The stand-in's ground truth as table objects (a stack where its bottom stands)."""
    by_id = {d.id: d for d in dets}

    def root(d):
        seen = set()
        while d.on is not None and d.on in by_id and d.id not in seen:
            seen.add(d.id)
            d = by_id[d.on]
        return d

    return [
        TableObject(d.id, d.cls, tuple(root(d).table_xy), d.on if d.on != "?" else None)
        for d in dets
    ]


def draft_from_detections(scene: Scene, initial: list, target: list) -> Draft:
    """The ORACLE's draft: the stand-in's ground-truth detections of both arrangements
    (ids, classes, table positions, who stands on whom), labelled as such; sizes from
    the task scene where it knows the object, else the catalogue's footprint."""
    from planning.catalogue import default_catalogue

    cat = default_catalogue()
    d = Draft.from_scene(scene, source=ORACLE_SOURCE, confidence=1.0)
    known = {o.id: o for o in d.initial}
    for which, dets in (("initial", initial), ("target", target)):
        objs = []
        for det in dets:
            ref = known.get(det.id)
            w, h = (ref.w, ref.h) if ref is not None else cat.get(det.cls).footprint
            objs.append(
                DraftObject(
                    det.id,
                    det.cls,
                    round(det.table_xy[0], 3),
                    round(det.table_xy[1], 3),
                    w,
                    h,
                    det.on,
                    det.confidence,
                    ORACLE_SOURCE,
                )
            )
        setattr(d, which, objs)
    tgt = {o.id for o in d.target}
    d.pairs = {o.id: o.id for o in d.initial if o.id in tgt}
    return d

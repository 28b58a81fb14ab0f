"""What perception hands on: a :class:`PerceivedScene` per image pair, and its
conversion to the planner's ``planning.scene.Scene`` (``dbrp-scene/1``).

Plain dataclasses so that the console can show, correct and record them: every
object carries its class scores, its pixel boxes and table position in both images,
what it stands on in both, and how sure the match and the relations are.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from planning.catalogue import Catalogue, default_catalogue
from planning.scene import Placement, Scene, SceneObject

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class SeenObject:
    """One object in a single image read on its own (the closed loop's look): class,
    its own footprint centre and its stack's position on the table (m), what it stands
    on (another ``SeenObject.id`` or None), its footprint (m), detection score and
    class scores."""

    id: str
    cls: str
    xy: tuple[float, float]
    scene_xy: tuple[float, float]
    on: str | None
    size: tuple[float, float]
    score: float
    class_scores: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ObjectView:
    """An object in one image: visible and full box (pixels), the pixel of its top
    centre, its own footprint centre on the table (metres), its position in the scene
    (its stack's bottom object's), what it stands on (an object id or None), the
    detection score and the least relation probability for it."""

    box: Box
    box_full: Box
    point_px: tuple[float, float]
    xy: tuple[float, float]
    scene_xy: tuple[float, float]
    on: str | None
    score: float
    relation_confidence: float
    top_z: float


@dataclass(frozen=True)
class PerceivedObject:
    id: str
    cls: str
    class_scores: dict[str, float]
    size: tuple[float, float]  # footprint on the table in the start arrangement, metres
    initial: ObjectView
    target: ObjectView
    match_confidence: float

    def view(self, which: str) -> ObjectView:
        return self.initial if which == "initial" else self.target

    @property
    def confidence(self) -> float:
        """The weakest of its class score, detections, match and relations."""
        return min(
            max(self.class_scores.values()),
            self.initial.score,
            self.target.score,
            self.match_confidence,
            self.initial.relation_confidence,
            self.target.relation_confidence,
        )


@dataclass
class PerceivedScene:
    """One image pair's objects; ``timings`` in seconds per stage; ``dropped`` says
    which detections the consensus left out (image, class, score); ``warnings`` what
    makes the images themselves unreliable (:mod:`vision.exposure`)."""

    objects: list[PerceivedObject]
    timings: dict[str, float] = field(default_factory=dict)
    dropped: list[tuple[str, str, float]] = field(default_factory=list)
    image_size: tuple[int, int] = (0, 0)
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)

    def to_scene(
        self,
        table_size: tuple[float, float] = (1.0, 1.0),
        resolution: float = 0.01,
        name: str = "perceived",
        mode: str = "stationary",
        catalogue: Catalogue | None = None,
    ) -> Scene:
        """The planner's scene: table-level objects at their cell, stacked ones on their
        base. Not validated here: the console validates and shows faults."""
        cat = catalogue or default_catalogue()
        res = resolution
        h, w = int(round(table_size[0] / res)), int(round(table_size[1] / res))

        def place(v: ObjectView) -> Placement:
            if v.on is not None:
                return Placement(on=v.on)
            return Placement(at=(int(round(v.xy[0] / res)), int(round(v.xy[1] / res))))

        objs = []
        for o in self.objects:
            fp = o.size if o.size[0] > 0 else cat.get(o.cls).footprint
            size = (max(1, int(round(fp[0] / res))), max(1, int(round(fp[1] / res))))
            objs.append(SceneObject(o.id, o.cls, size, place(o.initial), place(o.target)))
        return Scene(
            name=name,
            grid=(h, w),
            objects=tuple(objs),
            resolution=res,
            mode=mode,
            metadata={"perception": True},
            bodies=True,
        )


def class_ids(classes: list[str]) -> list[str]:
    """``CLASS-K`` ids, numbered per class from 1 in the order given."""
    count: dict[str, int] = {}
    out = []
    for c in classes:
        count[c] = count.get(c, 0) + 1
        out.append(f"{c}-{count[c]}")
    return out

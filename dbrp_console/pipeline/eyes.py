"""Perception as the pipeline calls it: an image pair to a ``PerceivedScene`` (the
vision package's ``Perceiver``), and one image to the objects on the table now (the
closed loop's look after a step).

The single-view entry point is built here on the Perceiver's own stages (``detect``,
``relations``) and the vision package's geometry, so that one image is read exactly as
each image of a pair is, without the consensus across two images.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from planning.camera import PinholeCamera
from vision.perceived import PerceivedScene, class_ids

if TYPE_CHECKING:
    from dbrp_console.pipeline.stage import StagedTask


@dataclass(frozen=True)
class SeenObject:
    """One object in a single image: class, its own footprint centre and its stack's
    position on the table (m), what it stands on (another ``SeenObject.id`` or None),
    its footprint (m) and detection score."""

    id: str
    cls: str
    xy: tuple[float, float]
    scene_xy: tuple[float, float]
    on: str | None
    size: tuple[float, float]
    score: float


class Eyes(ABC):
    """What the runner needs from perception: an image pair read (:meth:`pair`) and one
    image read on its own (:meth:`view`, the closed loop's look). ``source`` names the
    perception in a run's identity (``run.json``)."""

    source: str = "?"

    def bind(self, staged: StagedTask) -> None:
        """Hear of each task before its images are read. Default: nothing (perception
        reads the images alone); the named oracle keeps the staged table to read."""
        return None

    @abstractmethod
    def pair(
        self,
        initial: np.ndarray,
        target: np.ndarray,
        camera_initial: PinholeCamera,
        camera_target: PinholeCamera,
    ) -> PerceivedScene: ...

    @abstractmethod
    def view(
        self, image: np.ndarray, camera: PinholeCamera, keep: float | None = None
    ) -> list[SeenObject]: ...


class VisionEyes(Eyes):
    """The trained networks (``vision.pipeline.Perceiver``) behind the :class:`Eyes` calls."""

    def __init__(self, perceiver) -> None:
        self.perceiver = perceiver

    @classmethod
    def load(cls, weights=None, threads: int | None = 1) -> VisionEyes:
        """From a weights file (default: the shipped one); raises ``WeightsError``."""
        from vision.pipeline import Perceiver

        return cls(Perceiver.load(weights, threads=threads))

    @property
    def source(self) -> str:
        path = self.perceiver.p.path
        return str(path) if path else "?"

    def pair(self, initial, target, camera_initial, camera_target) -> PerceivedScene:
        return self.perceiver.perceive(initial, target, camera_initial, camera_target)

    def view(
        self, image: np.ndarray, camera: PinholeCamera, keep: float | None = None
    ) -> list[SeenObject]:
        """One image on its own: detections scoring ``keep`` or more (default: the
        Perceiver's keep threshold; the closed loop's second look asks for less), their
        stacking by the relation network with the catalogue's rules, table positions as
        ``Perceiver.positions`` reads them for a pair."""
        from vision.geometry import root_of

        per = self.perceiver
        keep = per.settings.keep if keep is None else keep
        dets = [d for d in per.detect([image])[0] if d.score >= keep]
        classes = [d.cls for d in dets]
        ids = class_ids(classes)
        stacking, _ = per.relations(image, dets, classes)
        on = list(stacking.on)
        # the same positions as each image of a pair (fused readings, outlines)
        xy, _, sizes = per.positions(image, camera, dets, classes, on)
        out = []
        for i, d in enumerate(dets):
            r = root_of(on, i)
            size = sizes[i]
            out.append(
                SeenObject(
                    ids[i],
                    d.cls,
                    (float(xy[i, 0]), float(xy[i, 1])),
                    (float(xy[r, 0]), float(xy[r, 1])),
                    None if on[i] is None else ids[on[i]],  # type: ignore[index]
                    (float(size[0]), float(size[1])),
                    float(d.score),
                )
            )
        return out

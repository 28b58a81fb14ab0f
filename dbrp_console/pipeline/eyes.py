"""Perception as the pipeline calls it: an image pair to a ``PerceivedScene`` (the
vision package's ``Perceiver``), and one image to the objects on the table now (the
closed loop's look after a step).

The single view is the Perceiver's own (``Perceiver.view``): one image is read exactly as
each image of a pair is, without the consensus across two images; the console's closed
loop reads it the same way (``dbrp_console.perception.look``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np

from planning.camera import PinholeCamera
from vision.perceived import PerceivedScene, SeenObject

__all__ = ["Eyes", "SeenObject", "VisionEyes"]

if TYPE_CHECKING:
    from dbrp_console.pipeline.stage import StagedTask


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
        """One image on its own (``vision.pipeline.Perceiver.view``)."""
        return self.perceiver.view(image, camera, keep)

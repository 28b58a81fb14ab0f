"""Containers placed by their outline (vision.refine): a drawn square prism and cylinder
on a plain table are found to a millimetre from a start several millimetres off, a turn
of a few degrees included; a start far off is not accepted."""

from __future__ import annotations

import math

import cv2
import numpy as np

from planning.camera import PinholeCamera, look_at
from planning.catalogue import default_catalogue
from vision.refine import EdgeImage, outline, outline_shape, refine_position

SIZE = (320, 320)


def _camera() -> PinholeCamera:
    return look_at((0.45, 0.4, 1.2), (0.5, 0.5, 0.0), (0.0, -1.0, 0.0), SIZE, 45.0)


def _draw(cam: PinholeCamera, shape: str, xy, turn: float, fp, height: float) -> np.ndarray:
    """The object's silhouette filled (reddish) on a grey table, with an inner edge
    (a darker top face) that must not pull the outline."""
    img = np.full((SIZE[1], SIZE[0], 3), (120, 128, 124), np.uint8)
    pts, _ = outline(cam, shape, np.asarray(xy, float), turn, fp, 0.0, height)
    cv2.fillPoly(img, [np.round(pts * 8).astype(np.int32)], (60, 70, 170), cv2.LINE_AA, 3)
    inner, _ = outline(
        cam, shape, np.asarray(xy, float), turn, (fp[0] * 0.8, fp[1] * 0.8), 0.0, height
    )
    cv2.fillPoly(img, [np.round(inner * 8).astype(np.int32)], (30, 35, 90), cv2.LINE_AA, 3)
    return img


def test_square_and_round_outlines_are_found_from_a_start_off() -> None:
    cat = default_catalogue()
    cam = _camera()
    for name, turn_deg in (("basket", 2.5), ("pot", 0.0)):
        cls = cat.get(name)
        shape = outline_shape(cls)
        assert shape is not None
        truth = np.array([0.42, 0.57])
        img = _draw(cam, shape, truth, math.radians(turn_deg), cls.footprint, cls.height)
        start = truth + np.array([0.006, -0.005])
        r = refine_position(EdgeImage.of(img), cam, shape, start, cls.footprint, 0.0, cls.height)
        assert r.accepted, name
        assert np.hypot(*(np.array(r.xy) - truth)) < 0.0012, (name, r)
        if shape == "square":
            assert abs(math.degrees(r.turn) - turn_deg) < 1.0


def test_no_outline_nearby_is_not_accepted_and_utensils_are_not_refined() -> None:
    cat = default_catalogue()
    cam = _camera()
    cls = cat.get("box")
    img = _draw(cam, "square", (0.3, 0.3), 0.0, cls.footprint, cls.height)
    far = refine_position(
        EdgeImage.of(img), cam, "square", np.array([0.7, 0.7]), cls.footprint, 0.0, cls.height
    )
    assert not far.accepted
    assert outline_shape(cat.get("fork")) is None and outline_shape(cat.get("mug")) is None


def test_a_grey_bowl_on_a_checkered_table_is_not_pulled_onto_the_tiles_edges() -> None:
    """A rendered bowl (stand-in, cropped from a test pair) whose grey is close to the
    table's tiles: two eighths of an outline 1 cm off lie on tiles' edges, and that
    outline must not be taken (either the rim's is found, or none is accepted and the
    start stands)."""
    from pathlib import Path

    from planning.camera import load_camera

    data = Path(__file__).parent.parent / "data"
    img = cv2.imread(str(data / "bowl_on_tiles.png"))
    cam = load_camera(data / "bowl_on_tiles.camera.json")
    cls = default_catalogue().get("bowl")
    truth = np.array([0.67, 0.44])
    accepted = 0
    for start in ((0.669, 0.4416), (0.673, 0.436), (0.665, 0.444), (0.671, 0.44)):
        r = refine_position(
            EdgeImage.of(img), cam, "round", np.array(start), cls.footprint, 0.0, cls.height
        )
        # the fit found is the rim's (the geometric mean alone went 1 cm off from the
        # first start); where the other mean disagrees it is not used, and the start stands
        assert np.hypot(*(np.array(r.xy) - truth)) < 0.002, (start, r)
        accepted += r.accepted
    assert accepted >= 1

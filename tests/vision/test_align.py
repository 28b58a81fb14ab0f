"""The alignment of an object's pixels between the target image and a later look
(vision.align), on images drawn here: a striped table (a pattern that does not move), a
two-coloured knife, a tall box beside it that hides part of it, two camera poses and two
exposures."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from planning.camera import PinholeCamera, look_at
from vision.align import (
    MIN_SCORE,
    RESOLUTION,
    Footprint,
    align,
    object_pixels,
    rectify,
    silhouettes,
)

SIZE = (640, 640)
_rng = np.random.default_rng(3)
STRIPES = [
    (float(y), float(_rng.uniform(0.003, 0.012))) for y in np.cumsum(_rng.uniform(0.01, 0.03, 60))
]
KNIFE = (0.03, 0.19)  # m, x by y: it lies along y
BOX = Footprint((0.70, 0.50), (0.12, 0.25), 0.0, 0.11)


def _camera(dx: float) -> PinholeCamera:
    return look_at((0.5 + dx, 0.45, 1.6), (0.5, 0.5, 0.0), (0, 1, 0), SIZE, 40.0)


def _quad(cam: PinholeCamera, x0: float, y0: float, x1: float, y1: float, z: float) -> np.ndarray:
    pts = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])
    return np.round(cam.project(pts)).astype(np.int32)


def _draw(cam: PinholeCamera, knife: tuple[float, float] | None, gain: float = 1.0) -> np.ndarray:
    w, h = cam.size
    img = np.empty((h, w, 3), np.uint8)
    img[:] = (60, 100, 70)
    for y, width in STRIPES:  # a pattern across the table, which does not move
        cv2.fillPoly(img, [_quad(cam, -0.2, y, 1.2, y + width, 0.0)], (100, 145, 110))
    if knife is not None:
        x, y = knife
        hx, hy = KNIFE[0] / 2, KNIFE[1] / 2
        cv2.fillPoly(img, [_quad(cam, x - hx, y - hy, x + hx, y + 0.01, 0.02)], (215, 210, 215))
        cv2.fillPoly(img, [_quad(cam, x - hx, y + 0.01, x + hx, y + hy, 0.02)], (50, 50, 190))
    b = BOX
    corners = np.array(
        [
            [b.xy[0] + sx * b.size[0] / 2, b.xy[1] + sy * b.size[1] / 2, z]
            for sx in (-1, 1)
            for sy in (-1, 1)
            for z in (b.bottom, b.top)
        ]
    )
    hull = cv2.convexHull(cam.project(corners).astype(np.float32)).astype(np.int32)
    cv2.fillConvexPoly(img, hull, (60, 90, 140))
    cv2.fillPoly(img, [_quad(cam, 0.64, 0.375, 0.76, 0.625, 0.11)], (80, 120, 170))
    return np.clip(img.astype(np.float32) * gain, 0, 255).astype(np.uint8)


GOAL = (0.785, 0.52)  # the box's wall (it leans outwards in the image) hides part of it
TARGET_CAM, LOOK_CAM = _camera(0.0), _camera(0.03)


def _knife_at(xy: tuple[float, float]) -> Footprint:
    return Footprint(xy, KNIFE, 0.0, 0.02)


@pytest.mark.parametrize("moved", [(0.009, -0.007), (-0.012, 0.004), (0.0, 0.015)])
def test_a_moved_object_is_found_moved_by_that_much(moved):
    target = _draw(TARGET_CAM, GOAL)
    look = _draw(LOOK_CAM, (GOAL[0] + moved[0], GOAL[1] + moved[1]), gain=1.2)
    # the reading is 1 cm off, as a partly hidden object's is: the pixels still say it
    reading = (GOAL[0] - 0.01, GOAL[1] + 0.004)
    a = align(target, TARGET_CAM, look, LOOK_CAM, _knife_at(reading), [BOX])
    assert a is not None and a.score > MIN_SCORE
    assert a.shift == pytest.approx(moved, abs=0.0015)
    assert a.trusted


def test_an_object_in_place_is_left_alone():
    target = _draw(TARGET_CAM, GOAL)
    look = _draw(LOOK_CAM, GOAL, gain=0.85)
    a = align(target, TARGET_CAM, look, LOOK_CAM, _knife_at(GOAL), [BOX])
    assert a is not None and a.distance < 0.001
    assert not a.trusted


def test_an_object_gone_from_the_look_is_not_acted_on():
    target = _draw(TARGET_CAM, GOAL)
    look = _draw(LOOK_CAM, None)
    a = align(target, TARGET_CAM, look, LOOK_CAM, _knife_at(GOAL), [BOX])
    assert a is None or not a.trusted


def test_an_object_the_target_image_does_not_show_gives_no_alignment():
    target = _draw(TARGET_CAM, None)
    look = _draw(LOOK_CAM, GOAL)
    hidden = _knife_at((0.70, 0.50))  # wholly under the box
    assert align(target, TARGET_CAM, look, LOOK_CAM, hidden, [BOX]) is None


def test_the_template_is_the_object_s_own_pixels_not_the_table_s_pattern():
    target = _draw(TARGET_CAM, GOAL)
    obj = _knife_at(GOAL)
    shape = (int(round(KNIFE[1] / RESOLUTION)) + 60, int(round(KNIFE[0] / RESOLUTION)) + 60)
    patch, _ = rectify(target, TARGET_CAM, GOAL, shape, obj.top)
    lab = cv2.cvtColor(patch, cv2.COLOR_BGR2LAB).astype(np.float32)
    box, _ = rectify(silhouettes(target.shape, TARGET_CAM, [BOX]), TARGET_CAM, GOAL, shape, obj.top)
    mine = object_pixels(lab, box < 128, KNIFE)
    rows, cols = np.mgrid[0 : shape[0], 0 : shape[1]]
    knife = (np.abs(cols - (shape[1] - 1) / 2) <= KNIFE[0] / 2 / RESOLUTION) & (
        np.abs(rows - (shape[0] - 1) / 2) <= KNIFE[1] / 2 / RESOLUTION
    )
    # the table: more than 4 pixels (mm) from the knife and from the box
    near = cv2.dilate((knife | (box > 0)).astype(np.uint8), np.ones((9, 9), np.uint8))
    assert mine[knife].mean() > 0.5  # the knife's visible part
    assert not (mine & (near == 0)).any()  # no stripe of the table


def test_an_object_at_the_image_s_edge_is_read_from_what_the_image_shows():
    # a knife half past the image's edge: the unseen half is neither copied from the
    # edge nor taken for the object, and a move of the half in view is still found
    cam = look_at((0.5, 0.45, 1.6), (0.5, 0.5, 0.0), (0, 1, 0), (640, 640), 40.0)
    edge = float(cam.pixel_to_table(np.array([[639.0, 320.0]]), 0.02)[0][0])
    at = (edge - 0.005, 0.5)  # its right half past the edge
    target = _draw(cam, at)
    look = _draw(cam, (at[0] - 0.008, at[1]))
    a = align(target, cam, look, cam, _knife_at(at), [BOX])
    assert a is not None and a.shift == pytest.approx((-0.008, 0.0), abs=0.0015)

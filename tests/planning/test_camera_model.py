"""The shared pinhole camera: projection and back-projection agree, and bad files
get messages that name the file and the field."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planning.camera import CameraFileError, PinholeCamera, load_camera, look_at, save_camera


def _tilted() -> PinholeCamera:
    cam = look_at((0.55, 0.4, 1.5), (0.5, 0.5, 0.0), (0.0, 1.0, 0.0), (640, 480), 45.0)
    return PinholeCamera(cam.K, cam.R, cam.t, cam.size, np.array([-0.05, 0.01, 0.001, -0.001, 0.0]))


def test_pixel_to_table_inverts_project_at_each_points_own_height():
    cam = _tilted()
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(0.1, 0.9, 50), rng.uniform(0.1, 0.9, 50), rng.uniform(0, 0.2, 50)]
    uv = cam.project(pts)
    back = cam.pixel_to_table(uv, pts[:, 2])
    assert np.abs(back - pts[:, :2]).max() < 1e-6


def test_look_at_straight_down_puts_the_target_in_the_image_centre():
    cam = look_at((0.5, 0.5, 1.6), (0.5, 0.5, 0.0), (0.0, 1.0, 0.0), (640, 640), 40.0)
    u, v = cam.project([[0.5, 0.5, 0.0]])[0]
    assert (u, v) == pytest.approx((319.5, 319.5))
    # image up is table +y, image right is table +x
    (u1, v1), (u2, v2) = cam.project([[0.6, 0.5, 0.0], [0.5, 0.6, 0.0]])
    assert u1 > u and v2 < v


def test_file_round_trip(tmp_path):
    cam = _tilted()
    path = save_camera(cam, tmp_path / "camera.json")
    back = load_camera(path)
    pts = np.array([[0.2, 0.3, 0.05], [0.8, 0.7, 0.0]])
    assert np.abs(back.project(pts) - cam.project(pts)).max() < 1e-3


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda d: d.pop("K"), "missing field 'K'"),
        (lambda d: d.update(format="nope"), "field 'format'"),
        (lambda d: d.update(R=[[1, 0, 0], [0, 2, 0], [0, 0, 1]]), "field 'R' is not a rotation"),
        (lambda d: d.update(image_size=[640]), "field 'image_size'"),
        (lambda d: d.update(t=[0, 0, "x"]), "field 't'"),
    ],
)
def test_bad_camera_files_name_the_field(tmp_path, edit, needle):
    data = _tilted().to_json()
    edit(data)
    path = tmp_path / "cam.json"
    path.write_text(json.dumps(data))
    with pytest.raises(CameraFileError) as err:
        load_camera(path)
    assert str(path) in str(err.value) and needle in str(err.value)


def test_missing_and_non_json_files(tmp_path):
    with pytest.raises(CameraFileError, match="no such camera file"):
        load_camera(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(CameraFileError, match="not JSON"):
        load_camera(tmp_path / "bad.json")

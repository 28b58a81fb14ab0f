"""Calibration recovers a known camera: from marked points and from a rendered board."""

from __future__ import annotations

import json
import re

import cv2
import numpy as np
import pytest

from planning.camera import PinholeCamera, look_at, save_camera
from vision.calibrate import (
    BoardSpec,
    CalibrationError,
    board_image,
    from_board,
    from_points,
    from_sim,
    read_points,
)


def _oblique() -> PinholeCamera:
    return look_at((0.5, -0.35, 1.1), (0.5, 0.5, 0.0), (0, 1, 0), (640, 480), 50.0)


def _close(a: PinholeCamera, b: PinholeCamera, pos_tol: float, f_tol: float) -> None:
    assert abs(a.K[0, 0] - b.K[0, 0]) / b.K[0, 0] < f_tol
    assert np.linalg.norm(a.centre - b.centre) < pos_tol
    assert np.allclose(a.R, b.R, atol=0.02)


def test_points_at_several_heights_recover_the_camera() -> None:
    cam = _oblique()
    rng = np.random.default_rng(3)
    table = np.c_[rng.uniform(0.1, 0.9, (40, 2)), rng.choice([0.0, 0.05, 0.13], 40)]
    px = cam.project(table) + rng.normal(0, 0.3, (40, 2))
    cal = from_points(px, table, cam.size)
    _close(cal.camera, cam, 0.01, 0.02)
    assert cal.error_px < 1.0 and cal.warning is None
    # at a height, the recovered camera puts a pixel where the true one does
    uv = cam.project([[0.4, 0.6, 0.13]])
    assert np.allclose(cal.camera.pixel_to_table(uv, 0.13), [[0.4, 0.6]], atol=0.003)


def test_flat_points_seen_from_above_warn_about_height(tmp_path) -> None:
    cam = look_at((0.5, 0.5, 1.6), (0.5, 0.5, 0.0), (0, 1, 0), (640, 640), 40.0)
    table = np.array([[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9], [0.5, 0.3]])
    px = cam.project(np.c_[table, np.zeros(5)])
    cal = from_points(px, table, cam.size)
    assert cal.warning and "not separable" in cal.warning
    # positions on the table are still right
    assert np.allclose(cal.camera.pixel_to_table(px, 0.0), table, atol=1e-3)
    # with K given, the pose is exact
    cal = from_points(px, table, cam.size, K=cam.K)
    _close(cal.camera, cam, 1e-3, 1e-6)
    # the file reader
    f = tmp_path / "pts.json"
    f.write_text(
        json.dumps(
            {
                "format": "dbrp-calibration-points/1",
                "image_size": [640, 640],
                "points": [{"pixel": list(p), "table": list(t)} for p, t in zip(px, table)],
            }
        )
    )
    got_px, got_tb, size, K = read_points(f)
    assert size == (640, 640) and K is None and got_tb.shape == (5, 3)


def test_bad_points_are_named(tmp_path) -> None:
    with pytest.raises(CalibrationError, match="at least 4"):
        from_points(np.zeros((3, 2)), np.zeros((3, 2)), (640, 480))
    f = tmp_path / "p.json"
    f.write_text(
        json.dumps(
            {
                "format": "dbrp-calibration-points/1",
                "image_size": [64, 64],
                "points": [{"pixel": [1, 2]}],
            }
        )
    )
    with pytest.raises(CalibrationError, match=r"points\[0\]"):
        read_points(f)


def render_board(spec: BoardSpec, cam: PinholeCamera, ppm: float = 3000.0) -> np.ndarray:
    """The board as the camera sees it lying on a grey table: a homography warp at four
    times the resolution, averaged down (as a real sensor integrates light)."""
    img = board_image(spec, ppm)
    h, w = img.shape
    src = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], np.float32)
    table = spec.to_table(np.c_[(src + 0.5) / ppm, np.zeros(4)])
    ss = 4
    dst = ((cam.project(table) + 0.5) * ss - 0.5).astype(np.float32)
    H = cv2.getPerspectiveTransform(src, dst)
    big = (cam.size[0] * ss, cam.size[1] * ss)
    out = cv2.warpPerspective(img, H, big, flags=cv2.INTER_LINEAR, borderValue=150)
    out = cv2.resize(out, cam.size, interpolation=cv2.INTER_AREA)
    return cv2.cvtColor(out, cv2.COLOR_GRAY2BGR)


def test_charuco_board_recovers_an_oblique_camera() -> None:
    cam = _oblique()
    spec = BoardSpec.parse("squares=7x5,square=0.06,marker=0.045,dict=4X4_50,origin=0.28:0.65")
    image = render_board(spec, cam)
    cal = from_board(image, spec)
    assert cal.points >= 12
    assert cal.error_px < 0.5
    # corner detection on a rendered image is good to a few tenths of a pixel, which a
    # single view turns into a few per cent of focal length (checked against exact
    # points in the test above); what perception needs is the pixel-to-table map at
    # object heights, and that must be within a few millimetres
    _close(cal.camera, cam, 0.05, 0.05)
    grid = np.array(
        [[x, y, z] for x in (0.2, 0.5, 0.8) for y in (0.3, 0.6, 0.9) for z in (0.0, 0.06, 0.13)]
    )
    back = cal.camera.pixel_to_table(cam.project(grid), grid[:, 2])
    assert np.abs(back - grid[:, :2]).max() < 0.004


def test_charuco_board_from_above_with_known_intrinsics(tmp_path) -> None:
    cam = look_at((0.52, 0.47, 1.5), (0.5, 0.5, 0.0), (0.05, 1, 0), (640, 640), 42.0)
    spec = BoardSpec.parse("squares=6x4,square=0.07,marker=0.05,origin=0.3:0.65,yaw=4")
    cal = from_board(render_board(spec, cam), spec, K=cam.K)
    _close(cal.camera, cam, 0.015, 1e-6)
    grid = np.array([[x, y, 0.1] for x in (0.2, 0.5, 0.8) for y in (0.2, 0.5, 0.8)])
    back = cal.camera.pixel_to_table(cam.project(grid), grid[:, 2])
    assert np.abs(back - grid[:, :2]).max() < 0.003
    with pytest.raises(CalibrationError, match="ChArUco corners"):
        from_board(np.full((200, 200, 3), 128, np.uint8), spec)


def test_from_sim_checks_the_file(tmp_path) -> None:
    cam = _oblique()
    save_camera(cam, tmp_path / "c.json")
    assert from_sim(tmp_path / "c.json").camera.source == "stand-in"
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(CalibrationError, match="bad.json"):
        from_sim(tmp_path / "bad.json")


def test_board_spec_errors() -> None:
    with pytest.raises(CalibrationError, match="unknown key"):
        BoardSpec.parse("colour=red")
    with pytest.raises(CalibrationError, match="dictionary"):
        BoardSpec.parse("dict=NOPE")


def test_calibrate_command(tmp_path, capsys) -> None:
    from dbrp_console.cli import main
    from planning.camera import load_camera

    cam = _oblique()
    spec = "squares=7x5,square=0.06,marker=0.045,dict=4X4_50,origin=0.28:0.65"
    cv2.imwrite(str(tmp_path / "board.png"), render_board(BoardSpec.parse(spec), cam))
    out = tmp_path / "camera.json"
    assert (
        main(
            [
                "calibrate",
                "--board",
                str(tmp_path / "board.png"),
                "--board-spec",
                spec,
                "-o",
                str(out),
            ]
        )
        == 0
    )
    assert "reprojection error" in capsys.readouterr().out
    assert load_camera(out).source == "board"
    assert main(["calibrate", "--board", str(tmp_path / "board.png"), "-o", str(out)]) == 2
    assert "--board-spec" in capsys.readouterr().err


def _points_file(tmp_path, pixels, table, **extra) -> str:
    f = tmp_path / "pts.json"
    points = [{"pixel": list(p), "table": list(t)} for p, t in zip(pixels, table)]
    body = {"format": "dbrp-calibration-points/1", "image_size": [640, 480], "points": points}
    f.write_text(json.dumps(body | extra))
    return str(f)


def _six() -> tuple[np.ndarray, np.ndarray]:
    table = np.array([[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9], [0.5, 0.3], [0.3, 0.6]])
    return _oblique().project(np.c_[table, np.zeros(6)]), table


@pytest.mark.parametrize(
    ("case", "why"),
    [
        ("identical", "only 1 distinct pixels"),
        ("collinear", "all lie on one line"),
        ("mispaired", "do not fit one camera"),
        ("nan", r"points\[5\]: coordinates must be finite"),
        ("k", "field 'K' must be a 3x3 matrix"),
    ],
)
def test_degenerate_points_are_refused(tmp_path, capsys, case, why) -> None:
    from dbrp_console.cli import main

    px, table = _six()
    extra: dict = {}
    if case == "identical":
        px, table = np.tile(px[:1], (6, 1)), np.tile(table[:1], (6, 1))
    elif case == "collinear":
        table = np.c_[np.linspace(0, 1, 6), np.linspace(0, 1, 6)]
    elif case == "mispaired":
        px = px[[0, 1, 2, 3, 5, 4]]
    elif case == "k":
        extra = {"K": "x"}
    elif case == "nan":  # json.dumps writes NaN, as a hand-edited file might hold it
        table = table.copy()
        table[5, 0] = np.nan
    points = _points_file(tmp_path, px, table, **extra)
    out = tmp_path / "camera.json"
    assert main(["calibrate", "--points", points, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "pts.json" in err and "Traceback" not in err
    assert len(re.findall(why, err)) == 1 and not out.exists()


def test_an_implausible_focal_length_is_refused() -> None:
    from vision.calibrate import check_fit

    cam = _oblique()
    tiny = PinholeCamera(np.diag([3.2, 3.2, 1.0]), cam.R, cam.t, cam.size, cam.dist)
    with pytest.raises(CalibrationError, match=r"f = 3\.2 px is implausible"):
        check_fit(tiny, 0.5, 6, focal_fitted=True)
    check_fit(tiny, 0.5, 6, focal_fitted=False)  # the user's own K is taken as given


def test_calibrate_options_and_output(tmp_path, capsys) -> None:
    from dbrp_console.cli import main

    points = _points_file(tmp_path, *_six())
    (tmp_path / "file").write_text("x")
    spec = ["--board-spec", "squares=7x5,square=0.04,marker=0.03,dict=4X4_50"]
    for args, why in [
        (["--points", points, *spec, "-o", str(tmp_path / "c.json")], "--board-spec"),
        (["--points", points, "-o", str(tmp_path)], "is a folder"),
        (["--points", points, "-o", str(tmp_path / "file" / "c.json")], "is a file"),
    ]:
        assert main(["calibrate", *args]) == 2
        err = capsys.readouterr().err
        assert why in err and "Traceback" not in err
    assert main(["calibrate", "--points", points, "-o", str(tmp_path / "c.json")]) == 0
    assert "reprojection error 0.000 px" in capsys.readouterr().out


def test_the_error_limit_grows_with_the_image_and_names_distortion():
    """7.4 px RMS (a plain barrel lens on a 1920 px image, fitted without K) is accepted
    there; on a 640 px image it is refused, and the message names --intrinsics."""
    import numpy as np
    import pytest

    from planning.camera import PinholeCamera
    from vision.calibrate import CalibrationError, check_fit

    def cam(w: int, h: int) -> PinholeCamera:
        K = np.array([[w * 0.8, 0, w / 2], [0, w * 0.8, h / 2], [0, 0, 1.0]])
        return PinholeCamera(K, np.eye(3), np.array([0, 0, 1.0]), (w, h), np.zeros(5), "t")

    check_fit(cam(1920, 1080), 7.4, 20, True)
    with pytest.raises(CalibrationError, match=r"at most 5.0 for a 640x480 image.*--intrinsics"):
        check_fit(cam(640, 480), 7.4, 20, True)

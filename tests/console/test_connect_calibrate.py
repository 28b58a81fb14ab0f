"""The Connect screen lists the serial ports and cameras it finds and names a bad profile
field before connecting; with an OpenCV camera and no camera file the console goes to its
Calibrate step, which shows the image, calibrates from marked points (or a board), shows
the reprojection error and saves the camera file with the session. Pilot-driven, no
display; the port and camera listings are replaced by fixed ones (the machine's own vary)."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from dbrp_console.app import ConsoleApp, build_parser, make_session
from dbrp_console.calibration import CalibrationStep
from dbrp_console.devices import PortInfo
from dbrp_console.model import SessionError
from dbrp_console.session import ConnectConfig, Session
from drivers.sim import SimDriver
from planning.camera import load_camera, look_at, save_camera
from planning.scene_io import load_scene
from tests.console.conftest import DEMO
from tests.console.fakes import FakeDriver

ROOT = Path(__file__).resolve().parents[2]
PROFILE = ROOT / "scenes" / "robots" / "delta.toml"


def message(app) -> str:
    return str(app.screen.query_one("#message").render())


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> tuple[Path, Path]:
    """The demo's start rendered by the stand-in's camera, and that camera's file."""
    d = tmp_path_factory.mktemp("cal")
    drv = SimDriver(load_scene(DEMO))
    try:
        img, cam = drv.camera.grab(), drv.camera.pinhole()
    finally:
        drv.close()
    cv2.imwrite(str(d / "start.png"), img)
    return d / "start.png", save_camera(cam, d / "truth.camera.json")


def points_file(cam_path: Path, out: Path) -> Path:
    """Marked points: table positions at several heights and their true pixels."""
    cam = load_camera(cam_path)
    xyz = np.array(
        [[x, y, z] for x in (0.1, 0.5, 0.9) for y in (0.15, 0.85) for z in (0.0, 0.12)], float
    )
    px = cam.project(xyz)
    pts = [{"pixel": list(map(float, p)), "table": list(map(float, t))} for p, t in zip(px, xyz)]
    data = {"format": "dbrp-calibration-points/1", "image_size": list(cam.size), "points": pts}
    out.write_text(json.dumps(data))
    return out


def test_connect_lists_ports_and_cameras_and_names_a_bad_profile(tmp_path, monkeypatch):
    import dbrp_console.screens.connect as connect

    monkeypatch.setattr(connect, "serial_ports", lambda: [PortInfo("/dev/ttyTEST0", "delta")])
    monkeypatch.setattr(connect, "opencv_cameras", lambda: [0, 2])
    bad = tmp_path / "bad.toml"
    bad.write_text(PROFILE.read_text().replace("size = [1.0, 1.0]", "size = [1.0]"))
    session = Session.create(tmp_path / "s", ConnectConfig(driver="serial"))
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: FakeDriver())
    asyncio.run(_connect_flow(app, str(bad)))
    assert session.driver is None  # nothing connected with a bad profile
    session.close()


async def _connect_flow(app, bad: str) -> None:
    from textual.widgets import Input, Select, Static

    async with app.run_test(size=(80, 24)) as pilot:
        for _ in range(200):
            await pilot.pause(0.01)
            found = str(app.screen.query_one("#found", Static).render())
            if "ttyTEST0" in found:
                break
        assert "ports: /dev/ttyTEST0; cameras: 0, 2" in found
        app.screen.query_one("#found-ports", Select).value = "/dev/ttyTEST0"
        app.screen.query_one("#found-cameras", Select).value = "2"
        await pilot.pause()
        assert app.screen.query_one("#port", Input).value == "/dev/ttyTEST0"
        assert app.screen.query_one("#device", Input).value == "2"
        assert app.screen.query_one("#camera", Select).value == "opencv"
        app.screen.query_one("#profile", Input).value = bad
        app.screen.query_one("#camera", Select).value = "files"  # no camera to open here
        await pilot.press("c")
        for _ in range(200):
            await pilot.pause(0.01)
            if "table.size" in message(app):
                break
        assert f"robot profile: {bad}: table.size: expected a list of 2 numbers" in message(app)


def test_console_without_camera_file_calibrates_from_points(tmp_path, rendered):
    image, truth = rendered
    pts = points_file(truth, tmp_path / "points.json")
    args = build_parser().parse_args(
        ["--driver", "emulator", "--camera", str(image), "--session-dir", str(tmp_path / "c")]
    )
    session = make_session(args)
    assert session.config.task is None and session.config.camera == "opencv"
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: FakeDriver())
    asyncio.run(_calibrate_flow(app, str(image), str(pts)))
    cam = load_camera(tmp_path / "c" / "camera.json")
    assert session.config.camera_file == str(tmp_path / "c" / "camera.json")
    assert cam.source == "points" and cam.error_px is not None and cam.error_px < 0.05
    assert np.allclose(cam.centre, load_camera(truth).centre, atol=5e-3)
    saved = json.loads((tmp_path / "c" / "session.json").read_text())
    assert saved["config"]["camera_file"].endswith("camera.json")
    assert saved["cameras"]["calibration"] == "images/calibration.camera.json"
    session.close()


async def _calibrate_flow(app, image: str, pts: str) -> None:
    from textual.widgets import Input, Static

    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("c")  # connect (the test double); the image file is the "camera"
        for _ in range(300):
            await pilot.pause(0.01)
            if app.current_mode == "calibrate":
                break
        assert app.current_mode == "calibrate", message(app)
        app.screen.query_one("#calib-image", Input).value = image
        await pilot.press("o")
        assert "image loaded" in message(app)
        assert "▀" in str(app.screen.query_one("#calib-preview", Static).render())
        app.screen.query_one("#calib-input", Input).value = pts
        await pilot.press("c")
        for _ in range(300):
            await pilot.pause(0.01)
            if "reprojection error" in message(app):
                break
        result = str(app.screen.query_one("#calib-result", Static).render())
        assert "reprojection error 0.0" in result and "over 12 points" in result, message(app)
        assert "camera file saved" in result


def test_calibration_faults_are_named(tmp_path, rendered):
    image, truth = rendered
    session = Session.create(tmp_path / "f", ConnectConfig(driver="serial", camera="opencv"))
    step = CalibrationStep(session)
    assert step.needed
    with pytest.raises(SessionError, match="no image yet"):
        step.calibrate("points", points=str(tmp_path / "p.json"))
    step.load(str(image))
    with pytest.raises(SessionError, match=r"p\.json: no such points file"):
        step.calibrate("points", points=str(tmp_path / "p.json"))
    small = tmp_path / "small.json"
    data = json.loads(points_file(truth, tmp_path / "ok.json").read_text())
    data["image_size"] = [320, 320]
    small.write_text(json.dumps(data))
    with pytest.raises(SessionError, match=r"image_size \[320, 320\] but the image"):
        step.calibrate("points", points=str(small))
    with pytest.raises(SessionError, match="board: found 0 ChArUco corners"):
        step.calibrate("board", board_spec="squares=7x5,square=0.04,marker=0.03,dict=4X4_50")
    with pytest.raises(SessionError, match="unknown key 'sq'"):
        step.calibrate("board", board_spec="sq=7x5")
    with pytest.raises(SessionError, match="not a readable image"):
        step.load(str(tmp_path / "none.png"))
    session.close()


def test_calibration_step_from_a_board_image_saves_the_camera(tmp_path):
    from tests.vision.test_calibrate import render_board
    from vision.calibrate import BoardSpec

    truth = look_at((0.5, -0.35, 1.1), (0.5, 0.5, 0.0), (0, 1, 0), (640, 480), 50.0)
    text = "squares=7x5,square=0.06,marker=0.045,dict=4X4_50,origin=0.28:0.65"
    cv2.imwrite(str(tmp_path / "board.png"), render_board(BoardSpec.parse(text), truth))
    session = Session.create(tmp_path / "b", ConnectConfig(driver="serial", camera="opencv"))
    step = CalibrationStep(session)
    step.load(str(tmp_path / "board.png"))
    out = step.calibrate("board", board_spec=text)
    assert out.points >= 12 and out.error_px < 0.5
    assert np.abs(out.projected - out.marked).max() < 2.0  # the preview's marks agree
    assert session.config.camera_file == str(out.file) and not step.needed
    assert np.linalg.norm(load_camera(out.file).centre - truth.centre) < 0.05
    session.close()

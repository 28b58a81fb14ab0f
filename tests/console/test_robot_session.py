"""A session from nothing but the robot (docs/architecture.md, "A session from the robot
alone"): no task scene; the table comes from the robot profile, both arrangements from a
camera. Here the camera is a video file whose frames are the stand-in's renders of the
demo's goal and start (frame 1 the target, frame 2 the start), the robot the firmware
emulator on a pseudo-terminal: perceive, plan (expansion budget, seed), execute, review.
Bad inputs (profile field, port, camera, camera file) are named, never a traceback."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from dbrp_console.cli import main as dbrp
from dbrp_console.headless import RunOptions, run_headless
from dbrp_console.review import format_review, read_recording, session_recordings
from drivers.delta import EmulatedDeltaDriver
from tests.console.conftest import BUDGET, DEMO
from tools.table_video import render_video

ROOT = Path(__file__).resolve().parents[2]
PROFILE = ROOT / "scenes" / "robots" / "delta.toml"


@pytest.fixture(scope="module")
def table_video(tmp_path_factory) -> tuple[Path, Path]:
    """A two-frame lossless video of the demo (the goal, then the start, rendered by the
    stand-in's camera: ``tools.table_video``) and that camera's file."""
    return render_video(DEMO, tmp_path_factory.mktemp("video") / "table.avi")


def test_emulator_session_from_a_video_camera_and_the_profile(tmp_path, table_video):
    video, camera = table_video
    root = tmp_path / "robot"
    out = io.StringIO()
    opts = RunOptions(driver="emulator", scene=None, session_dir=str(root), budget=BUDGET)
    opts.camera, opts.camera_file = str(video), str(camera)
    driver = EmulatedDeltaDriver(time_scale=0.01, busy_interval=0.1)
    code = run_headless(opts, out, driver=driver)
    text = out.getvalue()
    print(text)
    assert code == 0, text
    assert f"capture: target (target arrangement) from frame 1 of {video}" in text
    assert f"capture: initial (start arrangement) from frame 2 of {video}" in text
    assert "perception: 6 objects" in text
    assert "goal: reached: believed arrangement matches the target" in text
    # the table, mode, home and pick-and-place cost are the profile's [table]
    scene = json.loads((root / "scene.scene.json").read_text())
    assert scene["name"] == "delta-1m table"
    assert scene["table"]["size"] == [1.0, 1.0]
    assert scene["robot"]["mode"] == "stationary" and scene["robot"]["pick_place_cost"] == 0.2
    assert scene["robot"]["home"] == [0.5, 0.5]
    session = json.loads((root / "session.json").read_text())
    assert session["config"]["task"] is None and session["config"]["camera"] == "opencv"
    # perceived where the demo put them (the stand-in rendered the demo): the goal check
    # of the believed arrangement is only as good as this
    demo = {o["id"]: o for o in json.loads(DEMO.read_text())["objects"]}
    placed = {o["id"]: o for o in scene["objects"]}
    assert set(placed) == set(demo)
    for oid, o in placed.items():
        for which in ("start", "goal"):
            assert o[which].get("on") == demo[oid][which].get("on"), (oid, which)
            if "at" in demo[oid][which]:
                got, want = o[which]["at"], demo[oid][which]["at"]
                assert max(abs(got[0] - want[0]), abs(got[1] - want[1])) <= 0.02, (oid, which)
    review = format_review(read_recording(session_recordings(root)))
    print(review[:1500])
    assert "image    /camera/target/image 640x640" in review
    assert "goal reached" in review and "5 of 5 step reports done" in review


def _bad(args: list[str], capsys) -> str:
    assert dbrp(["run", "--yes"] + args) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_bad_profile_port_camera_and_camera_file_are_named(tmp_path, table_video, capsys):
    video, camera = table_video
    run = ["--driver", "emulator", "--camera", str(video), "--camera-file", str(camera)]
    bad = tmp_path / "bad.toml"
    bad.write_text(PROFILE.read_text().replace('mode = "stationary"', 'mode = "flying"'))
    err = _bad(run + ["--profile", str(bad), "--session-dir", str(tmp_path / "a")], capsys)
    assert f"robot profile: {bad}: table.mode: expected one of" in err and "'flying'" in err
    err = _bad(
        ["--driver", "serial", "--camera", str(video), "--camera-file", str(camera)]
        + ["--session-dir", str(tmp_path / "b")],
        capsys,
    )
    assert "driver serial: give the port URL (--port" in err and "serial ports here:" in err
    err = _bad(
        ["--driver", "emulator", "--camera", str(tmp_path / "none.avi")]
        + ["--camera-file", str(camera), "--session-dir", str(tmp_path / "c")],
        capsys,
    )
    assert f"camera {tmp_path / 'none.avi'}: no such video file" in err
    broken = tmp_path / "cam.json"
    broken.write_text('{"format": "dbrp-camera/1", "image_size": [640]}')
    err = _bad(
        ["--driver", "emulator", "--camera", str(video), "--camera-file", str(broken)]
        + ["--session-dir", str(tmp_path / "d")],
        capsys,
    )
    assert f"camera file {broken}" in err
    err = _bad(["--driver", "emulator", "--camera", str(video)], capsys)
    assert "--camera needs --camera-file FILE" in err


@pytest.mark.slow  # about 5 s: the console's screens, perception and the emulator
def test_console_session_from_a_video_camera(tmp_path, table_video):
    """The same session through the TUI (``dbrp-console --driver emulator --camera VIDEO
    --camera-file CAM``): connect, g (target), g (start), confirm, plan, execute, finish."""
    import asyncio

    from dbrp_console.app import ConsoleApp, build_parser, make_session
    from dbrp_console.session import PlanSettings

    video, camera = table_video
    args = build_parser().parse_args(
        ["--driver", "emulator", "--camera", str(video), "--camera-file", str(camera)]
        + ["--session-dir", str(tmp_path / "tui")]
    )
    s = make_session(args)
    s.planner.settings = PlanSettings(budget=BUDGET)
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: EmulatedDeltaDriver(time_scale=0.01))
    asyncio.run(_console_flow(app))
    assert [st.status.value for st in s.segment.steps] == ["done"] * 5
    assert s.scene is not None and s.scene.name == "delta-1m table"
    assert s.goal_result == (True, "believed arrangement matches the target")
    s.close()


async def _console_flow(app) -> None:
    s = app.session

    def msg() -> str:
        return str(app.screen.query_one("#message").render())

    async def until(cond, what: str) -> None:
        for _ in range(2000):  # polls of 10 ms: the worker threads, never a plan's clock
            await pilot.pause(0.01)
            if cond():
                return
        raise AssertionError(f"{what}: mode {app.current_mode}, message {msg()!r}")

    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("c")
        await until(lambda: app.current_mode == "capture", "connect")
        await pilot.press("g")
        await until(lambda: "target image captured" in msg(), "grab the target")
        await pilot.press("g")
        await until(lambda: "perceived 6 objects" in msg(), "grab the start")
        await pilot.press("n")
        await until(lambda: app.current_mode == "correct", "go to correct")
        await pilot.press("c")
        await until(lambda: s.scene is not None, "confirm")
        app.goto("plan")
        await pilot.pause()
        await pilot.press("p")
        await until(lambda: "strap+ds" in s.plans, "plan")
        await pilot.pause(0.1)
        await pilot.press("x")
        await until(lambda: app.current_mode == "execute", "execute")
        await pilot.press("r")
        await until(lambda: s.current_step() is None and s.running is None, "run")
        app.goto("finish")
        await until(lambda: s.goal_result is not None, "finish")

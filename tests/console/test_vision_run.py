"""Perception through the console with the shipped weights (vision/weights/), on the
stand-in: ``dbrp run --perception vision`` reaches the true goal on the demo task and on a
seeded task with stacks, and its recording reads back stage by stage; the Capture screen
runs perception and the Correct screen shows what it found. Plans under an expansion
budget, never the clock."""

from __future__ import annotations

import asyncio
import json

from dbrp_console.app import ConsoleApp
from dbrp_console.cli import main as dbrp
from dbrp_console.review import format_review, read_recording, session_recordings
from dbrp_console.session import ConnectConfig, Session
from drivers.scenegen import buffer_task
from drivers.sim import SimDriver
from planning.scene_io import save_scene
from tests.console.conftest import BUDGET, DEMO


def _run(scene: str, root) -> int:
    return dbrp(
        ["run", "--driver", "sim", "--perception", "vision", "--scene", scene]
        + ["--budget", str(BUDGET), "--yes", "--session-dir", str(root)]
    )


def test_vision_run_on_the_demo_reaches_the_true_goal_and_reads_back(tmp_path, capsys):
    root = tmp_path / "demo"
    code = _run(str(DEMO), root)
    out = capsys.readouterr().out
    assert code == 0, out
    assert "perception: 6 objects in" in out
    assert "goal: reached" in out and "(checked against the true task)" in out
    session = json.loads((root / "session.json").read_text())
    assert session["config"]["perception"] == "vision"
    assert session["perception"]["mode"] == "vision" and session["perception"]["objects"] == 6
    assert session["cameras"] == {
        "target": "images/target.camera.json",
        "initial": "images/initial.camera.json",
    }
    for which in ("initial", "target"):
        cam = json.loads((root / "images" / f"{which}.camera.json").read_text())
        assert cam["format"] == "dbrp-camera/1" and cam["image_size"] == [640, 640]
    perceived = json.loads((root / "perception.json").read_text())
    assert len(perceived["objects"]) == 6 and "detect" in perceived["timings"]
    review = read_recording(session_recordings(root))
    for entity in (
        "/camera/initial/detections",
        "/camera/target/detections",
        "/camera/initial/camera_file",
        "/perception/matches",
        "/perception/seconds/detect",
        "/stacks/perceived-target",
    ):
        assert entity in review.entities, entity
    text = format_review(review)
    stages = text.split("stages:")[1].split("\n")[1:9]
    assert [line.split()[0] for line in stages] == [
        "capture",
        "perception",
        "correction",
        "plan",
        "steps",
        "looks",
        "settle",
        "goal",
    ]
    assert "detect" in stages[1] and " s" in stages[1]  # the stage times
    assert stages[6].split() == ["settle", "-"]  # no --settle: no pass
    assert "goal reached" in stages[7]


def test_vision_run_on_a_seeded_task_with_stacks(tmp_path, capsys):
    task = buffer_task(6)  # five objects, a stack at the start and two in the goal
    path = tmp_path / "task.scene.json"
    save_scene(task.scene, path)
    assert len(task.scene.objects) == 5
    assert any(o.start.on for o in task.scene.objects)
    assert sum(1 for o in task.scene.objects if o.goal.on) == 2
    code = _run(str(path), tmp_path / "stacks")
    out = capsys.readouterr().out
    assert code == 0, out
    assert "goal: reached" in out and "(checked against the true task)" in out


def test_capture_screen_runs_perception_and_correct_shows_it(tmp_path, budget_planner):
    asyncio.run(_capture_screen(tmp_path, budget_planner))


async def _capture_screen(tmp_path, budget_planner) -> None:
    session = Session.create(
        tmp_path / "s", ConnectConfig(driver="sim", task=str(DEMO)), planner_fn=budget_planner
    )
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: SimDriver(scene))
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("c")
        await app.workers.wait_for_complete()
        await pilot.pause()
        note = str(app.screen.query_one("#perception-note").render())
        assert "Objects by perception (shipped weights)" in note
        await pilot.press("g")
        await app.workers.wait_for_complete()
        await pilot.pause()
        msg = str(app.screen.query_one("#message").render())
        assert "captured both arrangements: perceived 6 objects" in msg, msg
        assert {o.source for o in session.draft.initial} == {"vision"}
        assert all(o.class_scores and o.detected for o in session.draft.initial)
        assert (tmp_path / "s" / "perception.json").is_file()
        await pilot.press("f4")
        await pilot.pause()
        table = app.screen.query_one("DataTable")
        assert table.row_count == 6
        confs = [float(str(table.get_row_at(k)[6])) for k in range(6)]
        flagged = [bool(str(table.get_row_at(k)[-1])) for k in range(6)]
        # flagged rows come first; the rest are sure
        assert flagged == sorted(flagged, reverse=True)
        assert all(c >= 0.8 for c, f in zip(confs, flagged) if not f)
    session.close()


def test_opencv_video_file_capture_perceives_both_frames(tmp_path, make_session):
    """An OpenCV source that is a video file: the first grab is the target, the next the
    initial arrangement (lossless frames of the stand-in camera, with its camera file)."""
    import cv2

    from planning.camera import save_camera
    from planning.scene_io import load_scene

    robot = SimDriver(load_scene(DEMO))
    frames = []
    for arrangement in ("goal", "start"):
        robot.layout(arrangement)
        frames.append(robot.camera.grab())
    save_camera(robot.camera.pinhole(), tmp_path / "camera.json")
    robot.close()
    video = tmp_path / "table.avi"
    out = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 1, (640, 640))
    for f in frames:
        out.write(f)
    out.release()
    s = make_session(camera="opencv", device=str(video), camera_file=str(tmp_path / "camera.json"))
    assert "arrange the initial arrangement" in s.capture_opencv("target")
    assert "perceived 6 objects" in s.capture_opencv("initial")
    assert sorted(o.cls for o in s.draft.initial) == sorted(o.cls for o in load_scene(DEMO).objects)
    assert set(s.images) == {"initial", "target"} and set(s.state.cameras) == set(s.images)


def test_an_over_exposed_image_is_named_in_the_capture_and_the_session(tmp_path, make_session):
    """Two image files of the demo, the initial one washed out (gain 3, as a strong light
    does): perception still runs, and the capture says which image is over-exposed and
    what to do, in its line, in the session record and as a warning event."""
    import cv2

    from planning.camera import save_camera
    from planning.scene_io import load_scene

    robot = SimDriver(load_scene(DEMO))
    paths = {}
    for arrangement, which in (("goal", "target"), ("start", "initial")):
        robot.layout(arrangement)
        img = robot.camera.grab()
        if which == "initial":
            img = cv2.convertScaleAbs(img, alpha=3.0, beta=40)
        paths[which] = tmp_path / f"{which}.png"
        cv2.imwrite(str(paths[which]), img)
    save_camera(robot.camera.pinhole(), tmp_path / "camera.json")
    robot.close()
    s = make_session(camera_file=str(tmp_path / "camera.json"))
    said = s.capture_files(str(paths["initial"]), str(paths["target"]))
    assert "initial image: over-exposed" in said and "lower the light" in said
    assert "target image" not in said
    assert [w.split(" (")[0] for w in s.state.perception["warnings"]] == [
        "initial image: over-exposed"
    ]

"""What perception hands the console, without running the networks: a
``vision.perceived.PerceivedScene`` written out by hand for the demo task (one object
with an unsure class, one with an unsure match, one with an unsure relation) becomes the
draft; the Correct screen lists those first and flags why; a correction keeps the
detector's values in the session record; bad weights and camera files are named."""

from __future__ import annotations

import asyncio
import io
import json

import cv2
import numpy as np
import pytest

from dbrp_console.app import ConsoleApp
from dbrp_console.capture import frame_of
from dbrp_console.cli import main as dbrp
from dbrp_console.headless import RunOptions, run_headless
from dbrp_console.perception import draft_from_perceived, perceived_from_record, perceived_record
from dbrp_console.review import read_recording, session_recordings
from dbrp_console.screens.correct import COLUMNS
from planning.camera import look_at, save_camera
from planning.scene import resolve_positions
from planning.scene_io import load_scene
from tests.console.conftest import BUDGET, DEMO
from tests.console.fakes import FakeDriver
from vision.perceived import ObjectView, PerceivedObject, PerceivedScene

UNSURE = {"mug-1": "class", "apple-1": "match", "spoon-1": "relation"}


def demo_perceived() -> PerceivedScene:
    """The demo's six objects as perception would report them, three of them unsure."""
    scene = load_scene(DEMO)
    start, goal = resolve_positions(scene, "start"), resolve_positions(scene, "goal")
    objs = []
    for o in scene.objects:
        why = UNSURE.get(o.id)
        scores = {o.cls: 0.55, "paper-cup": 0.4} if why == "class" else {o.cls: 0.97}
        views = []
        for cells, on in ((start, o.start.on), (goal, o.goal.on)):
            xy = scene.cell_to_m(cells[o.id])
            views.append(
                ObjectView(
                    (10.0, 10.0, 40.0, 40.0),
                    (10.0, 10.0, 40.0, 40.0),
                    (25.0, 25.0),
                    xy,
                    xy,
                    on,
                    0.96,
                    0.6 if why == "relation" else 0.99,
                    0.05,
                )
            )
        size = (o.size[0] * scene.resolution, o.size[1] * scene.resolution)
        match = 0.5 if why == "match" else 0.98
        objs.append(PerceivedObject(o.id, o.cls, scores, size, views[0], views[1], match))
    return PerceivedScene(objs, {"detect": 0.1, "total": 0.12}, [], (640, 640))


def test_perceived_draft_flags_the_unsure_first_and_keeps_what_was_detected(make_session):
    s = make_session()
    draft = draft_from_perceived(demo_perceived(), frame_of(load_scene(DEMO)))
    s.load_draft(draft, "perception (hand-written)")
    assert s.problems() == []
    rows = s.draft.flagged("initial")
    first = {o.id: flags for o, flags in rows[:3]}
    assert set(first) == set(UNSURE)
    assert first["mug-1"] == ["class 0.55 (or paper-cup 0.40)"]
    assert first["apple-1"] == ["match 0.50"]
    assert first["spoon-1"] == ["relation on the table 0.60"]
    assert all(not flags for _, flags in rows[3:])
    # the operator corrects the mug's class and moves the apple
    s.edit("set_field", "initial", "mug-1", "cls", "paper-cup")
    s.edit("set_field", "initial", "apple-1", "x", "0.41")
    mug = s.draft.find("initial", "mug-1")
    assert mug.cls == "paper-cup" and mug.detected["cls"] == "mug"
    assert mug.source == "vision, corrected"
    record = json.loads((s.store.root / "corrections.json").read_text())
    assert record[0]["detected"]["cls"] == "mug" and record[0]["after"]["cls"] == "paper-cup"
    assert record[1]["detected"]["x"] == 0.4 and record[1]["after"]["x"] == 0.41
    saved = json.loads((s.store.root / "draft.json").read_text())
    apple = next(o for o in saved["initial"] if o["id"] == "apple-1")
    assert apple["detected"]["x"] == 0.4 and apple["x"] == 0.41
    assert apple["match_confidence"] == 0.5


def test_correct_screen_shows_the_unsure_objects_first(make_session):
    asyncio.run(_correct_screen(make_session()))


async def _correct_screen(s) -> None:
    s.load_draft(draft_from_perceived(demo_perceived(), frame_of(load_scene(DEMO))), "test")
    app = ConsoleApp(s, driver_factory=lambda cfg, scene: FakeDriver(), start="correct")
    async with app.run_test(size=(120, 30)) as pilot:
        await pilot.pause()
        table = app.screen.query_one("DataTable")
        ids = [str(table.get_row_at(k)[0]).split()[1] for k in range(table.row_count)]
        assert set(ids[:3]) == set(UNSURE) and ids[0] == "apple-1"  # least sure first
        col = [key for _, key in COLUMNS].index("check")
        check = [str(table.get_row_at(k)[col]) for k in range(table.row_count)]
        assert check[0] == "! match 0.50"
        assert check[3:] == ["", "", ""]
        assert "3 to check first" in str(app.screen.query_one("#which").render())
        # the cursor's row is the flagged object shown there, not the draft's order
        await pilot.press("x")
        await pilot.pause()
        assert "apple-1" not in [o.id for o in s.draft.initial]


def _images(tmp_path):
    paths = []
    for which in ("initial", "target"):
        p = tmp_path / f"{which}.png"
        cv2.imwrite(str(p), np.full((64, 64, 3), 128, np.uint8))
        paths.append(str(p))
    return paths


def test_a_bad_camera_file_is_named_before_a_session_is_made(tmp_path, capsys):
    bad = tmp_path / "camera.json"
    bad.write_text('{"format": "dbrp-camera/1", "K": [[1, 0, 0], [0, 1, 0]]}')
    root = tmp_path / "s"
    code = run_headless(
        RunOptions(
            driver="serial",
            port="fake",
            scene=str(DEMO),
            session_dir=str(root),
            budget=BUDGET,
            images=_images(tmp_path),
            camera_file=str(bad),
        ),
        io.StringIO(),
        driver=FakeDriver(),
    )
    err = capsys.readouterr().err
    assert code == 2
    assert f"dbrp run: camera file {bad}: missing field 'image_size'" in err, err
    assert "Traceback" not in err
    # checked before anything is made: no session folder to clear away before a rerun
    assert not root.exists()


def test_an_image_file_is_checked_before_the_robot_moves(tmp_path, capsys):
    cam = tmp_path / "camera.json"
    save_camera(look_at((0.5, 0.5, 1.0), (0.5, 0.5, 0.0), (0, 1, 0), (64, 48), 60.0), cam)
    initial, target = _images(tmp_path)
    robot = FakeDriver()
    for images, want in (
        (
            [str(tmp_path / "none.png"), target],
            f"image file {tmp_path / 'none.png'}: not a readable image",
        ),
        ([initial, target], f"camera file {cam}: made for 64x48 images, but {initial} is"),
    ):
        opts = RunOptions(
            driver="serial",
            port="fake",
            scene=str(DEMO),
            budget=BUDGET,
            session_dir=str(tmp_path / "s"),
            images=images,
            camera_file=str(cam),
        )
        assert run_headless(opts, io.StringIO(), driver=robot) == 2
        err = capsys.readouterr().err
        assert want in err and "Traceback" not in err, err
        assert not (tmp_path / "s").exists()
    assert robot.connected is False


@pytest.mark.parametrize("fault", ["missing", "corrupt"])
def test_a_bad_weights_file_is_named_before_a_session_is_made(tmp_path, capsys, fault):
    weights = tmp_path / "mine.pt"
    if fault == "corrupt":
        weights.write_bytes(b"not torch at all")
        side = {
            "format": "dbrp-vision-weights/1",
            "sha256": "0" * 64,
            **{k: [] for k in ("classes", "groups", "class_groups")},
            "input_size": 320,
            "detector": {"width": 32},
            "relation": {"width": 32},
        }
        weights.with_suffix(".json").write_text(json.dumps(side))
    root = tmp_path / "s"
    args = ["run", "--driver", "sim", "--scene", str(DEMO), "--yes", "--budget", str(BUDGET)]
    assert dbrp(args + ["--weights", str(weights), "--session-dir", str(root)]) == 2
    err = capsys.readouterr().err
    want = {
        "missing": f"dbrp run: weights file {weights}: no such weights file",
        "corrupt": f"dbrp run: weights file {weights}: checksum mismatch",
    }[fault]
    assert want in err and "Traceback" not in err, err
    assert not root.exists()
    # the rerun with a good file in the same folder is not refused
    assert dbrp(args + ["--session-dir", str(root)]) == 0


class _FixedPerceiver:
    """Stands in for the networks: hands the capture one prepared reading."""

    def __init__(self, reading: PerceivedScene) -> None:
        self.reading = reading
        self.p = type("P", (), {"path": "fixed.pt", "sidecar": {"sha256": "ab" * 32}})()

    def perceive(self, *images_and_cameras) -> PerceivedScene:
        return self.reading


def test_a_first_draft_with_a_reading_a_cell_into_its_neighbour_is_mended(tmp_path, make_session):
    """Perception put the apple 1 cm into the bowl beside it in the initial image; the
    capture moves them apart as the closed loop would, says so in its line and as a
    warning event, and the draft the operator sees is valid."""
    from dataclasses import replace

    from drivers.sim import SimDriver
    from planning.camera import save_camera

    reading = demo_perceived()
    objs = {o.id: o for o in reading.objects}
    bowl, apple = objs["bowl-1"], objs["apple-1"]
    x = bowl.initial.scene_xy[0] + (bowl.size[0] + apple.size[0]) / 2 - 0.01
    at = (round(x, 4), bowl.initial.scene_xy[1])
    objs["apple-1"] = replace(apple, initial=replace(apple.initial, scene_xy=at, xy=at))
    reading = replace(reading, objects=[objs[o.id] for o in reading.objects])
    robot = SimDriver(load_scene(DEMO))
    save_camera(robot.camera.pinhole(), tmp_path / "camera.json")
    robot.close()
    paths = []
    for which in ("initial", "target"):
        paths.append(str(tmp_path / f"{which}.png"))
        cv2.imwrite(paths[-1], np.full((640, 640, 3), 128, np.uint8))
    s = make_session(camera_file=str(tmp_path / "camera.json"))
    s.capture._perceiver, s.capture._loaded = _FixedPerceiver(reading), ""
    said = s.capture_files(*paths)
    notes = [
        e.text
        for e in read_recording(session_recordings(tmp_path / "session")).events
        if "mended" in e.text
    ]
    assert f"{len(notes)} overlap(s) mended, see the log" in said
    assert s.problems() == []
    assert any("draft mended: bowl-1 and apple-1 overlapped by" in n for n in notes)


def test_a_perceived_record_reads_back_as_the_pair_reading():
    """perception.json holds the whole pair reading: a resumed session rebuilds it (the
    settle pass aligns with its target views); a record short of a field gives None."""
    ps = demo_perceived()
    record = json.loads(json.dumps(perceived_record(ps, "test weights")))
    assert perceived_from_record(record) == ps
    del record["objects"][2]["target"]["top_z"]  # an older or damaged file
    assert perceived_from_record(record) is None
    assert perceived_from_record({"format": "dbrp-perception/1", "mode": "oracle"}) is None

"""Images in the terminal: the marks (boxes, letters, confidences) on the captured images,
their half-block drawing, and the screens that show them (Capture, Correct, Execute),
driven with Textual's pilot and compared as snapshots. Half-blocks are forced, so the
output is the same on any terminal; the images are small painted ones (tests/console/
imaging.py) through a real camera model; plans use an expansion budget and a seed."""

from __future__ import annotations

import asyncio
import sys

import numpy as np
import pytest

from dbrp_console.app import ConsoleApp
from dbrp_console.imagemarks import (
    Mark,
    View,
    capture_views,
    draw_view,
    latest_step_image,
    pair_keys,
    project_marks,
)
from dbrp_console.mapview import MapItem
from dbrp_console.session import ConnectConfig, Session
from dbrp_console.widgets.imagepair import (
    ImagePanel,
    halfcell_strips,
    place_labels,
    renderer,
    set_renderer,
)
from tests.console.conftest import DEMO, SETTINGS
from tests.console.fakes import FakeDriver
from tests.console.imaging import camera, capture_painted, paint

SIZE = (80, 24)


@pytest.fixture(autouse=True)
def halfcells():
    set_renderer("halfcell")
    yield
    set_renderer(None)


@pytest.fixture
def session(tmp_path, monkeypatch, budget_planner):
    """The demo's objects as perception would hand them over (one class score low), with
    painted initial and target images, in a folder named ``snap`` (stable text)."""
    monkeypatch.chdir(tmp_path)
    s = Session.create(
        "snap",
        ConnectConfig(driver="sim", task="scenes/demo.scene.json"),
        planner_fn=budget_planner,
        planning=SETTINGS,
    )
    s.attach_driver(FakeDriver())
    s.load_scene_file(DEMO)
    capture_painted(s, perceived=True, low="apple-1")
    yield s
    s.close()


def views_of(s: Session) -> dict[str, View]:
    vs = capture_views(s.store.root, s.images, s.state.cameras, s.state.perception, s.draft)
    return {v.name: v for v in vs}


# ------------------------------------------------------------------ marks, no Textual


def test_detector_boxes_until_the_operator_moves_an_object(session):
    views = views_of(session)
    assert set(views) == {"initial", "target"}
    assert views["initial"].caption == "INITIAL · vision"
    marks = {m.id: m for m in views["initial"].marks}
    assert set(marks) == {o.id for o in session.draft.initial}
    assert all(m.measured for m in marks.values())
    apple = marks["apple-1"]
    assert apple.confidence == pytest.approx(0.55) and apple.label() == "D apple 0.55"
    # moved by the operator: its box is the corrected footprint seen through the camera
    session.edit("set_field", "initial", "apple-1", "x", "0.7")
    moved = {m.id: m for m in views_of(session)["initial"].marks}["apple-1"]
    assert not moved.measured
    cam = camera()
    u, v = cam.project(np.array([[0.7, 0.45, 0.0]]))[0]
    assert moved.box[0] <= u <= moved.box[2] and moved.box[1] <= v <= moved.box[3]
    assert not moved.box[0] <= cam.project(np.array([[0.4, 0.45, 0.0]]))[0][0] <= moved.box[2]
    assert "some boxes projected" in views_of(session)["initial"].caption


def test_a_match_has_one_letter_and_a_stack_names_its_base(session):
    d = session.draft
    d.pairs = {**d.pairs, "bowl-1": "mug-1", "mug-1": "bowl-1"}  # swapped by the operator
    del d.pairs["fork-1"]
    ki, kt = pair_keys(d)
    assert kt["mug-1"] == ki["bowl-1"] and kt["bowl-1"] == ki["mug-1"]
    assert kt["spoon-1"] == ki["spoon-1"]
    assert kt["fork-1"] not in ki.values()  # unpaired: a letter of its own
    session.edit("set_on", "target", "spoon-1", "bowl-1")
    spoon = {m.id: m for m in views_of(session)["target"].marks}["spoon-1"]
    assert spoon.on_key == kt["bowl-1"] and spoon.label().startswith(f"{kt['spoon-1']}/")


def test_projection_stacks_boxes_upwards(session):
    cam = camera()
    items = [
        MapItem("box-1", "box", 0.5, 0.5, 0.23, 0.23),
        MapItem("apple-1", "apple", 0.5, 0.5, 0.07, 0.07, "box-1"),
    ]
    marks = {m.id: m for m in project_marks(items, cam, {"box-1": "A", "apple-1": "B"})}
    assert marks["apple-1"].on_key == "A"
    alone = project_marks([MapItem("apple-1", "apple", 0.5, 0.5, 0.07, 0.07)], cam, {})[0]

    def width(m: Mark) -> float:
        return m.box[2] - m.box[0]

    # on the box the apple is nearer the camera (higher up): it looks bigger
    assert width(marks["apple-1"]) > width(alone) * 1.05


def test_hit_and_order():
    img = np.zeros((100, 100, 3), np.uint8)
    big = Mark("big", "A", "box", (0, 0, 90, 90), (0, 0, 255))
    small = Mark("small", "B", "apple", (50, 10, 60, 20), (0, 255, 0))
    view = View("initial", img, (big, small), "INITIAL")
    assert view.hit(55, 15) == "small" and view.hit(5, 80) == "big" and view.hit(95, 95) is None
    assert view.order() == ["big", "small"]
    assert big.label(3) == "A" and small.label(7) == "B apple"


def test_highlight_draws_a_white_frame_at_the_display_size(session):
    view = views_of(session)["initial"]
    plain = draw_view(view, (80, 60))
    hi = draw_view(view, (80, 60), highlight={"box-1"})
    assert plain.shape == hi.shape == (60, 80, 3)
    white = np.all(hi == 255, axis=2) & ~np.all(plain == 255, axis=2)
    assert white.sum() > 20


def test_halfcells_fit_the_room_and_labels_never_overlap(session):
    view = views_of(session)["initial"]
    strips, (w, h) = halfcell_strips(view, 40, 12, frozenset({"fork-1"}))
    assert len(strips) == h <= 12 and w <= 40
    assert all(s.cell_length == w for s in strips)
    text = "\n".join("".join(seg.text for seg in s) for s in strips)
    assert "▀" in text and "D" in text
    spots = place_labels(view, (w, h * 2), frozenset({"fork-1"}))
    cells = [(r, c + k) for r, c, t, _ in spots for k in range(len(t))]
    assert len(cells) == len(set(cells))
    assert len(spots) == len(view.marks)
    again, _ = halfcell_strips(view, 40, 12, frozenset({"fork-1"}))
    assert [s.text for s in again] == [s.text for s in strips]  # deterministic


def test_latest_step_image_is_the_last_look_taken():
    names = {"initial": "a", "after-step-2": "b", "after-step-10": "c", "after-step-x": "d"}
    assert latest_step_image(None, names) == "after-step-10"
    assert latest_step_image(None, {"initial": "a"}) is None
    # a look on request (w) after step 10 is the latest
    assert latest_step_image(None, {**names, "look-1": "e"}) == "look-1"
    # and a settle pass's look after both
    assert latest_step_image(None, {**names, "look-1": "e", "settle-1": "f"}) == "settle-1"


def test_halfcell_is_what_tests_get():
    assert renderer() == "halfcell"
    with pytest.raises(ValueError, match="image renderer 'sixels'"):
        set_renderer("sixels")


# ------------------------------------------------------------------ screens, pilot


def panel_click_offset(app, name: str, oid: str) -> tuple[int, int]:
    """The cell (relative to the panel) over the middle of ``oid``'s box on image ``name``."""
    panel = app.screen.query_one(f"#image-{name}", ImagePanel)
    m = next(m for m in panel.view.marks if m.id == oid)
    cols, rows = panel.image_cells()
    ih, iw = panel.view.image.shape[:2]
    u, v = (m.box[0] + m.box[2]) / 2, (m.box[1] + m.box[3]) / 2
    return int(u / iw * cols), int(v / ih * rows) + 1  # + 1: the caption line


def highlight(app, name: str) -> frozenset[str]:
    return app.screen.query_one(f"#image-{name}", ImagePanel).highlight


def test_correct_links_rows_images_and_map(session):
    asyncio.run(_correct_links(session))


async def _correct_links(session):
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: FakeDriver())
    app._start = "correct"
    async with app.run_test(size=(100, 40)) as pilot:
        await pilot.pause()
        screen = app.screen
        assert screen.has_class("has-images")
        first = screen.order[0]
        assert first == "apple-1"  # flagged first
        assert highlight(app, "initial") == {"apple-1"} == highlight(app, "target")
        await pilot.press("down")
        await pilot.pause()
        sel = screen.order[1]
        assert highlight(app, "initial") == {sel} == highlight(app, "target")
        # a click on the box on the initial image selects that row
        x, y = panel_click_offset(app, "initial", "box-1")
        await pilot.click("#image-initial", offset=(x, y))
        await pilot.pause()
        assert screen.selected()[0] == "box-1" and highlight(app, "initial") == {"box-1"}
        # ] steps to the next object on the image, left to right
        view = screen.query_one("#image-initial", ImagePanel).view
        after = view.order()[(view.order().index("box-1") + 1) % len(view.marks)]
        await pilot.press("right_square_bracket")
        await pilot.pause()
        assert screen.selected()[0] == after
        # a click on the target image shows the target arrangement with that row
        x, y = panel_click_offset(app, "target", "mug-1")
        await pilot.click("#image-target", offset=(x, y))
        await pilot.pause()
        assert screen.which == "target" and screen.selected()[0] == "mug-1"
        assert highlight(app, "target") == {"mug-1"} == highlight(app, "initial")
        assert "reverse" in str(screen.query_one("#map").render().spans)


def test_capture_shows_both_images_and_names_a_clicked_object(session):
    asyncio.run(_capture_click(session))


async def _capture_click(session):
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: FakeDriver())
    app._start = "capture"
    async with app.run_test(size=(100, 40)) as pilot:
        await pilot.pause()
        assert app.screen.has_class("has-images") and not app.screen.has_class("form-shown")
        x, y = panel_click_offset(app, "target", "bowl-1")
        await pilot.click("#image-target", offset=(x, y))
        await pilot.pause()
        assert "target bowl-1: bowl at (0.85, 0.85)" in str(
            app.screen.query_one("#message").render()
        )
        await pilot.press("f")
        await pilot.pause()
        assert app.screen.has_class("form-shown")


# ------------------------------------------------------------------ snapshots


def make_app(session, stage: str) -> ConsoleApp:
    app = ConsoleApp(session, driver_factory=lambda cfg, scene: FakeDriver())
    app._start = stage
    return app


def test_snapshot_capture_with_images(snap_compare, session):
    assert snap_compare(make_app(session, "capture"), terminal_size=SIZE)


def test_snapshot_correct_with_images(snap_compare, session):
    assert snap_compare(make_app(session, "correct"), terminal_size=SIZE, press=["down"])


def test_snapshot_correct_with_images_large(snap_compare, session):
    """At 120x40 the labels of every object read; the target's spoon, put in the bowl by
    the operator, is drawn where the draft says (projected), with a line to its base."""
    session.edit("set_on", "target", "spoon-1", "bowl-1")
    assert snap_compare(make_app(session, "correct"), terminal_size=(120, 40), press=["t"])


def one_step_and_a_look(s: Session, name: str = "after-step-1") -> None:
    """Plan (budget, seed), run the first step, store a painted look at the belief."""
    from dbrp_console.draft import Draft

    s.confirm_scene()
    s.plan("strap+ds", 5.0, seed=0)
    for p in s.plans.values():
        p.seconds = 0.5  # planner time varies run to run; the snapshot must not
    s.choose_plan("strap+ds")
    s.execute_next()
    seen = Draft.from_scene(s.believed_scene()).initial
    cam = camera()
    s.editor.capture_image(name, paint(cam, seen), (), cam)


def test_snapshot_execute_with_camera_image(snap_compare, session):
    one_step_and_a_look(session)
    assert snap_compare(make_app(session, "execute"), terminal_size=SIZE)


@pytest.mark.parametrize(("name", "marked"), [("after-step-1", True), ("after-step-3", False)])
def test_execute_boxes_the_belief_only_on_the_latest_look(session, name, marked):
    one_step_and_a_look(session, name)
    asyncio.run(_execute_camera(session, name, marked))


async def _execute_camera(session, name, marked):
    app = make_app(session, "execute")
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert app.screen.has_class("has-camera")
        panel = app.screen.query_one("#exec-camera", ImagePanel)
        assert panel.view.name == name
        assert bool(panel.view.marks) is marked
        assert ("belief" in panel.view.caption) is marked
        if marked:  # the moved apple's box is where step 1 put it
            apple = next(m for m in panel.view.marks if m.id == "apple-1")
            u, v = camera().project(np.array([[0.25, 0.5, 0.0]]))[0]
            assert apple.box[0] <= u <= apple.box[2] and apple.box[1] <= v <= apple.box[3]


@pytest.mark.skipif(
    bool(sys.__stdout__ and sys.__stdout__.isatty()),
    reason="importing textual-image queries a real terminal (and would change later tests)",
)
@pytest.mark.filterwarnings("ignore:Image.Image.getdata:DeprecationWarning")
def test_graphics_path_sizes_the_image_and_maps_clicks(session, monkeypatch):
    """Where the terminal speaks a graphics protocol the panel hands textual-image a
    picture drawn (labels in pixels) at the cells' pixel size; clicks still find objects.
    Here textual-image renders it with its own fallback (no terminal in a test)."""
    import dbrp_console.widgets.imagepair as ip

    monkeypatch.setattr(ip, "renderer", lambda: "tgp")
    asyncio.run(_graphics(session))


async def _graphics(session):
    from textual_image._terminal import get_cell_size

    app = make_app(session, "capture")
    async with app.run_test(size=(100, 40)) as pilot:
        await pilot.pause()
        panel = app.screen.query_one("#image-initial", ImagePanel)
        assert panel.mode == "tgp"
        body = panel.query_one(".body")
        cw, ch = get_cell_size()
        cols, rows = panel.image_cells()
        assert body.image is not None and 0 < cols <= panel.size.width
        assert abs(body.image.width - cols * cw) <= cw and abs(body.image.height - rows * ch) <= ch
        x, y = panel_click_offset(app, "initial", "box-1")
        await pilot.click("#image-initial", offset=(x, y))
        await pilot.pause()
        assert "initial box-1: box" in str(app.screen.query_one("#message").render())


def test_a_bad_renderer_name_is_refused_before_a_session_is_made(tmp_path, monkeypatch, capsys):
    from dbrp_console.app import main

    set_renderer(None)
    monkeypatch.setenv("DBRP_IMAGES", "sixels")
    assert main(["--session-dir", str(tmp_path / "s")]) == 2
    assert "DBRP_IMAGES='sixels': expected one of auto, halfcell" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()

"""2. Capture: images of the target and the initial arrangement with their cameras, and
the objects in them, by perception (the default) or the explicitly named ORACLE (the
stand-in's ground truth). The screen only gathers the choices and shows the outcome:
the work is the session's (:mod:`dbrp_console.capture`). Once images are in, the two
images are shown side by side with each object's box, letter, class and confidence
(:mod:`dbrp_console.widgets.imagepair`); f shows the input fields again."""

from __future__ import annotations

from textual import work
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.widgets import Button, Input, Select, Static

from dbrp_console.camera import CameraError
from dbrp_console.imagemarks import capture_views
from dbrp_console.perception import PerceptionError
from dbrp_console.screens.base import FAILED, StageScreen
from dbrp_console.screens.messages import WorkerDone
from dbrp_console.session import SessionError
from dbrp_console.widgets.imagepair import ImagePair, ImagePanel

PERCEPTION_LABELS = [
    ("vision (the detector)", "vision"),
    ("ORACLE: stand-in truth", "oracle"),
]
EXPECTED = (SessionError, CameraError, PerceptionError)


class CaptureScreen(StageScreen):
    stage = "capture"
    BINDINGS = [
        ("g", "grab", "grab"),
        ("l", "load_scene", "load scene"),
        ("i", "load_images", "load images"),
        ("n", "next", "next"),
        ("f", "form", "inputs"),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.form_shown: bool | None = None  # None: shown until images are in

    def body(self) -> ComposeResult:
        cfg = self.app.session.config
        yield Static("", id="perception-note")
        with Horizontal(classes="buttons"):
            yield Button("Grab (g)", id="grab", variant="primary")
            yield Button("Load scene (l)", id="load_scene")
            yield Button("Load images (i)", id="load_images")
        with Horizontal(classes="capture-row form"):
            yield Select(
                PERCEPTION_LABELS, value=cfg.perception, allow_blank=False, id="perception"
            )
            yield Input(
                cfg.weights or "", placeholder="weights file (empty: shipped)", id="weights"
            )
        yield Input(cfg.task or "", placeholder="scene file", id="scene-path", classes="form")
        with Horizontal(classes="capture-row form"):
            yield Input(
                " ".join(cfg.images), id="image-paths", placeholder="initial.png target.png"
            )
            yield Input(cfg.camera_file or "", id="camera-file", placeholder="camera.json")
        yield Static("", id="capture-state")
        yield ImagePair(id="capture-images")

    def refresh_view(self) -> None:
        s = self.session
        cfg = s.config
        note = self.query_one("#perception-note", Static)
        if cfg.perception == "oracle":
            note.update(
                "ORACLE: the objects will be the stand-in's own ground truth, not perceived "
                "(for comparison only)."
            )
        else:
            how = {
                "stand-in": "g lays out the target, then the start, on the stand-in and grabs both",
                "opencv": "arrange the target, g; arrange the start, g (OpenCV camera)",
                "files": "i reads the two image files with their camera file",
            }.get(cfg.camera, "")
            note.update(f"Objects by perception ({cfg.weights or 'shipped weights'}); {how}.")
        note.set_class(cfg.perception == "oracle", "oracle")
        lines = [f"images: {', '.join(f'{k} -> {v}' for k, v in s.images.items()) or 'none yet'}"]
        if s.draft is not None:
            src = {o.source for o in s.draft.initial} | {o.source for o in s.draft.target}
            lines.append(
                f"objects: {len(s.draft.initial)} initial, {len(s.draft.target)} target "
                f"(from {', '.join(sorted(src))})"
            )
            rec = s.state.perception or {}
            if rec.get("mode") == "vision":
                flagged = sum(1 for _, f in s.draft.flagged("initial") if f)
                lines.append(
                    f"perception: {rec.get('timings', {}).get('total', 0.0):.2f} s; "
                    f"{flagged} object(s) to check first (F4)"
                )
        else:
            lines.append("objects: none yet")
        self.query_one("#capture-state", Static).update("\n".join(lines))
        views = capture_views(s.store.root, s.images, s.state.cameras, s.state.perception, s.draft)
        self.query_one(ImagePair).show(views, {})
        self.set_class(bool(views), "has-images")
        self.set_class(self.form_shown if self.form_shown is not None else not views, "form-shown")

    def action_form(self) -> None:
        """Show or hide the input fields (hidden once images are in, to make room)."""
        self.form_shown = not self.has_class("form-shown")
        self.set_class(self.form_shown, "form-shown")

    def on_image_panel_picked(self, event: ImagePanel.Picked) -> None:
        d = self.session.draft
        if d is None:
            return
        o = next((x for x in d.arrangement(event.view) if x.id == event.oid), None)
        if o is not None:
            conf = "" if o.confidence is None else f", confidence {o.confidence:.2f}"
            on = f", on {o.on}" if o.on else ""
            self.say(f"{event.view} {o.id}: {o.cls} at ({o.x:.2f}, {o.y:.2f}){on}{conf}")

    def _read_choices(self) -> None:
        cfg = self.session.config
        cfg.perception = str(self.query_one("#perception", Select).value)
        cfg.weights = self.query_one("#weights", Input).value.strip() or None
        cfg.camera_file = self.query_one("#camera-file", Input).value.strip() or None

    def on_select_changed(self, event: Select.Changed) -> None:
        if event.select.id == "perception" and event.value != self.session.config.perception:
            self._read_choices()
            self.session.decide(f"perception: {self.session.config.perception}")
            self.refresh_view()

    async def on_button_pressed(self, event: Button.Pressed) -> None:
        await self.run_action(event.button.id)

    def action_next(self) -> None:
        self.app.goto("correct")

    def action_grab(self) -> None:
        if self.session.driver is None and self.session.config.camera == "stand-in":
            self.say("connect first (F2)", True)
            return
        self._read_choices()
        cfg = self.session.config
        if cfg.camera == "files":
            self.action_load_images()
            return
        if cfg.camera == "opencv":
            which = "initial" if "target" in self.session.capture.waiting else "target"
            self.say(f"grabbing the {which} image…")
            self.opencv_worker(which)
            return
        self.say("laying out, grabbing and perceiving…")
        self.grab_worker()

    @work(thread=True, exclusive=True, group="robot")
    def grab_worker(self) -> None:
        said = self.guarded("grab from the stand-in", self.app.capture_standin, expected=EXPECTED)
        if said is FAILED:
            return
        self.post_message(WorkerDone(self._captured, f"captured both arrangements: {said}"))

    @work(thread=True, exclusive=True, group="robot")
    def opencv_worker(self, which: str) -> None:
        said = self.guarded(
            "grab from the OpenCV camera",
            lambda: self.session.capture_opencv(which),
            expected=EXPECTED,
        )
        if said is FAILED:
            return
        self.post_message(WorkerDone(self._captured, said))

    def _captured(self, text: str) -> None:
        self.sync()
        self.say(text + "; F4 or n to correct")

    def action_load_scene(self) -> None:
        path = self.query_one("#scene-path", Input).value.strip()
        if not path:
            self.say("type the scene file's path first", True)
            return
        try:
            self.session.load_scene_file(path)
        except SessionError as exc:
            self.say(str(exc), True)
            return
        self._captured(f"objects loaded from {path}")

    def action_load_images(self) -> None:
        self._read_choices()
        paths = self.query_one("#image-paths", Input).value.split()
        if len(paths) != 2:
            self.say("give two image files: initial and target", True)
            return
        self.say("perceiving the two images…")
        self.files_worker(paths[0], paths[1])

    @work(thread=True, exclusive=True, group="robot")
    def files_worker(self, initial: str, target: str) -> None:
        said = self.guarded(
            "perceive image files",
            lambda: self.session.capture_files(initial, target),
            expected=EXPECTED,
        )
        if said is FAILED:
            return
        self.post_message(WorkerDone(self._captured, f"images stored: {said}"))

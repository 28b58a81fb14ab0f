"""2. Capture: images of the initial and target arrangement, and the objects in them."""

from __future__ import annotations

from textual import work
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.widgets import Button, Input, Static

from dbrp_console.camera import CameraError, ImageFilesCamera
from dbrp_console.screens.base import FAILED, StageScreen
from dbrp_console.screens.messages import WorkerDone
from dbrp_console.session import SessionError


class CaptureScreen(StageScreen):
    stage = "capture"
    BINDINGS = [
        ("g", "grab", "grab stand-in"),
        ("l", "load_scene", "load scene"),
        ("i", "load_images", "load images"),
        ("n", "next", "next"),
    ]

    def body(self) -> ComposeResult:
        yield Static(
            "No detector is installed yet: objects come from the stand-in's own ground "
            "truth or from a scene file; image files are stored and recorded.",
            classes="note",
        )
        with Horizontal(classes="buttons"):
            yield Button("Grab stand-in (g)", id="grab", variant="primary")
            yield Button("Load scene (l)", id="load_scene")
            yield Button("Load images (i)", id="load_images")
        yield Input(self.app.session.config.task or "", placeholder="scene file", id="scene-path")
        yield Input(
            " ".join(self.app.session.config.images),
            id="image-paths",
            placeholder="initial.png target.png",
        )
        yield Static("", id="capture-state")

    def refresh_view(self) -> None:
        s = self.session
        lines = [f"images: {', '.join(f'{k} -> {v}' for k, v in s.images.items()) or 'none yet'}"]
        if s.draft is not None:
            src = {o.source for o in s.draft.initial} | {o.source for o in s.draft.target}
            lines.append(
                f"objects: {len(s.draft.initial)} initial, {len(s.draft.target)} target "
                f"(from {', '.join(sorted(src))})"
            )
        else:
            lines.append("objects: none yet")
        self.query_one("#capture-state", Static).update("\n".join(lines))

    async def on_button_pressed(self, event: Button.Pressed) -> None:
        await self.run_action(event.button.id)

    def action_next(self) -> None:
        self.app.goto("correct")

    def action_grab(self) -> None:
        if self.session.driver is None:
            self.say("connect first (F2)", True)
            return
        self.say("laying out and grabbing…")
        self.grab_worker()

    @work(thread=True, exclusive=True, group="robot")
    def grab_worker(self) -> None:
        if (
            self.guarded(
                "grab from the stand-in",
                self.app.capture_standin,
                expected=(SessionError, CameraError),
            )
            is FAILED
        ):
            return
        self.post_message(
            WorkerDone(self._captured, "captured both arrangements from the stand-in")
        )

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
        paths = self.query_one("#image-paths", Input).value.split()
        if len(paths) != 2:
            self.say("give two image files: initial and target", True)
            return
        try:
            cam = ImageFilesCamera(paths)
            for which in ("initial", "target"):
                self.session.capture_image(which, cam.grab())
        except CameraError as exc:
            self.say(str(exc), True)
            return
        self.session.config.images = paths
        self._captured("images stored; load the objects from a scene file (l)")

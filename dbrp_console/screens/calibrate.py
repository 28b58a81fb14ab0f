"""Calibrate: the camera file of a session whose camera has none (the console goes here
after Connect when an OpenCV camera has no camera file; F8 any time). Grab an image from
the camera (a video file: its next frame) or load an image file, calibrate from marked
points (a ``dbrp-calibration-points/1`` file) or the ChArUco board in the image, see the
reprojection error with the points drawn on the image (red: marked, green: where the
camera puts them), and the camera file is saved with the session. The work is
:class:`dbrp_console.calibration.CalibrationStep`'s."""

from __future__ import annotations

from textual import work
from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.widgets import Button, Input, Select, Static

from dbrp_console.calibration import CalibrationOutcome, CalibrationStep
from dbrp_console.preview import MARKED, PROJECTED, image_text
from dbrp_console.screens.base import FAILED, StageScreen
from dbrp_console.screens.messages import WorkerDone

METHOD_LABELS = [("marked points (file)", "points"), ("ChArUco board", "board")]


class CalibrateScreen(StageScreen):
    stage = "calibrate"
    BINDINGS = [
        ("g", "grab", "grab"),
        ("o", "open_image", "image file"),
        ("c", "calibrate", "calibrate"),
        ("n", "next", "next"),
    ]

    def body(self) -> ComposeResult:
        yield Static("", id="calib-note")
        with Horizontal(classes="buttons"):
            yield Button("Grab (g)", id="grab", variant="primary")
            yield Button("Image file (o)", id="open_image")
            yield Button("Calibrate (c)", id="calibrate")
            yield Button("Capture (n)", id="next")
        with Horizontal(classes="capture-row"):
            yield Select(METHOD_LABELS, value="points", allow_blank=False, id="calib-method")
            yield Input("", placeholder="image file", id="calib-image")
        with Horizontal(classes="capture-row"):
            yield Input("", placeholder="points file, or the board spec", id="calib-input")
            yield Input("", placeholder="intrinsics camera file (optional)", id="calib-K")
        with Horizontal(id="calib-view"):
            yield Static("", id="calib-preview")
            yield Static("", id="calib-result")

    @property
    def step(self) -> CalibrationStep:
        return self.app.calibration

    def refresh_view(self) -> None:
        cfg = self.session.config
        if cfg.camera_file:
            note = f"camera file: {cfg.camera_file} (calibrate again to replace it)"
        else:
            note = "no camera file yet: grab an image (g) or open one (o), then calibrate (c)"
        self.query_one("#calib-note", Static).update(note)
        self._show(None)

    def _show(self, outcome: CalibrationOutcome | None) -> None:
        img = self.step.image
        preview = self.query_one("#calib-preview", Static)
        if img is None:
            preview.update("(no image yet)")
            return
        h, w = img.shape[:2]
        rows = max(4, self.app.size.height - 15)
        width = max(16, min(48, int(rows * 2 * w / h)))
        marks = []
        if outcome is not None:
            marks = [(outcome.marked, MARKED), (outcome.projected, PROJECTED)]
        preview.update(image_text(img, width, marks))
        if outcome is not None:
            self.query_one("#calib-result", Static).update("\n".join(outcome.lines()))

    async def on_button_pressed(self, event: Button.Pressed) -> None:
        await self.run_action(event.button.id)

    def action_next(self) -> None:
        self.app.goto("capture")

    def action_grab(self) -> None:
        self.say("grabbing an image…")
        self.grab_worker()

    @work(thread=True, exclusive=True, group="robot")
    def grab_worker(self) -> None:
        said = self.guarded("grab for calibration", self.step.grab)
        if said is not FAILED:
            self.post_message(WorkerDone(self._shown, said))

    def action_open_image(self) -> None:
        path = self.query_one("#calib-image", Input).value.strip()
        said = self.guarded("open an image", lambda: self.step.load(path))
        if said is not FAILED:
            self._shown(said)

    def _shown(self, text: str) -> None:
        self._show(None)
        self.say(text + "; now calibrate (c)")

    def action_calibrate(self) -> None:
        method = str(self.query_one("#calib-method", Select).value)
        given = self.query_one("#calib-input", Input).value.strip() or None
        intr = self.query_one("#calib-K", Input).value.strip() or None
        self.say("calibrating…")
        self.calibrate_worker(method, given, intr)

    @work(thread=True, exclusive=True, group="robot")
    def calibrate_worker(self, method: str, given: str | None, intr: str | None) -> None:
        kw = {"points": given} if method == "points" else {"board_spec": given}
        outcome = self.guarded(
            "calibrate", lambda: self.step.calibrate(method, intrinsics=intr, **kw)
        )
        if outcome is not FAILED:
            self.post_message(WorkerDone(self._calibrated, outcome))

    def _calibrated(self, outcome: CalibrationOutcome) -> None:
        self.sync()
        self._show(outcome)
        self.say(
            f"reprojection error {outcome.error_px:.3f} px; camera file saved with the "
            "session; n for Capture",
            bool(outcome.warning),
        )

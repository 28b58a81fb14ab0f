"""1. Connect: driver, robot profile, camera source; robot state; connect and home."""

from __future__ import annotations

from textual import work
from textual.app import ComposeResult
from textual.containers import Grid, Horizontal
from textual.widgets import Button, Input, Label, Select, Static

from dbrp_console.camera import CAMERA_KINDS
from dbrp_console.robot import driver_labels
from dbrp_console.screens.base import FAILED, StageScreen
from dbrp_console.screens.messages import WorkerDone

CAMERA_LABELS = {"stand-in": "stand-in camera", "files": "image files", "opencv": "OpenCV device"}


class ConnectScreen(StageScreen):
    stage = "connect"
    BINDINGS = [("c", "connect", "connect+home")]

    def body(self) -> ComposeResult:
        cfg = self.app.session.config
        self.labels = driver_labels()
        with Grid(id="connect-form"):
            yield Label("driver")
            yield Select(
                [(v, k) for k, v in self.labels.items()],
                value=cfg.driver,
                allow_blank=False,
                id="driver",
            )
            yield Label("port URL")
            yield Input(cfg.port or "", placeholder="/dev/ttyUSB0 or socket://host:port", id="port")
            yield Label("profile")
            yield Input(cfg.profile or "", placeholder="scenes/robots/delta.toml", id="profile")
            yield Label("camera")
            yield Select(
                [(CAMERA_LABELS[k], k) for k in CAMERA_KINDS],
                value=cfg.camera,
                allow_blank=False,
                id="camera",
            )
            yield Label("task scene")
            yield Input(cfg.task or "", placeholder="scene the stand-in lays out", id="task")
        with Horizontal(classes="buttons"):
            yield Button("Connect and home (c)", id="connect", variant="primary")
        yield Static("", id="robot-state")

    def refresh_view(self) -> None:
        s = self.session
        drv = s.driver
        pos = s.robot_position  # as last reported; the UI thread never queries the robot
        where = f"  at ({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f})" if pos else ""
        self.query_one("#robot-state", Static).update(
            f"robot: {drv.name if drv else '-'}  state: {s.robot_state}{where}\n"
            f"session folder: {s.store.root}"
        )

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "connect":
            self.action_connect()

    def on_input_submitted(self) -> None:
        self.action_connect()

    def action_connect(self) -> None:
        cfg = self.session.config
        cfg.driver = str(self.query_one("#driver", Select).value)
        cfg.camera = str(self.query_one("#camera", Select).value)
        cfg.port = self.query_one("#port", Input).value.strip() or None
        cfg.profile = self.query_one("#profile", Input).value.strip() or None
        cfg.task = self.query_one("#task", Input).value.strip() or None
        if self.session.driver is not None:
            self.say("already connected")
            return
        self.say(f"connecting to the {self.labels.get(cfg.driver, cfg.driver)}…")
        self.connect_worker()

    @work(thread=True, exclusive=True, group="robot")
    def connect_worker(self) -> None:
        if (
            self.guarded("connect", self.app.connect_robot, hint="; fix it and connect again (c)")
            is FAILED
        ):
            self.changed()
            return
        self.post_message(WorkerDone(self._connected))

    def _connected(self) -> None:
        self.sync()
        self.say("connected and homed; F3 or n for Capture")
        self.app.goto(self.app.resume_stage())

"""1. Connect: driver, robot profile, camera source; robot state; connect and home.

The serial ports pyserial lists and the cameras OpenCV can open are found in a worker
(``r`` looks again) and offered in two lists that fill the port and device fields; the
profile, port, camera and camera file are checked before connecting
(:func:`dbrp_console.devices.preflight`), a fault named with its field."""

from __future__ import annotations

from textual import work
from textual.app import ComposeResult
from textual.containers import Grid, Horizontal
from textual.widgets import Button, Input, Label, Select, Static

from dbrp_console.camera import CAMERA_KINDS
from dbrp_console.devices import PortInfo, opencv_cameras, serial_ports
from dbrp_console.robot import driver_labels
from dbrp_console.screens.base import FAILED, StageScreen
from dbrp_console.screens.messages import WorkerDone

CAMERA_LABELS = {"stand-in": "stand-in camera", "files": "image files", "opencv": "OpenCV device"}


class ConnectScreen(StageScreen):
    stage = "connect"
    BINDINGS = [("c", "connect", "connect+home"), ("r", "scan", "find ports/cameras")]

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
            yield Label("profile")
            yield Input(cfg.profile or "", placeholder="empty: delta.toml", id="profile")
            yield Label("port URL")
            yield Input(cfg.port or "", placeholder="/dev/ttyUSB0 or socket://", id="port")
            yield Label("found")
            yield Select([], prompt="serial ports found", id="found-ports")
            yield Label("camera")
            yield Select(
                [(CAMERA_LABELS[k], k) for k in CAMERA_KINDS],
                value=cfg.camera,
                allow_blank=False,
                id="camera",
            )
            yield Label("device")
            yield Input(cfg.device or "", placeholder="index, URL or video", id="device")
            yield Label("found")
            yield Select([], prompt="cameras found", id="found-cameras")
            yield Label("cam file")
            yield Input(
                cfg.camera_file or "", placeholder="F8 Calibrate makes one", id="camera-file"
            )
            yield Label("task scene")
            yield Input(
                cfg.task or "",
                placeholder="scene the stand-in lays out (a robot needs none: the profile's table)",
                id="task",
            )
        with Horizontal(classes="buttons"):
            yield Button("Connect and home (c)", id="connect", variant="primary")
            yield Static("r: find serial ports and cameras", id="found")
        yield Static("", id="robot-state")

    def on_mount(self) -> None:
        super().on_mount()
        if self.session.config.driver != "sim":  # the stand-in needs no port or camera
            self.action_scan()

    def action_scan(self) -> None:
        self.query_one("#found", Static).update("looking for serial ports and cameras…")
        self.scan_worker()

    @work(thread=True, exclusive=True, group="scan")
    def scan_worker(self) -> None:
        """pyserial's port listing and the OpenCV indices that give a frame (a worker:
        opening cameras takes a moment)."""
        try:
            ports, cams = serial_ports(), opencv_cameras()
        except Exception as exc:  # noqa: BLE001 - a listing fault is shown, never fatal
            self.post_message(WorkerDone(self._found_failed, f"{type(exc).__name__}: {exc}"))
            return
        self.post_message(WorkerDone(self._found, ports, cams))

    found_ports: list[PortInfo] | None = None  # None: not looked yet
    found_cameras: list[int] | None = None

    def _found(self, ports: list[PortInfo], cams: list[int]) -> None:
        self.found_ports, self.found_cameras = ports, cams
        self.query_one("#found-ports", Select).set_options(
            [
                (f"{p.device} ({p.description})" if p.description else p.device, p.device)
                for p in ports
            ]
        )
        self.query_one("#found-cameras", Select).set_options(
            [(f"camera {i}", str(i)) for i in cams]
        )
        self.query_one("#found", Static).update(
            f"ports: {', '.join(p.device for p in ports) or 'none'}; "
            f"cameras: {', '.join(map(str, cams)) or 'none'} (r: again)"
        )

    def _found_failed(self, why: str) -> None:
        self.query_one("#found", Static).update(f"could not list ports and cameras: {why}")

    def on_select_changed(self, event: Select.Changed) -> None:
        if event.value is Select.BLANK:
            return
        if event.select.id == "driver" and event.value != "sim" and self.found_ports is None:
            self.action_scan()
        elif event.select.id == "found-ports":
            self.query_one("#port", Input).value = str(event.value)
        elif event.select.id == "found-cameras":
            self.query_one("#device", Input).value = str(event.value)
            self.query_one("#camera", Select).value = "opencv"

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
        cfg.device = self.query_one("#device", Input).value.strip() or None
        cfg.port = self.query_one("#port", Input).value.strip() or None
        cfg.profile = self.query_one("#profile", Input).value.strip() or None
        cfg.task = self.query_one("#task", Input).value.strip() or None
        cfg.camera_file = self.query_one("#camera-file", Input).value.strip() or None
        if self.session.driver is not None:
            self.say("already connected")
            return
        self.say(f"connecting to the {self.labels.get(cfg.driver, cfg.driver)}…")
        self.connect_worker()

    @work(thread=True, exclusive=True, group="robot")
    def connect_worker(self) -> None:
        checked = self.guarded(
            "connect", self.app.connect_robot, hint="; fix it and connect again (c)"
        )
        if checked is FAILED:
            self.changed()
            return
        self.post_message(WorkerDone(self._connected, checked or []))

    def _connected(self, checked: list[str]) -> None:
        self.sync()
        for line in checked:
            self.app.notify(line, timeout=6)
        self.say("connected and homed; F3 or n for Capture")
        self.app.goto(self.app.resume_stage())

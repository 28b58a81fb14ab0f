"""``dbrp-console``: the Textual operator console over one :class:`Session`.

With no arguments it opens a new session on the PyBullet stand-in with the
bundled demo task; ``--resume DIR`` continues a session from its folder.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from functools import partial

from textual.app import App
from textual.binding import Binding
from textual.command import DiscoveryHit, Hit, Hits, Provider
from textual.theme import Theme

from dbrp_console.calibration import CalibrationStep
from dbrp_console.capture import quiet_opencv
from dbrp_console.commands.live import add_viewer_options, viewer_options
from dbrp_console.devices import preflight
from dbrp_console.robot import capture_standin, open_robot
from dbrp_console.screens.base import StageScreen
from dbrp_console.screens.calibrate import CalibrateScreen
from dbrp_console.screens.capture import CaptureScreen
from dbrp_console.screens.connect import ConnectScreen
from dbrp_console.screens.correct import CorrectScreen
from dbrp_console.screens.dialogs import Confirm
from dbrp_console.screens.execute import ExecuteScreen
from dbrp_console.screens.finish import FinishScreen
from dbrp_console.screens.help import HelpScreen
from dbrp_console.screens.messages import SessionChanged
from dbrp_console.screens.plan import PlanScreen
from dbrp_console.session import ConnectConfig, Session, SessionError
from dbrp_console.store import SessionFileError, default_session_dir
from dbrp_console.widgets.imagepair import prepare_terminal
from drivers.base import Driver
from drivers.registry import driver_names
from planning.resources import bundled_file
from planning.scene import Scene, SceneError
from planning.scene_io import load_scene

# Plain, high-contrast colours that survive a basic 256-colour terminal over SSH.
CONSOLE_THEME = Theme(
    name="dbrp",
    primary="#3b82f6",
    secondary="#14b8a6",
    accent="#f59e0b",
    warning="#f59e0b",
    error="#ef4444",
    success="#22c55e",
    foreground="#e5e5e5",
    background="#101010",
    surface="#1c1c1c",
    panel="#262626",
    dark=True,
)

PALETTE = [  # (title, help, screen mode or None, action on that screen)
    ("Go to Connect", "driver, profile, camera; connect and home", "connect", None),
    ("Go to Capture", "grab images, load the scene", "capture", None),
    ("Go to Correct", "edit objects, pairs and stacks", "correct", None),
    ("Go to Plan", "choose a planner and plan", "plan", None),
    ("Go to Execute", "step, run, pause, abort", "execute", None),
    ("Go to Finish", "summary and goal check", "finish", None),
    ("Go to Calibrate", "the camera file: image, points or board, error", "calibrate", None),
    ("Connect and home the robot", "", "connect", "connect"),
    ("Grab both arrangements from the stand-in", "", "capture", "grab"),
    ("Confirm the corrected scene", "", "correct", "confirm"),
    ("Plan now", "with the planner and time limit chosen", "plan", "plan"),
    ("Execute the shown plan", "", "plan", "execute"),
    ("Step: execute one action", "", "execute", "step"),
    ("Run all remaining steps", "", "execute", "run"),
    ("ABORT: stop the robot now", "", "execute", "abort"),
    ("Retry the failed step", "", "execute", "retry"),
    ("Release: open the gripper where the arm stands", "", "execute", "release"),
    ("Skip the current step", "", "execute", "skip"),
    ("Replan from the believed arrangement", "", "execute", "replan"),
    ("Help", "every key", None, "help"),
]


class ConsoleCommands(Provider):
    """Command-palette entries for the main actions of every screen."""

    def _run(self, mode: str | None, action: str | None) -> None:
        app: ConsoleApp = self.app  # type: ignore[assignment]
        if mode is None:
            app.action_help()
            return
        app.goto(mode)
        if action:
            app.call_later(app.screen.run_action, action)

    async def discover(self) -> Hits:
        for title, help_, mode, action in PALETTE:
            yield DiscoveryHit(title, partial(self._run, mode, action), help=help_ or None)

    async def search(self, query: str) -> Hits:
        matcher = self.matcher(query)
        for title, help_, mode, action in PALETTE:
            score = matcher.match(title)
            if score > 0:
                yield Hit(
                    score,
                    matcher.highlight(title),
                    partial(self._run, mode, action),
                    help=help_ or None,
                )


class ConsoleApp(App):
    """The six-screen workflow over one session."""

    CSS_PATH = "console.tcss"
    TITLE = "DBRP console"
    COMMANDS = App.COMMANDS | {ConsoleCommands}
    MODES = {
        "connect": ConnectScreen,
        "capture": CaptureScreen,
        "correct": CorrectScreen,
        "plan": PlanScreen,
        "execute": ExecuteScreen,
        "finish": FinishScreen,
        "calibrate": CalibrateScreen,
    }
    BINDINGS = [
        Binding("f1", "help", "help"),
        Binding("f2", "goto('connect')", "connect", show=False),
        Binding("f3", "goto('capture')", "capture", show=False),
        Binding("f4", "goto('correct')", "correct", show=False),
        Binding("f5", "goto('plan')", "plan", show=False),
        Binding("f6", "goto('execute')", "execute", show=False),
        Binding("f7", "goto('finish')", "finish", show=False),
        Binding("f8", "goto('calibrate')", "calibrate", show=False),
        Binding("ctrl+q", "quit_console", "quit", priority=True),
    ]

    def __init__(
        self,
        session: Session,
        driver_factory: Callable[[ConnectConfig, Scene | None], Driver] = open_robot,
        start: str | None = None,
    ) -> None:
        super().__init__()
        self.session = session
        self.driver_factory = driver_factory
        self.robot_busy = False
        self.plan_choice: tuple[str, float] | None = None  # set by the Plan screen
        self._start = start
        self.calibration = CalibrationStep(session)  # the Calibrate step's image and result
        session.listeners.append(self._on_session)

    def on_mount(self) -> None:
        self.register_theme(CONSOLE_THEME)
        self.theme = "dbrp"
        self.sub_title = str(self.session.store.root)
        self.switch_mode(
            self._start or ("connect" if self.session.driver is None else self.resume_stage())
        )

    # ------------------------------------------------------------------ navigation

    def goto(self, mode: str) -> None:
        if self.current_mode != mode:
            self.switch_mode(mode)

    def action_goto(self, mode: str) -> None:
        self.goto(mode)

    def resume_stage(self) -> str:
        """Where to go once connected: the stage the session had reached (first the
        Calibrate step when an OpenCV camera has no camera file yet)."""
        st = self.session.stage
        cfg = self.session.config
        if st in ("connect", "capture") and cfg.camera == "opencv" and not cfg.camera_file:
            return "calibrate"
        return "capture" if st == "connect" else st

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())

    def action_quit_console(self) -> None:
        """Quit; while the robot moves, first pause the run (it stops after the current
        step, not while the operator reads the question) and ask: yes aborts and quits,
        no takes the pause back. Either answer is a decision in the session."""
        s = self.session
        if s.running is None and not self.robot_busy:
            self.exit()
            return
        paused_already = s.pause_pending  # the operator's own pause is theirs to take back
        if not paused_already:
            s.pause("the operator asked to quit")

        def answer(yes: bool | None) -> None:
            if yes:
                s.decide("quit: abort the robot and close the console")
                s.abort()
                self.exit()
                return
            if paused_already:
                s.decide("not quitting: the run stays paused, as the operator paused it")
                return
            if s.unpause("the operator chose not to quit") and isinstance(
                self.screen, ExecuteScreen
            ):
                self.screen.action_run()  # the run stopped at a step's end: go on

        self.push_screen(
            Confirm("The robot is moving (paused after this step). Abort it and quit?"), answer
        )

    # ------------------------------------------------------------------ session glue

    def _on_session(self, kind: str, data: dict) -> None:
        """From any thread: a step or draft change becomes a message (never a blocking call)."""
        if kind in ("step", "draft") and self.is_running:
            self.post_message(SessionChanged(kind, data))

    def on_session_changed(self, message: SessionChanged) -> None:
        """Redraw the shown stage screen (one still mounting draws itself when mounted)."""
        screen = self.screen
        if isinstance(screen, StageScreen) and screen.is_mounted:
            screen.refresh_view()

    def task_scene(self) -> Scene:
        """The scene file the Connect screen names, read afresh."""
        task = self.session.config.task
        if not task:
            raise SessionError("the stand-in needs a task scene (Connect screen, task scene)")
        try:
            return load_scene(task)
        except SceneError as exc:
            raise SessionError(f"task scene: {exc}") from None

    def connect_robot(self) -> list[str]:
        """Check the connection's inputs (profile, port, camera, camera file: a fault is
        named), build the driver for the session's config and connect + home it (worker
        thread); returns what was checked. On a resumed stand-in session the stand-in
        lays out the believed arrangement."""
        s = self.session
        checked = preflight(s.config)
        scene = s.current_start_scene() if s.scene is not None else None
        if scene is None and s.config.task:
            scene = self.task_scene()
        s.attach_driver(self.driver_factory(s.config, scene))
        return checked

    def capture_standin(self) -> str:
        return capture_standin(self.session, self.task_scene())

    def planner_settings(self) -> tuple[str, float]:
        """The planner and time limit the Plan screen last used, else the session's."""
        if self.plan_choice is not None:
            return self.plan_choice
        cfg = self.session.planner.settings
        return cfg.planner, cfg.time_limit

    def on_unmount(self) -> None:
        self.session.close()


# ====================================================================== entry point


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="dbrp-console",
        description="Operator console for tabletop "
        "rearrangement with dynamic buffers (opens on the PyBullet stand-in "
        "with the bundled demo task).",
    )
    p.add_argument("--resume", metavar="DIR", help="continue the session in DIR")
    p.add_argument(
        "--session-dir", metavar="DIR", help="folder for a new session (default sessions/DATE-TIME)"
    )
    p.add_argument("--driver", choices=driver_names(), default="sim")
    p.add_argument("--port", metavar="URL")
    p.add_argument("--profile", metavar="FILE")
    p.add_argument(
        "--scene",
        metavar="FILE",
        help="task scene (the stand-in's default: the bundled demo scene; a robot needs "
        "none: its table comes from the profile, the objects from the camera)",
    )
    p.add_argument(
        "--camera",
        metavar="DEVICE",
        help="OpenCV camera: device index, stream URL or video file (each capture takes its "
        "current frame; a video file its next one)",
    )
    add_viewer_options(p)
    p.add_argument(
        "--perception",
        choices=("vision", "oracle"),
        default="vision",
        help="objects by the detector (default) or the stand-in's ground truth (ORACLE)",
    )
    p.add_argument("--weights", metavar="FILE", help="perception weights (default: shipped)")
    p.add_argument("--camera-file", metavar="FILE", help="camera file of the images or device")
    return p


def make_session(args) -> Session:
    viewer = viewer_options(args)
    if args.resume:
        return Session.resume(args.resume, **viewer)
    scene = args.scene
    if scene is None and args.driver == "sim":
        scene = str(bundled_file("demo.scene.json"))
    config = ConnectConfig.for_driver(args.driver, scene, args.port, args.profile)
    config.perception, config.weights = args.perception, args.weights
    config.camera_file = args.camera_file
    if args.camera:
        config.camera, config.device = "opencv", args.camera
    root = args.session_dir or default_session_dir()
    return Session.create(root, config, **viewer)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        prepare_terminal()  # ask what the terminal can draw before the app takes it over
    except ValueError as exc:  # a bad $DBRP_IMAGES
        print(f"dbrp-console: {exc}", file=sys.stderr)
        return 2
    quiet_opencv()  # OpenCV's own warnings would print over the TUI
    try:
        session = make_session(args)
    except (SessionFileError, SceneError, SessionError, OSError) as exc:
        print(f"dbrp-console: {exc}", file=sys.stderr)
        return 2
    ConsoleApp(session).run()
    return 0


if __name__ == "__main__":
    sys.exit(main())

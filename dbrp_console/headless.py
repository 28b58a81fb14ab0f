"""The whole session end to end without the TUI (``dbrp run``): connect, capture and
perceive, confirm, plan, execute every step (looking after each with
``--verify-steps``), settle to the target image (``--settle``), finish. Prints one line
per stage."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from dbrp_console.devices import preflight
from dbrp_console.model import ConnectConfig
from dbrp_console.perception import (
    PerceptionError,
    load_perceiver,
    read_camera_file,
    size_fault,
    weights_label,
)
from dbrp_console.robot import open_robot
from dbrp_console.session import PlanSettings, Session, SessionError
from dbrp_console.settle import PASS_FAULTS, SCENE_FILE_REFUSAL, config_refusal, fault_line
from dbrp_console.store import SessionFileError, default_session_dir
from drivers.base import Driver, StepStatus
from planning.camera import PinholeCamera
from planning.scene import Scene, SceneError
from planning.scene_io import load_scene

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_NO_PLAN = 0, 1, 2, 3


@dataclass
class RunOptions:
    driver: str
    scene: str | None
    port: str | None = None
    profile: str | None = None
    planner: str = "strap+ds"
    time_limit: float = 5.0
    seed: int = 0
    session_dir: str | None = None
    connect: str | None = None
    budget: int | None = None  # A* expansions / MCTS iterations: a repeatable plan
    perception: str = "vision"  # vision | oracle (the stand-in's ground truth, named so)
    weights: str | None = None
    images: list[str] | None = None  # INITIAL TARGET image files (with camera_file)
    camera_file: str | None = None
    verify_steps: bool = False
    auto_replan: int = 0  # replans from the seen table allowed without asking
    viewer_port: int | None = None  # spawn (or use) the local Rerun viewer on this port
    camera: str | None = None  # OpenCV device index, stream URL or video file
    interchangeable: bool = False  # look-alike duplicates may fill each other's goals
    settle: bool = False  # after the plan, align with the target image and set down again

    def plan_settings(self) -> PlanSettings:
        return PlanSettings(self.planner, self.time_limit, self.seed, self.budget)

    def connect_config(self) -> ConnectConfig:
        cfg = ConnectConfig.for_driver(self.driver, self.scene, self.port, self.profile)
        cfg.perception, cfg.weights, cfg.verify_steps = (
            self.perception,
            self.weights,
            self.verify_steps,
        )
        if self.images:
            cfg.camera, cfg.images, cfg.camera_file = "files", list(self.images), self.camera_file
        elif self.camera:
            cfg.camera, cfg.device, cfg.camera_file = "opencv", self.camera, self.camera_file
        return cfg


def _err(text: str) -> None:
    print(f"dbrp run: {text}", file=sys.stderr)


def run_headless(opts: RunOptions, out: TextIO | None = None, driver: Driver | None = None) -> int:
    """Exit 0 only when every step was acknowledged (and on the stand-in the goal check
    against the true task passed); 2 for bad input. A bad scene, profile, port, camera or
    camera file, image file or weights file is named before the session folder is made,
    so none is left behind; a fault found later keeps the folder and its recording.
    ``driver`` overrides the one the options name (tests pass a test double)."""
    out = out or sys.stdout
    scene = None
    if opts.scene:
        try:
            scene = load_scene(opts.scene)
        except SceneError as exc:
            _err(str(exc))
            return EXIT_BAD_INPUT
    elif opts.driver == "sim":
        _err("--scene: the stand-in lays out a task scene file: give --scene FILE")
        return EXIT_BAD_INPUT
    elif not (opts.images or opts.camera):
        _err(
            "--scene: give the task scene file (or --images INITIAL TARGET / --camera DEVICE, "
            "with --camera-file FILE)"
        )
        return EXIT_BAD_INPUT
    fault, checked = _precheck(opts)
    if fault:  # before the session folder exists: a bad input leaves nothing to clear away
        _err(fault)
        return EXIT_BAD_INPUT
    try:
        session = Session.create(
            opts.session_dir or default_session_dir(),
            opts.connect_config(),
            connect_viewer=opts.connect,
            viewer_port=opts.viewer_port,
            planning=opts.plan_settings(),
        )
    except (SessionError, SessionFileError) as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    except OSError as exc:
        _err(f"session folder {opts.session_dir or 'sessions/'}: {exc}")
        return EXIT_BAD_INPUT
    print(f"session: {session.store.root}", file=out)
    try:
        return _run(session, opts, scene, out, driver, checked)
    except PerceptionError as exc:
        session.recorder.event("error", f"perception: {exc}", level="ERROR")
        _err(str(exc))
        return EXIT_BAD_INPUT
    except SessionError as exc:
        _err(str(exc))
        return EXIT_FAILED
    finally:
        session.close()


def _precheck(opts: RunOptions) -> tuple[str | None, list[str]]:
    """What is wrong with the run's own inputs (profile, port, camera and camera file, the
    image files and their size, the weights), or None, and the connection's checks said
    (``devices.preflight``, which may open a camera: done once); nothing is created or
    moved."""
    try:
        checked = preflight(opts.connect_config())
    except SessionError as exc:
        return str(exc), []
    perceives = opts.driver == "sim" or bool(opts.images) or bool(opts.camera)
    if opts.settle:  # before anything moves: a run that cannot settle is refused whole
        why = config_refusal(opts.connect_config()) if perceives else SCENE_FILE_REFUSAL
        if why is not None:
            return f"--settle: {why}", checked
    try:
        if opts.images and opts.camera_file:
            cam = read_camera_file(opts.camera_file)
            for path in opts.images:
                if (fault := image_fault(path, cam, opts.camera_file)) is not None:
                    return fault, checked
        if perceives and opts.perception == "vision":
            load_perceiver(opts.weights)
    except PerceptionError as exc:
        return str(exc), checked
    return None, checked


def image_fault(path: str, camera: PinholeCamera, camera_file: str) -> str | None:
    """Why image file ``path`` cannot be perceived with ``camera`` (from
    ``camera_file``), or None."""
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_COLOR) if Path(path).is_file() else None
    if img is None:
        return f"image file {path}: not a readable image"
    return size_fault(img, camera, path, camera_file)


def _run(
    session: Session,
    opts: RunOptions,
    scene: Scene | None,
    out: TextIO,
    driver: Driver | None,
    checked: list[str],
) -> int:
    perceives = opts.driver == "sim" or bool(opts.images) or bool(opts.camera)
    for line in checked:  # profile, port, camera and camera file (_precheck)
        print(f"check: {line}", file=out)
    if perceives:  # weights and camera file checked before the robot moves
        session.capture.check_inputs()
        if opts.perception == "vision":
            print(f"perception: {weights_label(session.capture.perceiver())}", file=out)
    try:
        drv = driver if driver is not None else open_robot(session.config, scene)
        session.attach_driver(drv)
    except SessionError as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    print(f"robot: {drv.name} {session.robot_state}", file=out)
    if opts.images:
        said = session.capture_files(*opts.images)
        print(f"capture: {opts.images[0]}, {opts.images[1]} ({opts.camera_file}); {said}", file=out)
    elif opts.camera:
        _capture_camera(session, opts, out)
    elif opts.driver == "sim":
        said = session.capture_standin(scene)
        print(f"capture: both arrangements from the stand-in camera; {said}", file=out)
    else:
        session.load_scene_file(opts.scene or "")
        print(
            "capture: objects from the scene file (table taken to be in the start arrangement)",
            file=out,
        )
    _print_perception(session, out)
    problems = session.problems()
    if problems:
        for p in problems:
            _err(p)
        _err("the captured scene is not valid; correct it in the console (dbrp-console --resume)")
        return EXIT_FAILED
    session.decide("scene confirmed without review (--yes)")
    session.confirm_scene()
    if opts.interchangeable:
        try:
            groups = session.set_interchangeable(True)
            print("interchangeable: " + "; ".join(" / ".join(g) for g in groups), file=out)
        except SessionError as exc:  # no duplicates: plan the goals as they are
            print(f"interchangeable: none ({exc})", file=out)
    result = session.plan()
    if result.plan is None:
        _err(f"no plan from {opts.planner}: {result.message}")
        return EXIT_NO_PLAN
    seg = session.choose_plan(opts.planner)
    print(
        f"plan: {opts.planner}, {len(seg.steps)} actions, cost {result.plan.cost:.3f} "
        "(return home included)",
        file=out,
    )
    replans = 0
    while True:
        st = session.current_step()
        if st is None and not session.state.mismatch:
            break
        if session.state.mismatch:
            for line in session.loop.differences:
                print(f"  look: {line}", file=out)
            if replans >= opts.auto_replan:
                _err(
                    "stopped: the camera sees the table differ from the believed arrangement"
                    + (" (--auto-replan K replans from what it sees)" if not replans else "")
                )
                for line in session.finish().lines():
                    print(line, file=out)
                return EXIT_FAILED
            replans += 1
            try:
                result = session.replan_from_seen(opts.planner)
            except SessionError as exc:
                _err(f"cannot replan from the seen table: {exc}")
                for line in session.finish().lines():
                    print(line, file=out)
                return EXIT_FAILED
            if result.plan is None:
                _err(f"no plan from the seen table: {result.message}")
                return EXIT_NO_PLAN
            seg = session.segment
            print(
                f"replan {replans}: from the seen table, {len(seg.steps)} actions, "
                f"cost {result.plan.cost:.3f}",
                file=out,
            )
            continue
        st = session.execute_next()
        print(
            f"  step {st.index + 1}/{len(seg.steps)} {st.status.value:<11} "
            f"{st.describe(seg.scene)}"
            + (f"  ({st.message})" if st.message and st.status is not StepStatus.DONE else ""),
            file=out,
        )
        if st.status is not StepStatus.DONE:
            break
        if opts.verify_steps and not session.state.mismatch:
            print("    look: the table matches the belief", file=out)
    settled = _settle(session, out) if opts.settle else True
    summary = session.finish()
    for line in summary.lines():
        print(line, file=out)
    all_done = all(s.status is StepStatus.DONE for s in session.segment.steps)
    goal_ok = summary.goal_reached is not False
    return EXIT_OK if all_done and goal_ok and settled else EXIT_FAILED


def _settle(session: Session, out: TextIO) -> bool:
    """The settle pass after the plan's steps (``--settle``): a line per move and a
    summary; False where it could not run (one line saying why; a plan that did not
    finish is not settled at all) or a move did not end done."""
    seg = session.segment
    undone = (
        next((st for st in seg.steps if st.status is not StepStatus.DONE), None) if seg else None
    )
    if undone is not None:
        _err(
            f"settle: not run: the plan did not finish (step {session.state.step_number(undone)} "
            f"{undone.status.value})"
        )
        return False
    try:
        result = session.settle()
    except (SessionError, *PASS_FAULTS) as exc:  # refused, no reading, or the pass's fault
        _err(f"settle: not run: {fault_line(exc)}")  # its records so far are kept
        return False
    for line in result.lines():
        print(line, file=out)
    if result.stopped:
        _err(f"settle stopped: {result.stopped}")
    return result.stopped is None


def _capture_camera(session: Session, opts: RunOptions, out: TextIO) -> None:
    """The OpenCV camera, as an operator uses it: arrange the target, capture; arrange
    the start, capture (the robot works from it). A video file gives its next frame at
    each capture (frame 1 the target, frame 2 the start); a live device waits for Enter
    when a terminal is attached."""
    is_file = Path(str(opts.camera)).is_file()
    live = not is_file and sys.stdin.isatty()
    said = ""
    for k, (which, what) in enumerate((("target", "TARGET"), ("initial", "START")), start=1):
        if live:
            print(f"arrange the {what} arrangement, then press Enter", file=out)
            input()
        said = session.capture_opencv(which)
        where = f"frame {k} of {opts.camera}" if is_file else f"camera {opts.camera}"
        print(f"capture: {which} ({what.lower()} arrangement) from {where}", file=out)
    print(f"capture: both arrangements captured; {said}", file=out)


def _print_perception(session: Session, out: TextIO) -> None:
    """How perception went, the objects to check first named."""
    rec = session.state.perception
    if rec is None or session.draft is None:
        return
    if rec.get("mode") == "oracle":
        print(f"objects: {rec['label']} (not perceived)", file=out)
        return
    t = rec.get("timings", {})
    stages = ", ".join(f"{k} {v:.3f}" for k, v in t.items() if k != "total")
    print(
        f"perception: {rec.get('objects')} objects in {t.get('total', 0.0):.2f} s ({stages})",
        file=out,
    )
    for o, flags in session.draft.flagged("initial"):
        if flags:
            print(f"  check {o.id}: {', '.join(flags)}", file=out)

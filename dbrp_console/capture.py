"""Capture inside a session (docs/architecture.md, "Capture and perception"): images of
the target and the initial arrangement with their cameras, then the objects in them.

Where the images come from: the stand-in's camera (it lays out the target, captures,
then the start, captures), an OpenCV camera (device index, URL or video file, with a
camera file) or two image files with a camera file. Where the objects come from:
perception (``vision``, the default) or, on the stand-in only, the explicitly named
``oracle`` (its ground truth, labelled ORACLE in the screen, the session record and the
recording). The closed loop's :meth:`CaptureFlow.look` reads the table the same way.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from dbrp_console.camera import CameraError, OpenCVCamera, StandInCamera
from dbrp_console.lookcheck import TableObject
from dbrp_console.model import SessionError, SessionState
from dbrp_console.oracle_draft import draft_from_detections, oracle_table
from dbrp_console.perception import (
    ORACLE_SOURCE,
    PERCEPTION_MODES,
    Frame,
    PerceptionError,
    draft_from_perceived,
    load_perceiver,
    look,
    perceived_from_record,
    perceived_record,
    read_camera_file,
    size_fault,
    timings_line,
    weights_label,
)
from drivers.base import Driver, NotSupportedError
from planning.camera import PinholeCamera
from planning.scene import Scene, SceneError
from planning.scene_io import load_scene

if TYPE_CHECKING:
    from dbrp_console.editing import DraftEditor
    from dbrp_console.recording import Recorder
    from dbrp_console.store import SessionStore
    from vision.perceived import PerceivedScene
    from vision.pipeline import Perceiver

VIEWS = ("initial", "target")


class Host(Protocol):
    """What the capture flow needs from the session that owns it."""

    state: SessionState
    store: SessionStore
    recorder: Recorder
    editor: DraftEditor

    @property
    def driver(self) -> Driver | None: ...

    def save(self) -> None: ...

    def decide(self, text: str, **data: object) -> None: ...


def quiet_opencv() -> None:
    """Keep OpenCV's own log (``[ WARN:0@52.7] ... can't open/read file``) off the
    terminal: it prints over the TUI, and the console already says what went wrong
    with a file in its own words. Errors only."""
    import cv2

    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)


def frame_of(scene: Scene | None) -> Frame:
    """The table and robot settings of the task (the objects come from perception)."""
    if scene is None:
        return Frame()
    res = scene.resolution
    home = None
    if scene.metadata.get("explicit_home") and scene.home is not None:
        home = scene.cell_to_m(scene.home)
    return Frame(
        scene.name,
        (scene.grid[0] * res, scene.grid[1] * res),
        res,
        scene.mode,
        home,
        scene.pick_place_cost,
    )


def profile_frame(driver: Driver | None, profile: str | None) -> Frame:
    """The table of the robot profile: the connected driver's own, else the file the
    config names (default: the bundled one); a bad profile is a :class:`SessionError`
    naming the file and the field."""
    from drivers.profile import ProfileError, load_profile

    prof = driver.profile if driver is not None else None
    if prof is None:
        try:
            prof = load_profile(profile)
        except ProfileError as exc:
            raise SessionError(f"robot profile: {exc}") from None
    t = prof.table
    return Frame(f"{prof.name} table", t.size, t.resolution, t.mode, t.home, t.pick_place_cost)


def true_task(driver: Driver | None) -> Scene | None:
    """The scene a stand-in driver laid out (its true task), None for a real robot."""
    return driver.true_scene() if driver is not None else None


class CaptureFlow:
    """Capture and perception for one session; the perceiver is loaded once."""

    def __init__(self, host: Host) -> None:
        self.host = host
        self._perceiver: Perceiver | None = None
        self._loaded: str | None = None
        self._grabbed: dict[str, np.ndarray] = {}  # OpenCV images waiting for their pair
        self._opencv_cam: OpenCVCamera | None = None
        # the pair reading of the last capture by perception (the settle pass aligns
        # with its target views); None before one, after the oracle, or after a resume
        self.perceived: PerceivedScene | None = None

    @property
    def config(self):
        return self.host.state.config

    @property
    def waiting(self) -> set[str]:
        """The OpenCV images grabbed so far whose pair is not in yet."""
        return set(self._grabbed)

    # ------------------------------------------------------------ inputs, checked early

    def perceiver(self) -> Perceiver:
        """The networks the config names; :class:`PerceptionError` for a bad file."""
        key = self.config.weights or ""
        if self._perceiver is None or self._loaded != key:
            self._perceiver = load_perceiver(self.config.weights)
            self._loaded = key
        return self._perceiver

    def check_inputs(self) -> None:
        """Load the weights and read the camera file now (before the robot moves)."""
        mode = self.config.perception
        if mode not in PERCEPTION_MODES:
            raise PerceptionError(
                f"perception {mode!r}: expected one of {', '.join(PERCEPTION_MODES)}"
            )
        if self.config.camera in ("files", "opencv") and self.config.camera_file:
            read_camera_file(self.config.camera_file)
        if mode == "vision":
            self.perceiver()

    def _camera_file(self) -> PinholeCamera:
        if not self.config.camera_file:
            raise PerceptionError(
                f"the {self.config.camera} camera needs its camera file (dbrp-camera/1; "
                "dbrp calibrate makes one): give it in the camera file field (Connect or Capture), "
                "or --camera-file FILE"
            )
        return read_camera_file(self.config.camera_file)

    # ------------------------------------------------------------ the three sources

    def standin(self, scene: Scene | None = None) -> str:
        """Lay out the target, capture it, lay out the start, capture it; then the
        objects by perception or the oracle. The table is left in the start."""
        drv = self.host.driver
        if drv is None:
            raise SessionError("no robot connected: connect the stand-in first")
        if self.config.perception == "vision":
            self.perceiver()  # a bad weights file is named before anything moves
        try:
            cam = StandInCamera(drv)
        except CameraError as exc:
            raise SessionError(str(exc)) from None
        pin = _pinhole(cam)
        images, dets = {}, {}
        for which, arrangement in (("target", "goal"), ("initial", "start")):
            try:
                drv.layout(arrangement)
            except NotSupportedError as exc:
                raise SessionError(f"{exc}: capture from image files instead") from None
            images[which] = cam.grab()
            oracle = self.config.perception == "oracle"
            self.host.editor.capture_image(which, images[which], cam.boxes() if oracle else (), pin)
            if oracle:  # ground truth is read for the named oracle only, never for perception
                dets[which] = cam.detections()
        task = scene or true_task(drv)
        if self.config.perception == "oracle":
            if task is None:
                raise SessionError("the oracle needs the stand-in's task scene")
            self._oracle(task, dets)
            return "ORACLE: objects from the stand-in's ground truth"
        if pin is None:
            raise SessionError(f"driver {drv.name}'s camera has no camera model to perceive with")
        return self._perceive(images, {"initial": pin, "target": pin}, frame_of(task))

    def files(self, initial: str, target: str) -> str:
        """Two image files (initial, target) with the config's camera file."""
        import cv2

        quiet_opencv()
        self._require_vision("image files")
        self.perceiver()  # a bad weights file is named before anything is stored
        cam = self._camera_file()
        images = {}
        for which, path in (("initial", initial), ("target", target)):
            img = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if img is None:
                raise PerceptionError(f"image file {path}: not a readable image")
            _check_size(img, cam, str(path), self.config.camera_file or "?")
            images[which] = img
        self.config.images = [str(initial), str(target)]
        for which in VIEWS:
            self.host.editor.capture_image(which, images[which], (), cam)
        return self._perceive(images, {"initial": cam, "target": cam}, self._task_frame())

    def grab_opencv(self, which: str) -> str:
        """One image from the OpenCV camera (the operator arranges the table first);
        once both are in, perception reads them."""
        if which not in VIEWS:
            raise SessionError(f"capture: expected initial or target, got {which!r}")
        self._require_vision("the OpenCV camera")
        cam = self._camera_file()
        try:
            img = self._opencv().grab()
        except CameraError as exc:
            raise SessionError(str(exc)) from None
        _check_size(img, cam, f"OpenCV device {self.config.device}", self.config.camera_file or "?")
        self.host.editor.capture_image(which, img, (), cam)
        self._grabbed[which] = img
        if all(w in self._grabbed for w in VIEWS):
            images = {w: self._grabbed.pop(w) for w in VIEWS}
            return self._perceive(images, {"initial": cam, "target": cam}, self._task_frame())
        other = "initial" if which == "target" else "target"
        return f"{which} image captured; arrange the {other} arrangement and grab it"

    def _opencv(self) -> OpenCVCamera:
        """The OpenCV source the config names (kept, so a video file goes on frame by frame)."""
        dev = self.config.device
        if dev is None or not str(dev).strip():
            raise SessionError("the OpenCV camera needs a device index, stream URL or video file")
        d = str(dev).strip()
        want = int(d) if d.isdigit() else d
        if self._opencv_cam is None or self._opencv_cam.device != want:
            self._opencv_cam = OpenCVCamera(want)
        return self._opencv_cam

    def close(self) -> None:
        if self._opencv_cam is not None:
            self._opencv_cam.close()

    def _task_frame(self) -> Frame:
        """The task's table where one is known (the stand-in's, or the config's scene);
        with no task scene, the robot profile's ``[table]`` (a session from the robot
        alone)."""
        scene = true_task(self.host.driver)
        if scene is None and self.config.task:
            try:
                scene = load_scene(self.config.task)
            except SceneError:
                scene = None
        if scene is None:
            return profile_frame(self.host.driver, self.config.profile)
        return frame_of(scene)

    def _require_vision(self, where: str) -> None:
        if self.config.perception != "vision":
            raise SessionError(
                f"the oracle knows only the stand-in's table, not {where}: choose vision "
                "perception (Capture's perception choice, or --perception vision)"
            )

    # ------------------------------------------------------------ objects

    def _oracle(self, scene: Scene, dets: dict[str, list]) -> None:
        draft = draft_from_detections(scene, dets["initial"], dets["target"])
        st = self.host.state
        st.perception = {"mode": "oracle", "label": ORACLE_SOURCE}
        self.host.store.write("perception.json", {"format": "dbrp-perception/1", **st.perception})
        self.host.recorder.event(
            "perception",
            "ORACLE: the objects are the stand-in's ground truth, not perceived",
            level="WARN",
        )
        self.perceived = None
        self.host.editor.load_draft(draft, "the ORACLE (the stand-in's ground truth)")

    def _perceive(
        self, images: dict[str, Any], cameras: dict[str, PinholeCamera], frame: Frame
    ) -> str:
        per = self.perceiver()
        label = weights_label(per)
        ps = per.perceive(
            images["initial"], images["target"], cameras["initial"], cameras["target"]
        )
        rec = self.host.recorder
        rec.perception(ps)
        rec.event(
            "perception",
            f"perception: {len(ps.objects)} objects in {timings_line(ps)} with {label}",
            timings={k: round(v, 4) for k, v in ps.timings.items()},
            dropped=ps.dropped,
        )
        for o in ps.objects:
            i, t = o.initial, o.target
            rec.event(
                "perception",
                f"{o.id}: {o.cls} {max(o.class_scores.values()):.2f}, match "
                f"{o.match_confidence:.2f}, initial {_where(i.on, i.scene_xy)} "
                f"({i.relation_confidence:.2f}), target {_where(t.on, t.scene_xy)} "
                f"({t.relation_confidence:.2f})",
                level="INFO" if o.confidence >= 0.8 else "WARN",
            )
        self.host.store.write("perception.json", perceived_record(ps, label))
        self.perceived = ps
        self.host.state.perception = {
            "mode": "vision",
            "weights": label,
            "file": "perception.json",
            "objects": len(ps.objects),
            "timings": {k: round(v, 4) for k, v in ps.timings.items()},
            "warnings": list(ps.warnings),
        }
        for w in ps.warnings:  # the images themselves: the draft may lack objects
            rec.event("perception", w, level="WARN")
        draft = draft_from_perceived(ps, frame)
        mended = draft.separate_overlaps()  # a reading's few millimetres of overlap
        for note in mended:
            rec.event("perception", f"draft mended: {note}", level="WARN")
        self.host.editor.load_draft(draft, f"perception ({label})")
        done = f"perceived {len(ps.objects)} objects in {ps.timings.get('total', 0.0):.2f} s"
        said = [f"{len(mended)} overlap(s) mended, see the log"] if mended else []
        return "; ".join([done, *ps.warnings, *said])

    def pair_reading(self) -> PerceivedScene:
        """The capture's pair reading by perception: kept since the capture, or read back
        from ``perception.json`` (a resumed session); a :class:`SessionError` where there
        is none to read (the oracle, a scene file, a file without every object's views)."""
        if self.perceived is not None:
            return self.perceived
        record = self.host.state.perception or {}
        if record.get("mode") != "vision":
            raise SessionError("no capture by vision perception in this session: capture again")
        name = str(record.get("file", "perception.json"))
        try:
            data = self.host.store.read(name)
        except (OSError, ValueError) as exc:
            data, why = None, str(exc)
        else:
            why = "it does not hold every object's views in both images"
        ps = perceived_from_record(data)
        if ps is None:
            raise SessionError(
                f"{self.host.store.path(name)}: the capture's reading cannot be read back "
                f"({why}): a resumed session must capture again to settle"
            )
        self.perceived = ps
        return ps

    # ------------------------------------------------------------ the closed loop's look

    def look(self, name: str) -> list[TableObject]:
        """Capture the table as it is now (stored as ``images/NAME.png``) and read it:
        by perception, or by the oracle on the stand-in."""
        drv = self.host.driver
        if self.config.perception == "oracle":
            if drv is None or drv.camera is None:
                raise SessionError("the oracle's look needs the stand-in's camera")
            cam = StandInCamera(drv)
            self.host.editor.capture_image(name, cam.grab(), cam.boxes(), _pinhole(cam))
            return oracle_table(cam.detections())
        img, pin = self.snapshot(name, "looking after each step")
        return look(self.perceiver(), img, pin)

    def snapshot(self, name: str, why: str) -> tuple[np.ndarray, PinholeCamera]:
        """The table as the live camera sees it now (the stand-in's, or the OpenCV one
        with its camera file), stored as ``images/NAME.png`` with its camera; nothing is
        read from it here. ``why`` says what needs it, for the refusal of image files."""
        drv = self.host.driver
        if self.config.camera == "stand-in":
            if drv is None or drv.camera is None:
                raise SessionError("the stand-in camera needs the connected stand-in")
            scam = StandInCamera(drv)
            img, pin = scam.grab(), _pinhole(scam)
        elif self.config.camera == "opencv":
            try:
                img, pin = self._opencv().grab(), self._camera_file()
            except CameraError as exc:
                raise SessionError(str(exc)) from None
        else:
            raise SessionError(
                f"{why} needs a live camera (the stand-in's or an OpenCV one), not image files"
            )
        if pin is None:
            raise SessionError("this camera has no camera model to perceive with")
        self.host.editor.capture_image(name, img, (), pin)
        return img, pin


def _pinhole(cam: StandInCamera) -> PinholeCamera | None:
    return cam.cam.pinhole()


def _check_size(img: np.ndarray, cam: PinholeCamera, image: str, camera_file: str) -> None:
    if (fault := size_fault(img, cam, image, camera_file)) is not None:
        raise PerceptionError(fault)


def _where(on: str | None, xy: tuple[float, float]) -> str:
    return f"on {on}" if on else f"at ({xy[0]:.3f}, {xy[1]:.3f})"

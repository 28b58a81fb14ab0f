"""The session's Rerun recording: everything at every stage, flushed as it goes.

Layout of entities (read back by :mod:`dbrp_console.review`):

- ``camera/<which>/image`` and ``camera/<which>/detections`` (2-D boxes: perceived
  ones labelled ``id class score``, the oracle's ``... (ORACLE ground truth)``),
  ``camera/<which>`` the image's pinhole camera and ``camera/<which>/camera_file`` its
  ``dbrp-camera/1`` file, ``camera/<which>/points`` each object's top-centre pixel;
- ``perception/matches`` the initial-target matches with their confidence,
  ``perception/seconds/<stage>`` the time of each perception stage,
  ``stacks/perceived-<which>`` the perceived relations with their confidence;
- ``table/<which>`` corrected scenes as 3-D boxes, ``stacks/<which>`` the stack graph;
- ``plan/path`` each action's arm path, ``plan/cost`` per-action cost scalars;
- ``robot/position`` the arm over time;
- ``planner/incumbent``, ``planner/expansions`` planner progress scalars;
- ``events/<kind>`` one text line per thing that happened, kind in
  calibration, capture, perception, correction, plan, sent, reply, step, verify,
  decision, finish, error
  (an unexpected failure the console caught and kept running after).

Timelines: ``step`` (0 before execution, k while executing step k) and ``wall``.

Live view (docs/architecture.md, "Live view"): besides its ``.rrd`` file a recorder can
stream to a Rerun viewer, either one it spawns (or finds already listening) on
``127.0.0.1:PORT`` (``--viewer``) or a running one at a URL (``--connect URL``); the
project's blueprint goes with it. Every part of a session (a resume writes
``recording.partN.rrd``) keeps the session's one recording id, so a viewer shows the
parts as one recording.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from dbrp_console.viewer import ViewerURLError, check_viewer_url, launch_viewer, viewer_url
from planning.camera import PinholeCamera
from planning.catalogue import Catalogue, default_catalogue
from planning.scene import Scene, resolve_positions

if TYPE_CHECKING:
    from vision.perceived import PerceivedScene

EVENT_KINDS = (
    "calibration",
    "capture",
    "perception",
    "correction",
    "plan",
    "sent",
    "reply",
    "step",
    "verify",
    "decision",
    "finish",
    "error",
)
APP_ID = "dbrp-console"


def default_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(
                    name="table", origin="/", contents=["table/**", "plan/**", "robot/**"]
                ),
                rrb.Horizontal(
                    rrb.Spatial2DView(name="initial camera", origin="camera/initial"),
                    rrb.Spatial2DView(name="target camera", origin="camera/target"),
                ),
            ),
            rrb.Vertical(
                rrb.TextLogView(name="events", origin="events"),
                rrb.TimeSeriesView(name="planner", origin="planner"),
                rrb.GraphView(name="stacks", origin="stacks"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class Recorder:
    """Thin, thread-safe wrapper over one ``RecordingStream`` writing to ``path`` and,
    when asked, streaming to a viewer: ``connect`` (a running viewer's URL) or
    ``viewer_port`` (spawn one there with :func:`launch_viewer`, or use the one there)."""

    def __init__(
        self,
        path: str | Path,
        recording_id: str,
        connect: str | None = None,
        catalogue: Catalogue | None = None,
        viewer_port: int | None = None,
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.catalogue = catalogue or default_catalogue()
        self._lock = threading.Lock()
        self.step = 0
        self.recording_id = recording_id
        self.rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
        sinks: list = [rr.FileSink(str(self.path))]
        if connect and viewer_port is not None:
            raise ViewerURLError("give either --viewer or --connect URL, not both")
        if viewer_port is not None:
            launch_viewer(viewer_port, self.rec)
            connect = viewer_url(viewer_port)
        self.viewer = connect  # where the live view goes (None: the file only)
        if connect:
            check_viewer_url(connect)
            try:
                sinks.append(rr.GrpcSink(connect))
            except RuntimeError as exc:  # rerun's own check of the address
                raise ViewerURLError(f"{connect!r}: {exc}") from None
        blueprint = default_blueprint()
        self.rec.set_sinks(*sinks, default_blueprint=blueprint)
        if connect:  # a viewer opened earlier shows the project's layout at once
            self.rec.send_blueprint(blueprint, make_active=True, make_default=True)
        self.rec.log("table", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    # ------------------------------------------------------------------ basics

    def _time(self) -> None:
        self.rec.set_time("step", sequence=self.step)
        self.rec.set_time("wall", timestamp=time.time())

    def set_step(self, step: int) -> None:
        with self._lock:
            self.step = step

    def event(self, kind: str, text: str, level: str = "INFO", **data) -> None:
        """One line in ``events/<kind>``; ``data`` (JSON-able) rides along for the review."""
        line = text if not data else f"{text} {json.dumps(data, sort_keys=True, default=str)}"
        with self._lock:
            self._time()
            self.rec.log(f"events/{kind}", rr.TextLog(line, level=level))
        self.flush()

    def flush(self) -> None:
        self.rec.flush(timeout_sec=5.0)

    def close(self) -> None:
        with self._lock:
            self.rec.flush(timeout_sec=5.0)
            self.rec.disconnect()

    # ------------------------------------------------------------------ content

    def image(self, which: str, bgr: np.ndarray) -> None:
        with self._lock:
            self._time()
            self.rec.log(f"camera/{which}/image", rr.Image(bgr, color_model="BGR"))
        self.flush()

    def detections(
        self, which: str, boxes_xywh: list[tuple[float, float, float, float]], labels: list[str]
    ) -> None:
        with self._lock:
            self._time()
            self.rec.log(
                f"camera/{which}/detections",
                rr.Boxes2D(
                    array=np.asarray(boxes_xywh, dtype=float).reshape(-1, 4),
                    array_format=rr.Box2DFormat.XYWH,
                    labels=labels,
                ),
            )

    def camera(self, which: str, camera: PinholeCamera) -> None:
        """The image's camera: a pinhole over the image and its ``dbrp-camera/1`` file."""
        w, h = camera.size
        with self._lock:
            self._time()
            self.rec.log(
                f"camera/{which}",
                rr.Pinhole(image_from_camera=np.asarray(camera.K, float), resolution=[w, h]),
            )
            self.rec.log(
                f"camera/{which}/camera_file",
                rr.TextDocument(json.dumps(camera.to_json(), indent=1), media_type="text/plain"),
            )
        self.flush()

    def perception(self, ps: PerceivedScene) -> None:
        """What perception found: labelled, scored boxes and points in both images, the
        matches, the relations with their confidence and the time of each stage."""
        classes = self.catalogue.names
        rows = ["| id | class | score | initial box | target box | match | relation i/t |"]
        rows.append("|---|---|---|---|---|---|---|")
        with self._lock:
            self._time()
            for which in ("initial", "target"):
                views = [(o, o.view(which)) for o in ps.objects]
                labels = [f"{o.id} {o.cls} {v.score:.2f}" for o, v in views]
                ids = [classes.index(o.cls) if o.cls in classes else 0 for o, _ in views]
                boxes = [
                    (v.box[0], v.box[1], v.box[2] - v.box[0], v.box[3] - v.box[1]) for _, v in views
                ]
                self.rec.log(
                    f"camera/{which}/detections",
                    rr.Boxes2D(
                        array=np.asarray(boxes, dtype=float).reshape(-1, 4),
                        array_format=rr.Box2DFormat.XYWH,
                        labels=labels,
                        class_ids=ids,
                    ),
                )
                self.rec.log(
                    f"camera/{which}/points",
                    rr.Points2D([list(v.point_px) for _, v in views] or np.zeros((0, 2))),
                )
                self.rec.log(
                    f"stacks/perceived-{which}",
                    rr.GraphNodes(
                        node_ids=[o.id for o, _ in views],
                        labels=[f"{o.id} ({v.relation_confidence:.2f})" for o, v in views],
                    ),
                    rr.GraphEdges(
                        edges=[(o.id, v.on) for o, v in views if v.on], graph_type="directed"
                    ),
                )
            for o in ps.objects:
                rows.append(
                    f"| {o.id} | {o.cls} | {o.confidence:.2f} | {_box(o.initial.box)} | "
                    f"{_box(o.target.box)} | {o.match_confidence:.2f} | "
                    f"{o.initial.relation_confidence:.2f}/{o.target.relation_confidence:.2f} |"
                )
            self.rec.log(
                "perception/matches", rr.TextDocument("\n".join(rows), media_type="text/markdown")
            )
            for stage, sec in ps.timings.items():
                self.rec.log(f"perception/seconds/{stage}", rr.Scalars(float(sec)))
        self.flush()

    def scene(self, scene: Scene, which: str) -> None:
        """Both the 3-D boxes of one arrangement ('start' or 'goal') and its stack graph."""
        attr = "start" if which in ("start", "initial") else "goal"
        cells = resolve_positions(scene, attr)
        res = scene.resolution
        by_id = {o.id: o for o in scene.objects}
        centres, halves, colours, labels = [], [], [], []
        for o in scene.objects:
            z0 = 0.0
            cur = getattr(o, attr).on
            while cur is not None:
                z0 += self._height(by_id[cur].cls)
                cur = getattr(by_id[cur], attr).on
            hgt = self._height(o.cls)
            centres.append([cells[o.id][0] * res, cells[o.id][1] * res, z0 + hgt / 2])
            halves.append([o.size[0] * res / 2, o.size[1] * res / 2, hgt / 2])
            colours.append(self._colour(o.cls))
            labels.append(o.id)
        edges = [(o.id, getattr(o, attr).on) for o in scene.objects if getattr(o, attr).on]
        with self._lock:
            self._time()
            self.rec.log(
                f"table/{which}",
                rr.Boxes3D(centers=centres, half_sizes=halves, colors=colours, labels=labels),
            )
            self.rec.log(
                f"stacks/{which}",
                rr.GraphNodes(
                    node_ids=[o.id for o in scene.objects],
                    labels=[f"{o.id} ({o.cls})" for o in scene.objects],
                ),
                rr.GraphEdges(edges=edges, graph_type="directed"),
            )
        self.flush()

    def plan_paths(
        self,
        scene: Scene,
        paths: list[list[tuple[float, float]]],
        costs: list[float],
        first_step: int = 1,
    ) -> None:
        """Each action's arm path (home/previous place -> pick -> place) on the table plane."""
        strips = [[[x, y, 0.15] for x, y in p] for p in paths]
        with self._lock:
            self._time()
            self.rec.log(
                "plan/path",
                rr.LineStrips3D(strips, labels=[f"{k + 1}" for k in range(len(strips))]),
            )
            for k, c in enumerate(costs):
                self.rec.set_time("step", sequence=first_step + k)
                self.rec.log("plan/cost", rr.Scalars(c))
            self._time()
        self.flush()

    def position(self, xyz: tuple[float, float, float]) -> None:
        with self._lock:
            self._time()
            self.rec.log("robot/position", rr.Points3D([list(xyz)], radii=0.01))

    def progress(
        self, elapsed: float, expansions: int, incumbent: float | None, planner: str
    ) -> None:
        with self._lock:
            self._time()
            if incumbent is not None:
                self.rec.log(f"planner/{planner}/incumbent", rr.Scalars(incumbent))
            self.rec.log(f"planner/{planner}/expansions", rr.Scalars(float(expansions)))

    # ------------------------------------------------------------------ helpers

    def _height(self, cls: str) -> float:
        try:
            return self.catalogue.get(cls).height
        except ValueError:
            return 0.05

    def _colour(self, cls: str) -> list[int]:
        try:
            h = self.catalogue.get(cls).colour.lstrip("#")
            return [int(h[i : i + 2], 16) for i in (0, 2, 4)]
        except (ValueError, IndexError):
            return [200, 0, 200]


def _box(b: tuple[float, float, float, float]) -> str:
    return "(" + ", ".join(f"{v:.0f}" for v in b) + ")"

"""A task's files in the output folder: ``tasks/NNNN/`` with the initial, target and
final images (PNG) and their cameras (``dbrp-camera/1``), the true and the perceived
scene (``dbrp-scene/1``), the steps as run (``steps.json``) and one small Rerun
recording (``recording.rrd``: JPEG images, the perceived boxes and scenes, the plan's
paths, one event per step and the outcome) that ``dbrp review`` and the viewer open.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import rerun as rr

from dbrp_console.recording import Recorder
from planning.camera import save_camera
from planning.scene_io import save_scene, write_json_atomic

JPEG_QUALITY = 85


def task_dir(out: Path, index: int) -> Path:
    return out / "tasks" / f"{index:04d}"


class TaskRecorder(Recorder):
    """The console's recorder with compressed images (a task's recording stays small)."""

    def jpeg(self, which: str, bgr: np.ndarray) -> None:
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            return
        with self._lock:
            self._time()
            self.rec.log(
                f"camera/{which}/image",
                rr.EncodedImage(contents=buf.tobytes(), media_type="image/jpeg"),
            )


def write_task(out: Path, row: dict, trace, record: bool = True) -> Path:
    """Write the task's files (see the module's docstring); returns its folder."""
    d = task_dir(out, row["index"])
    d.mkdir(parents=True, exist_ok=True)
    staged = trace.staged
    images = {"initial": staged.images["initial"], "target": staged.images["target"]}
    if trace.final is not None:
        images["final"] = trace.final
    for name, img in images.items():
        if not cv2.imwrite(str(d / f"{name}.png"), img):
            raise OSError(f"{d / name}.png: OpenCV could not write the image")
    save_camera(staged.rigs["initial"].camera, d / "initial.camera.json")
    save_camera(staged.rigs["target"].camera, d / "target.camera.json")
    save_scene(staged.scene, d / "scene.json")
    if trace.perceived_scene is not None:
        save_scene(trace.perceived_scene, d / "perceived.json")
    write_json_atomic(d / "steps.json", {"steps": trace.step_log, "looks": trace.looks})
    if record:
        _record(d / "recording.rrd", row, trace, images)
    return d


def _record(path: Path, row: dict, trace, images: dict) -> None:
    rec = TaskRecorder(path, recording_id=f"pipeline-{row['name']}")
    try:
        rec.event("capture", f"{row['name']}: initial and target images ({row['perception']})")
        for name, img in images.items():
            if name != "final":
                rec.jpeg(name, img)
        ps = trace.perceived
        if ps is not None and ps.objects:
            for which in ("initial", "target"):
                boxes, labels = [], []
                for o in ps.objects:
                    b = o.view(which).box_full
                    boxes.append((b[0], b[1], b[2] - b[0], b[3] - b[1]))
                    labels.append(f"{o.id} {o.confidence:.2f}")
                rec.detections(which, boxes, labels)
        if trace.perceived_scene is not None:
            rec.scene(trace.perceived_scene, "start")
            rec.scene(trace.perceived_scene, "goal")
        for k, seg in enumerate(trace.segments):
            paths, prev = [], seg.scene.cell_to_m(seg.scene.home_cell)
            for s in seg.steps:
                paths.append([prev, s.pick, s.place])
                prev = s.place
            rec.plan_paths(seg.scene, paths, [], first_step=1)
            what = "plan" if k == 0 else f"replan {k}"
            rec.event("plan", f"{what}: {len(seg.actions)} actions, cost {seg.cost:.4f}")
        for s in trace.step_log:
            rec.set_step(s["step"])
            level = "INFO" if s["status"] == "done" else "ERROR"
            rec.event("step", f"{s['action']}: {s['status']}: {s['message']}", level=level)
            for f in s["faults"]:
                rec.event("error", f, level="WARN")
        for look in trace.looks:
            if look["differences"]:
                rec.set_step(look["step"])
                rec.event("decision", "closed loop: " + "; ".join(look["differences"]), "WARN")
            if "confirmed" in look:
                kept = "; ".join(look["confirmed"]) or "none: the run goes on"
                rec.event("decision", f"closed loop, second look confirms: {kept}", "WARN")
        if "final" in images:
            rec.jpeg("final", images["final"])
        outcome = "solved" if row.get("solved") else "not solved"
        cause = row.get("cause")
        text = f"{outcome}: {row.get('goal', '')}"
        if cause:
            text += f" (first cause: {cause['stage']}: {cause['kind']}: {cause['message']})"
        rec.event("finish", text, level="INFO" if row.get("solved") else "WARN")
    finally:
        rec.close()


def load_rows(path: Path) -> list[dict]:
    """The rows of a ``tasks.jsonl`` (a half-written last line, from an interrupted run,
    is left out)."""
    rows = []
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows

"""The session folder: what lives where, written atomically, read back on resume.

:class:`SessionStore` turns a :class:`~dbrp_console.model.SessionState` into these
files and back; every fault in a folder read back names the file and the field.

```
DIR/session.json           stage, connection, recording id, segments with step states
DIR/draft.json             the operator's editable pair of arrangements
DIR/corrections.json       every confirmed change, in order
DIR/scene.scene.json       the confirmed scene (dbrp-scene/1)
DIR/segment-K.scene.json   the scene each (re)plan started from
DIR/segment-K.plan.json    the plan being executed in segment K (dbrp-plan/1)
DIR/plans/P.N.plan.json    every plan planner P made (N = 1, 2, ...), none overwritten
DIR/images/W.png           camera captures (W = initial, target, after-step-K, look-K,
                           settle-K)
DIR/images/W.camera.json   the camera of each capture (dbrp-camera/1)
DIR/perception.json        what perception found (dbrp-perception/1), or the oracle's label
DIR/camera.json            the camera file the Calibrate step made (the config names it)
DIR/recording.rrd          the Rerun recording (recording.partN.rrd after a resume; every
                           part under the session's one recording id)
```
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

from dbrp_console.draft import Draft, DraftError
from dbrp_console.model import STAGES, ConnectConfig, Segment, SessionState, StepState
from drivers.base import StepStatus
from planning.atomic import write_json_atomic
from planning.plan import Plan, PlanFileError, load_plan, save_plan
from planning.scene import Scene, SceneError
from planning.scene_io import load_scene, save_scene

SESSION_FORMAT = "dbrp-session/1"


class SessionFileError(ValueError):
    """A session folder cannot be read; the message names the file and the field."""


class SessionStore:
    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    def path(self, name: str) -> Path:
        return self.root / name

    def create(self) -> None:
        if self.path("session.json").exists():
            raise SessionFileError(
                f"{self.root}: already holds a session; resume it in the console "
                f"(dbrp-console --resume {self.root}) or choose another folder"
            )
        self.root.mkdir(parents=True, exist_ok=True)
        (self.root / "images").mkdir(exist_ok=True)
        (self.root / "plans").mkdir(exist_ok=True)

    def write(self, name: str, data: object) -> None:
        write_json_atomic(self.path(name), data)

    def read(self, name: str) -> dict | list:
        p = self.path(name)
        try:
            return json.loads(p.read_text())
        except FileNotFoundError:
            raise SessionFileError(f"{p}: missing (is {self.root} a session folder?)") from None
        except OSError as exc:
            raise SessionFileError(f"{p}: cannot read: {exc.strerror}") from None
        except json.JSONDecodeError as exc:
            raise SessionFileError(f"{p}: not valid JSON (line {exc.lineno}: {exc.msg})") from None

    def exists(self, name: str) -> bool:
        return self.path(name).exists()

    def next_recording(self) -> Path:
        """``recording.rrd`` for a new session, ``recording.partN.rrd`` for each resume."""
        first = self.path("recording.rrd")
        if not first.exists():
            return first
        n = 2
        while self.path(f"recording.part{n}.rrd").exists():
            n += 1
        return self.path(f"recording.part{n}.rrd")

    def recordings(self) -> list[Path]:
        parts = sorted(
            self.root.glob("recording.part*.rrd"),
            key=lambda p: int(p.name.split("part")[1].split(".")[0]),
        )
        first = self.path("recording.rrd")
        return ([first] if first.exists() else []) + parts

    # ------------------------------------------------------------ the session's files

    def save_state(self, state: SessionState) -> None:
        """Write session.json (the segments' scenes and plans are written when chosen)."""
        segs = [
            {
                "scene": f"segment-{k}.scene.json",
                "plan": f"segment-{k}.plan.json",
                "steps": [
                    {
                        "index": s.index,
                        "cost": s.cost,
                        "status": s.status.value,
                        "message": s.message,
                        "attempts": s.attempts,
                        "seconds": round(s.seconds, 3),
                    }
                    for s in seg.steps
                ],
            }
            for k, seg in enumerate(state.segments)
        ]
        self.write(
            "session.json",
            {
                "format": SESSION_FORMAT,
                "stage": state.stage,
                "config": asdict(state.config),
                "recording_id": state.recording_id,
                "started": state.started,
                "images": state.images,
                "cameras": state.cameras,
                "perception": state.perception,
                "mismatch": state.mismatch,
                "settled": state.settled,
                "scene": "scene.scene.json" if state.scene is not None else None,
                "plans": dict(state.plan_files),
                "segments": segs,
                "recordings": [p.name for p in self.recordings()],
            },
        )

    def save_draft(self, draft: Draft, corrections: list[dict] | None = None) -> None:
        self.write("draft.json", draft.to_dict())
        if corrections is not None:
            self.write("corrections.json", corrections)

    def save_scene(self, scene: Scene) -> None:
        save_scene(scene, self.path("scene.scene.json"))

    def save_segment(self, k: int, seg: Segment) -> None:
        save_scene(seg.scene, self.path(f"segment-{k}.scene.json"))
        save_plan(seg.plan, seg.scene, self.path(f"segment-{k}.plan.json"))

    def save_new_plan(self, planner: str, plan: Plan, scene: Scene) -> str:
        """Save under ``plans/P.N.plan.json``, a fresh name every time (none overwritten)."""
        n = 1
        while self.exists(f"plans/{planner}.{n}.plan.json"):
            n += 1
        name = f"plans/{planner}.{n}.plan.json"
        save_plan(plan, scene, self.path(name))
        return name

    def load_state(self) -> SessionState:
        """Read the whole session back; a fault names the file and the field."""
        where = self.path("session.json")
        data = self.read("session.json")
        if not isinstance(data, dict) or data.get("format") != SESSION_FORMAT:
            raise SessionFileError(f"{where}: not a {SESSION_FORMAT} file")
        reading = ["config"]
        config = data.get("config")
        try:
            if not isinstance(config, dict):
                raise TypeError(f"expected an object, got {type(config).__name__}")
            state = SessionState(config=ConnectConfig(**config))
        except TypeError as exc:
            raise SessionFileError(f"{where}: config: bad or missing ({exc})") from None
        try:
            self._restore(state, data, reading)
        except (PlanFileError, DraftError, SceneError) as exc:  # these name their own file
            raise SessionFileError(str(exc)) from None
        except SessionFileError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise SessionFileError(
                f"{where}: {reading[-1]}: bad or missing ({type(exc).__name__}: {exc})"
            ) from None
        return state

    def _restore(self, state: SessionState, data: dict, reading: list[str]) -> None:
        """Read session.json's fields; ``reading[-1]`` names the one being read."""
        where = self.path("session.json")
        reading.append("stage")
        if data["stage"] not in STAGES:
            raise SessionFileError(
                f"{where}: stage: {data['stage']!r} is not one of {', '.join(STAGES)}"
            )
        state.stage = data["stage"]
        reading.append("recording_id")
        state.recording_id = str(data["recording_id"])
        reading.append("started")
        state.started = float(data["started"])
        reading.append("images")
        state.images = dict(data.get("images") or {})
        reading.append("cameras")
        state.cameras = dict(data.get("cameras") or {})
        reading.append("perception")
        state.perception = dict(data["perception"]) if data.get("perception") else None
        reading.append("mismatch")
        state.mismatch = [dict(m) for m in data.get("mismatch") or []]
        reading.append("settled")
        state.settled = [dict(r) for r in data.get("settled") or []]
        if self.exists("draft.json"):
            reading.append("draft.json")
            draft, where_d = self.read("draft.json"), self.path("draft.json")
            if not isinstance(draft, dict):
                raise SessionFileError(f"{where_d}: not a valid draft (expected a JSON object)")
            state.draft = Draft.from_dict(draft, str(where_d))
        if self.exists("corrections.json"):
            reading.append("corrections.json")
            state.corrections = list(self.read("corrections.json"))
        reading.append("scene")
        if data.get("scene"):
            state.scene = load_scene(self.path(data["scene"]))
        for name, fname in dict(data.get("plans") or {}).items():
            reading.append(f"plans[{name!r}]")
            if state.scene is None:
                raise SessionFileError(f"{where}: plans[{name!r}]: a plan but no confirmed scene")
            state.plans[name] = load_plan(self.path(fname), state.scene)
            state.plan_files[name] = str(fname)
        for k, seg in enumerate(data.get("segments") or []):
            reading.append(f"segments[{k}]")
            state.segments.append(self._read_segment(k, seg))

    def _read_segment(self, k: int, seg: dict) -> Segment:
        scene = load_scene(self.path(seg["scene"]))
        plan = load_plan(self.path(seg["plan"]), scene)
        if len(seg["steps"]) != len(plan.actions):
            raise SessionFileError(
                f"{self.path('session.json')}: segments[{k}] has "
                f"{len(seg['steps'])} step states for {len(plan.actions)} actions"
            )
        steps = [
            StepState(
                index=int(st["index"]),
                action=a,
                cost=float(st["cost"]),
                status=StepStatus(str(st["status"])),
                message=str(st.get("message", "")),
                attempts=int(st.get("attempts", 0)),
                seconds=float(st.get("seconds", 0.0)),
            )
            for st, a in zip(seg["steps"], plan.actions)
        ]
        return Segment(scene, plan, steps)


def default_session_dir() -> Path:
    """Where a session goes when the operator names no folder: ``sessions/DATE-TIME``."""
    return Path("sessions") / time.strftime("%Y%m%d-%H%M%S")

"""The session folder: what lives where, written atomically, read back on resume.

```
DIR/session.json           stage, connection, recording id, segments with step states
DIR/draft.json             the operator's editable pair of arrangements
DIR/corrections.json       every confirmed change, in order
DIR/scene.scene.json       the confirmed scene (dbrp-scene/1)
DIR/segment-K.scene.json   the scene each (re)plan started from
DIR/segment-K.plan.json    the plan being executed in segment K (dbrp-plan/1)
DIR/plans/P.N.plan.json    every plan planner P made (N = 1, 2, ...), none overwritten
DIR/images/*.png           camera captures
DIR/recording.rrd          the Rerun recording (recording.partN.rrd after a resume)
```
"""

from __future__ import annotations

import json
from pathlib import Path

from planning.atomic import write_json_atomic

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
                f"{self.root}: already holds a session; resume it with "
                f"--resume {self.root} or choose another folder"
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

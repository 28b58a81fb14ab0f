"""Capture and correction inside a session: store the camera's images, hold the draft
(the operator's editable pair of arrangements), apply and record each edit, and freeze
the corrected draft as the task scene."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from dbrp_console.draft import Draft, DraftError, DraftObject
from dbrp_console.model import SessionError, SessionState
from planning.atomic import write_bytes_atomic
from planning.scene import Scene, SceneError
from planning.scene_io import load_scene

if TYPE_CHECKING:
    from dbrp_console.recording import Recorder
    from dbrp_console.store import SessionStore

_EDITS = ("set_field", "add", "delete", "pair", "set_on")


class Host(Protocol):
    """What the editor needs from the session that owns it."""

    state: SessionState
    store: SessionStore
    recorder: Recorder

    def save(self) -> None: ...

    def decide(self, text: str, **data: object) -> None: ...

    def emit(self, kind: str, **data: object) -> None: ...


class DraftEditor:
    def __init__(self, host: Host) -> None:
        self.host = host

    def capture_image(self, which: str, image: Any, boxes: tuple | list = ()) -> str:
        """Store and record one camera image (a BGR array) and any boxes the source gave."""
        import cv2

        path = self.host.store.path(f"images/{which}.png")
        try:
            ok, png = cv2.imencode(".png", image)
        except cv2.error as exc:
            ok, why = False, str(exc).strip().splitlines()[-1]
        else:
            why = "cv2.imencode gave nothing"
        if not ok:
            raise SessionError(f"{path}: cannot write the {which} image ({why})")
        write_bytes_atomic(path, png.tobytes())
        self.host.state.images[which] = f"images/{which}.png"
        self.host.recorder.image(which, image)
        if boxes:
            self.host.recorder.detections(
                which, [(b.x, b.y, b.w, b.h) for b in boxes], [b.label for b in boxes]
            )
        self.host.recorder.event(
            "capture",
            f"{which} image captured ({image.shape[1]}x{image.shape[0]})",
            boxes=len(boxes),
        )
        self.host.save()
        return str(path)

    def load_draft(self, draft: Draft, how: str) -> None:
        self.host.state.draft = draft
        self.host.store.save_draft(draft)
        self.host.recorder.event(
            "capture",
            f"objects from {how}: {len(draft.initial)} initial, {len(draft.target)} target",
        )
        self.host.state.stage = "correct"
        self.host.save()
        self.host.emit("draft")

    def load_scene_file(self, path: str | Path) -> None:
        """Both arrangements straight from a scene file (no detection)."""
        try:
            scene = load_scene(path)
        except SceneError as exc:
            raise SessionError(str(exc)) from None
        self.load_draft(Draft.from_scene(scene, source="scene file"), f"scene file {path}")

    def edit(self, op: str, *args: Any) -> tuple[str, list[str]]:
        """Apply one draft edit (``op`` names a :class:`Draft` edit); save, record and
        return (what changed, problems now). A refused edit raises :class:`DraftError`."""
        draft = self.host.state.draft
        if draft is None:
            raise DraftError("no objects yet: capture or load a scene first")
        edits: dict[str, Callable[..., str]] = {
            "set_field": draft.set_field,
            "add": draft.add,
            "delete": draft.delete,
            "pair": draft.pair,
            "set_on": draft.set_on,
        }
        if op not in edits:
            raise DraftError(f"unknown edit {op!r} (expected one of {', '.join(_EDITS)})")
        change = edits[op](*args)
        problems = draft.problems()
        entry = {"time": round(time.time(), 3), "change": change, "problems": len(problems)}
        self.host.state.corrections.append(entry)
        self.host.store.save_draft(draft, self.host.state.corrections)
        self.host.recorder.event("correction", change, problems=problems)
        self.host.emit("draft")
        return change, problems

    def add_object(self, which: str, cls: str, x: float, y: float) -> tuple[str, list[str]]:
        from planning.catalogue import default_catalogue

        if self.host.state.draft is None:
            raise DraftError("no objects yet: capture or load a scene first")
        cat = default_catalogue()
        if cls not in cat.classes:
            raise DraftError(
                f"{which}: class: unknown class {cls!r} (known: {', '.join(cat.names)})"
            )
        w, h = cat.get(cls).footprint
        obj = DraftObject(
            self.host.state.draft.new_id(which, cls), cls, x, y, w, h, source="operator"
        )
        return self.edit("add", which, obj)

    def confirm_scene(self) -> Scene:
        """Freeze the corrected draft as the task scene."""
        if self.host.state.draft is None:
            raise SessionError("no objects yet: capture or load a scene first")
        try:
            scene = self.host.state.draft.to_scene()
        except DraftError as exc:
            raise SessionError(f"the scene is not valid yet: {exc}") from None
        self.host.state.scene = scene
        self.host.store.save_scene(scene)
        self.host.recorder.scene(scene, "initial")
        self.host.recorder.scene(scene, "target")
        self.host.decide(f"scene confirmed: {len(scene.objects)} objects")
        self.host.state.stage = "plan"
        self.host.save()
        return scene

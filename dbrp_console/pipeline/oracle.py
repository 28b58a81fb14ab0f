"""Oracle perception: the stand-in's own truth in the shape perception hands on.

Labelled as an oracle everywhere it is used (``--perception oracle``): it measures what
planning and execution do with a perfect reading of the table, which separates their
failures from perception's. It reads the physics of the task it is bound to, never the
images.
"""

from __future__ import annotations

from dbrp_console.pipeline.eyes import Eyes, SeenObject
from drivers.heights import size_m
from planning.scene import resolve_positions
from vision.perceived import ObjectView, PerceivedObject, PerceivedScene

SOURCE = "oracle (the stand-in's ground truth, not perception)"


class OracleEyes(Eyes):
    """Reads the bound stand-in's table (initial / current) and the true goal (target)."""

    source = SOURCE

    def __init__(self) -> None:
        self.sim = None

    def bind(self, staged) -> None:
        self.sim = staged.sim

    def _now(self) -> dict[str, tuple[tuple[float, float], tuple[float, float], str | None]]:
        assert self.sim is not None, "OracleEyes.bind(staged) first"
        arr = self.sim.read_arrangement()
        out = {}
        for oid, (x, y, _) in arr.positions.items():
            root = oid
            for _ in range(len(arr.on)):
                b = arr.on.get(root)
                if b in (None, "?"):
                    break
                root = b
            rx, ry, _ = arr.positions[root]
            on = arr.on[oid] if arr.on[oid] != "?" else None
            out[oid] = ((x, y), (rx, ry), on)
        return out

    def pair(self, initial, target, camera_initial, camera_target) -> PerceivedScene:
        scene = self.sim.scene
        now = self._now()
        goal = resolve_positions(scene, "goal")
        objs = []
        for o in scene.objects:
            xy, root_xy, on = now[o.id]
            gxy = scene.cell_to_m(goal[o.id])

            def view(own, at, base):
                return ObjectView((0, 0, 0, 0), (0, 0, 0, 0), (0, 0), own, at, base, 1.0, 1.0, 0.0)

            objs.append(
                PerceivedObject(
                    o.id,
                    o.cls,
                    {o.cls: 1.0},
                    size_m(scene, o.id),
                    view(xy, root_xy, on),
                    view(gxy, gxy, o.goal.on),
                    1.0,
                )
            )
        return PerceivedScene(objs, {"total": 0.0}, [], (0, 0))

    def view(self, image, camera, keep: float | None = None) -> list[SeenObject]:
        scene = self.sim.scene
        return [
            SeenObject(oid, scene.obj(oid).cls, xy, root_xy, on, size_m(scene, oid), 1.0)
            for oid, (xy, root_xy, on) in self._now().items()
        ]

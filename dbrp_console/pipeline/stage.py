"""The stand-in world of one task, photographed the way perception's training data is.

:class:`StagedSim` is the PyBullet stand-in (``drivers.sim.SimDriver``: it grips by
position, reads its table back from the physics) whose bodies are laid out and coloured
as ``drivers.render`` lays them out for the vision data: per-instance colours, quarter
turns plus a few degrees, stacked objects off-centre within their base's room, the
table's colour and pattern. So the picture perception sees is the world the robot acts
in. :class:`Rig` is one camera pose and light drawn from the renderer's variation
(``--jitter`` widens it beyond the training range); :meth:`StagedSim.shoot` renders the
current table through it with the renderer's texture, gain and noise.

The grip and release points of every step are recorded (``contacts``), so the executed
cost is measured from where the arm really gripped and let go.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from drivers.base import Step
from drivers.render import KitchenRenderer, Variation
from drivers.render_look import finish_image
from drivers.sim import SimDriver
from drivers.sim_bodies import create_body, hex_rgba
from planning.camera import PinholeCamera, from_gl_matrices
from planning.catalogue import Catalogue
from planning.scene import Scene

DRIFT_TOLERANCE = 0.008  # m an object may move while settling before the layout is redrawn
SINK_TOLERANCE = 0.015  # m off its rest height (the renderer's limit too)
TABLE_SKIRT = 0.4  # m of table beyond the edge (as the renderer's), so no view sees past it


class LayoutRejected(RuntimeError):
    """The physics did not keep a layout (an object slid or lost its base)."""


@dataclass(frozen=True)
class Rig:
    """One camera pose and light (the renderer's draw) and the sensor's gain and noise."""

    view: tuple[float, ...]
    proj: tuple[float, ...]
    camera: PinholeCamera
    light: dict
    gain: float
    noise: float
    conditions: dict = field(default_factory=dict)


def draw_rig(renderer: KitchenRenderer, scene: Scene, rng: random.Random, var: Variation) -> Rig:
    """A camera and light from the renderer's variation ``var`` (its own draw order)."""
    view, proj, info = renderer._camera(scene, rng, var)
    cam = from_gl_matrices(view, proj, (renderer.width, renderer.height), "stand-in")
    light = renderer._light(rng, var)
    gain = rng.uniform(*var.gain)
    noise = rng.uniform(*var.noise)
    cond = {"camera": info, "gain": round(gain, 3), "noise_sigma": round(noise, 2)}
    return Rig(tuple(view), tuple(proj), cam, light, gain, noise, cond)


class StagedSim(SimDriver):
    """The stand-in with the renderer's looks; ``poses[which][id]`` says where each body
    goes (``drivers.render`` ``_Pose``: x, y, bottom, yaw jitter)."""

    def __init__(
        self,
        scene: Scene,
        renderer: KitchenRenderer,
        look,
        poses: dict[str, dict],
        catalogue: Catalogue | None = None,
        time_step: float = 1.0 / 240.0,
        solver_iterations: int | None = None,
    ) -> None:
        self.renderer = renderer
        self.look = look
        self.poses = poses
        self.contacts: list[tuple[str, tuple[float, float, float]]] = []  # ("grip"|"release", xyz)
        try:
            super().__init__(scene, catalogue=catalogue or renderer.catalogue, time_step=time_step)
        except LayoutRejected:
            self.close()
            raise
        if solver_iterations is not None:
            p.setPhysicsEngineParameter(
                numSolverIterations=solver_iterations, physicsClientId=self.client
            )

    # ------------------------------------------------------------------ world
    def _build_table(self) -> None:
        sx, sy = self.table_size
        half = (sx / 2 + TABLE_SKIRT, sy / 2 + TABLE_SKIRT, 0.02)
        c = self.client
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
        vis = p.createVisualShape(
            p.GEOM_BOX,
            halfExtents=half,
            rgbaColor=hex_rgba(self.look.table_colour),
            physicsClientId=c,
        )
        self.table = p.createMultiBody(
            0, col, vis, basePosition=(sx / 2, sy / 2, -0.02), physicsClientId=c
        )
        p.changeDynamics(self.table, -1, lateralFriction=1.0, restitution=0.0, physicsClientId=c)

    def layout(self, which: str = "start") -> None:
        """Put the ``which`` arrangement on the table as the renderer would (turns,
        off-centre stacks, colours), let it settle, and refuse a layout the physics
        did not keep (:class:`LayoutRejected`)."""
        if which not in ("start", "goal"):
            raise ValueError(f"layout: expected 'start' or 'goal', got {which!r}")
        self._remove_objects()
        poses = self.poses[which]
        for o in self.scene.objects:
            cls = self.catalogue.get(o.cls)
            pose = poses[o.id]
            yaw = self.look.quadrant[o.id] * math.pi / 2 + pose.yaw_jitter
            self.bodies[o.id] = create_body(
                self.client,
                cls,
                cls.footprint,
                (pose.x, pose.y, pose.bottom + cls.height / 2 + 0.001),
                yaw=yaw,
                colour=hex_rgba(self.look.colours[o.id]),
            )
            self._height[o.id] = cls.height
        self.settle(0.6)
        arr = self.read_arrangement()
        for o in self.scene.objects:
            x, y, z = arr.positions[o.id]
            drift = math.hypot(x - poses[o.id].x, y - poses[o.id].y)
            sink = abs(z - poses[o.id].bottom)  # e.g. a banana caught on a basket's rim
            want = getattr(o, which).on
            if drift > DRIFT_TOLERANCE or sink > SINK_TOLERANCE or arr.on[o.id] != want:
                got = arr.on[o.id]
                raise LayoutRejected(
                    f"{o.id} moved {drift * 1000:.0f} mm and {sink * 1000:.0f} mm up or down "
                    f"while settling (on {got or 'the table'}, wanted {want or 'the table'})"
                )

    # ------------------------------------------------------------------ camera
    def shoot(self, rig: Rig, rng: random.Random) -> np.ndarray:
        """The table as ``rig`` sees it (BGR uint8), the arm out of view; ``rng`` draws
        the sensor noise."""
        w, h = self.renderer.width, self.renderer.height
        self.hide_gripper()
        try:
            _, _, rgba, _, seg = p.getCameraImage(
                w,
                h,
                rig.view,
                rig.proj,
                renderer=p.ER_TINY_RENDERER,
                flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
                shadow=0,
                physicsClientId=self.client,
                **rig.light,
            )
        finally:
            self.show_gripper()
        img = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)
        seg = np.asarray(seg, dtype=np.int64).reshape(h, w)
        body = np.where(seg >= 0, seg & ((1 << 24) - 1), -1)
        bgr = np.ascontiguousarray(img[:, :, 2::-1])
        return finish_image(
            bgr, body == self.table, rig.camera, self.look, rig.gain, rig.noise, rng
        )

    # ------------------------------------------------------------------ measured motion
    @property
    def last_picked(self) -> str | None:
        """What the last step's grip really took hold of (None: nothing)."""
        return self._picked

    def _grip(self, step: Step) -> None:
        super()._grip(step)  # raises when there is nothing to grip: no contact then
        self.contacts.append(("grip", tuple(self.effector)))

    def _release(self) -> None:
        if self._grasp is not None:
            self.contacts.append(("release", tuple(self.effector)))
        super()._release()


@dataclass
class StagedTask:
    """A task on the stand-in: the true scene, the world laid out in its start, and the
    two photographs perception gets (with their cameras)."""

    scene: Scene
    sim: StagedSim
    look: object
    rigs: dict[str, Rig]
    images: dict[str, np.ndarray]
    rng: random.Random  # the task's own stream, for the later views' sensor noise
    attempts: int

    def close(self) -> None:
        self.sim.close()


MAX_ATTEMPTS = 20


def stage_task(
    scene_for_attempt,
    seed_for_attempt,
    renderer: KitchenRenderer,
    var: Variation,
    time_step: float = 1.0 / 240.0,
    solver_iterations: int | None = None,
) -> StagedTask:
    """Draw, lay out and photograph a task: the goal is laid out and photographed (the
    target image, stacks off-centre as the renderer puts them), then the start (the
    initial image; stacks centred on their bases, as the planner's scene model has them,
    so that a child riding on its base is held to the base's goal). A layout the physics
    does not keep is drawn again from the next attempt's seed. The start is also laid out
    square to the table (quarter turns, no few-degree turn): the planner's footprints are
    axis-aligned and it puts stacks one cell apart, and a 25 cm basket turned by 4 degrees
    reaches about 1 cm past its footprint into a neighbour the robot places beside it."""
    from dataclasses import replace

    from drivers.render import draw_appearance

    last = ""
    for attempt in range(MAX_ATTEMPTS):
        scene = scene_for_attempt(attempt)
        rng = random.Random(seed_for_attempt(attempt))
        look = draw_appearance(rng, scene, renderer.catalogue)
        poses = {
            "goal": renderer._poses(scene, "goal", rng, var),
            "start": renderer._poses(
                scene, "start", rng, replace(var, offset_prob=0.0, yaw_deg=0.0)
            ),
        }
        try:
            sim = StagedSim(
                scene,
                renderer,
                look,
                poses,
                time_step=time_step,
                solver_iterations=solver_iterations,
            )
        except LayoutRejected as exc:
            last = str(exc)
            continue
        try:
            sim.layout("goal")
            target_rig = draw_rig(renderer, scene, rng, var)
            target = sim.shoot(target_rig, rng)
            sim.layout("start")
        except LayoutRejected as exc:
            sim.close()
            last = str(exc)
            continue
        initial_rig = draw_rig(renderer, scene, rng, var)
        initial = sim.shoot(initial_rig, rng)
        return StagedTask(
            scene,
            sim,
            look,
            {"initial": initial_rig, "target": target_rig},
            {"initial": initial, "target": target},
            rng,
            attempt + 1,
        )
    raise LayoutRejected(f"no layout survived the physics in {MAX_ATTEMPTS} draws ({last})")

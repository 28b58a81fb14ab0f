"""The PyBullet stand-in (``SimDriver``): a table, the scene's objects as physical
bodies shaped per class, and a gripper that follows the delta's motion program.

The grasp is constraint-based (the held object is pinned to the gripper point while
the gripper moves with the delta's speeds and accelerations); everything standing on it
rides along on friction alone, and on release every body settles under gravity. What
the table looks like afterwards is read back from the physics (positions and contacts),
never from the plan.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field

import pybullet as p

from drivers.base import (
    Driver,
    DriverError,
    GoalCheck,
    Gripper,
    GripperState,
    Step,
    StepReport,
    StepStatus,
)
from drivers.heights import bottoms, size_m
from drivers.profile import RobotProfile, load_profile
from drivers.program import Op, step_program
from drivers.sim_bodies import create_body
from drivers.sim_camera import SimCamera
from drivers.workspace import check_steps
from planning.catalogue import Catalogue, default_catalogue
from planning.scene import Scene, resolve_positions

GRASP_FORCE = 300.0  # N, the constraint's strength
GRIP_MARGIN = 0.02  # m the fingers open beyond the step's grip width
GRIP_Z_TOLERANCE = 0.005  # m above an object's top / below its bottom that still grips it
PLACE_TOLERANCE = 0.015  # m: a placed object further than this from its place point fails the step


@dataclass
class Arrangement:
    """The physical table: positions (table m: footprint centre x, y and bottom z) and
    which object each one stands on (None: the table; "?" when it touches nothing)."""

    positions: dict[str, tuple[float, float, float]]
    on: dict[str, str | None]


@dataclass
class ObjectCheck:
    id: str
    ok: bool
    error: float  # m, horizontal distance from the goal position
    expected_on: str | None
    actual_on: str | None
    message: str


@dataclass
class GoalReport(GoalCheck):
    """The stand-in's goal check, object by object."""

    objects: list[ObjectCheck] = field(default_factory=list)

    @property
    def max_error(self) -> float:
        return max((o.error for o in self.objects), default=0.0)

    @property
    def message(self) -> str:
        bad = [o.message for o in self.objects if not o.ok]
        if not bad:
            return f"all {len(self.objects)} objects at their goals (max error {self.max_error * 1000:.1f} mm)"
        return "; ".join(bad)


class SimDriver(Driver):
    """The PyBullet stand-in: a simulated table, objects and delta-like gripper."""

    name = "sim"

    def __init__(
        self,
        scene: Scene,
        gui: bool = False,
        catalogue: Catalogue | None = None,
        profile: RobotProfile | str | None = None,
        time_step: float = 1.0 / 240.0,
        real_time: bool | None = None,
    ) -> None:
        self.scene = scene
        self.catalogue = catalogue or default_catalogue()
        self.profile = profile if isinstance(profile, RobotProfile) else load_profile(profile)
        self.table_size = (scene.grid[0] * scene.resolution, scene.grid[1] * scene.resolution)
        self.dt = time_step
        self.real_time = gui if real_time is None else real_time
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        if self.client < 0:
            raise DriverError("PyBullet could not start" + (" a GUI (no display?)" if gui else ""))
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        p.setTimeStep(time_step, physicsClientId=self.client)
        p.setPhysicsEngineParameter(numSolverIterations=80, physicsClientId=self.client)
        self._build_table()
        self._build_gripper()
        self.bodies: dict[str, int] = {}
        self._height: dict[str, float] = {}
        self._grasp: int | None = None
        self.holding: str | None = None
        self._picked: str | None = None  # what the last step's grip took hold of
        self._stop = threading.Event()
        self._camera: SimCamera | None = None
        home = self.profile.calibration.to_table(*self.profile.motion.home)
        self.home_xyz = (self.table_size[0] / 2, self.table_size[1] / 2, min(home[2], 0.45))
        self.effector = self.home_xyz
        self.gripper_open = True
        self._move_gripper(self.effector)
        self.layout("start")

    # ------------------------------------------------------------------ world
    def _build_table(self) -> None:
        sx, sy = self.table_size
        m = 0.05
        col = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=(sx / 2 + m, sy / 2 + m, 0.02), physicsClientId=self.client
        )
        vis = p.createVisualShape(
            p.GEOM_BOX,
            halfExtents=(sx / 2 + m, sy / 2 + m, 0.02),
            rgbaColor=(0.62, 0.66, 0.6, 1),
            physicsClientId=self.client,
        )
        self.table = p.createMultiBody(
            0, col, vis, basePosition=(sx / 2, sy / 2, -0.02), physicsClientId=self.client
        )
        p.changeDynamics(
            self.table, -1, lateralFriction=1.0, restitution=0.0, physicsClientId=self.client
        )

    def _build_gripper(self) -> None:
        """Effector plate and two fingers: visual only (no collision), so the gripper
        never shoves neighbours; the grasp itself is the constraint."""
        c = self.client
        plate = p.createVisualShape(
            p.GEOM_CYLINDER,
            radius=0.04,
            length=0.015,
            rgbaColor=(0.2, 0.2, 0.22, 1),
            physicsClientId=c,
        )
        finger = p.createVisualShape(
            p.GEOM_BOX,
            halfExtents=(0.006, 0.012, 0.04),
            rgbaColor=(0.85, 0.85, 0.2, 1),
            physicsClientId=c,
        )
        self._plate = p.createMultiBody(0, -1, plate, basePosition=(0, 0, 1), physicsClientId=c)
        self._fingers = [
            p.createMultiBody(0, -1, finger, basePosition=(0, 0, 1), physicsClientId=c)
            for _ in range(2)
        ]
        self._finger_gap = 0.12

    def _move_gripper(self, xyz) -> None:
        x, y, z = xyz
        c = self.client
        p.resetBasePositionAndOrientation(
            self._plate, (x, y, z + 0.055), (0, 0, 0, 1), physicsClientId=c
        )
        g = self._finger_gap / 2 + 0.006
        for f, s in zip(self._fingers, (-1, 1), strict=True):
            p.resetBasePositionAndOrientation(
                f, (x + s * g, y, z + 0.01), (0, 0, 0, 1), physicsClientId=c
            )

    def hide_gripper(self) -> list[int]:
        """Park the gripper's visuals out of the camera's view (returns what was moved)."""
        moved = [self._plate, *self._fingers]
        for b in moved:
            p.resetBasePositionAndOrientation(
                b, (0, 0, 50.0), (0, 0, 0, 1), physicsClientId=self.client
            )
        return moved

    def show_gripper(self) -> None:
        self._move_gripper(self.effector)

    def _remove_objects(self) -> None:
        self._release()
        for b in self.bodies.values():
            p.removeBody(b, physicsClientId=self.client)
        self.bodies.clear()

    def layout(self, which: str = "start") -> None:
        """Put the scene's start (or goal) arrangement on the table and let it settle."""
        if which not in ("start", "goal"):
            raise DriverError(f"layout: expected 'start' or 'goal', got {which!r}")
        self._remove_objects()
        cells = resolve_positions(self.scene, which)
        bases = {o.id: getattr(o, which).on for o in self.scene.objects}
        z0 = bottoms(self.scene, bases, self.catalogue)
        for o in self.scene.objects:
            cls = self.catalogue.get(o.cls)
            size = (o.size[0] * self.scene.resolution, o.size[1] * self.scene.resolution)
            x, y = self.scene.cell_to_m(cells[o.id])
            self.bodies[o.id] = create_body(
                self.client, cls, size, (x, y, z0[o.id] + cls.height / 2 + 0.001)
            )
            self._height[o.id] = cls.height
        self.settle(0.6)

    def settle(self, seconds: float) -> None:
        for _ in range(int(seconds / self.dt)):
            self._tick()

    def _tick(self) -> None:
        p.stepSimulation(physicsClientId=self.client)
        if self.real_time:
            time.sleep(self.dt)

    # ------------------------------------------------------------------ Driver protocol
    def connect(self) -> None:
        if not p.isConnected(self.client):
            raise DriverError("the PyBullet stand-in has been closed")

    def home(self) -> None:
        self._stop.clear()
        self._run(
            [
                Op("release", "open gripper"),
                Op("move", "home", self.home_xyz, self.profile.motion.travel_speed),
            ],
            None,
            None,
        )

    def position(self) -> tuple[float, float, float] | None:
        return tuple(round(v, 5) for v in self.effector)

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        if p.isConnected(self.client):
            p.disconnect(self.client)

    def __enter__(self) -> SimDriver:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def check_steps(self, steps: list[Step]) -> None:
        """Same reachability check as the delta (the stand-in moves like it)."""
        check_steps(steps, self.profile)

    def gripper(self) -> Gripper:
        """Closed on the object it holds, else open (the stand-in always knows)."""
        if self.holding is not None:
            return Gripper(GripperState.CLOSED, self.holding)
        return Gripper(GripperState.OPEN)

    def release(self) -> None:
        self._release()
        self.settle(0.3)

    def execute(self, step: Step, cancel: threading.Event | None = None) -> StepReport:
        t0 = time.monotonic()
        self._stop.clear()
        if self.holding is not None:
            return StepReport(
                step.index,
                StepStatus.FAILED,
                f"still holding {self.holding!r} after a stop: call release() first",
                position=self.position(),
            )
        log: list[tuple[str, str]] = []  # (operation sent, what the simulation answered)
        self._picked = None
        try:
            self._run(step_program(step, self.profile.motion), step, cancel, log)
        except _Interrupted as exc:
            log.append(("stop", f"interrupted: {exc}"))
            return StepReport(
                step.index,
                StepStatus.INTERRUPTED,
                f"{exc}; holding {self.holding or 'nothing'}",
                time.monotonic() - t0,
                self.position(),
                log,
            )
        except DriverError as exc:
            log.append(("(last operation)", f"error: {exc}"))
            return StepReport(
                step.index, StepStatus.FAILED, str(exc), time.monotonic() - t0, self.position(), log
            )
        picked = self._picked
        if picked is None:
            return StepReport(
                step.index,
                StepStatus.FAILED,
                f"{step.object}: the step ended without a grip",
                time.monotonic() - t0,
                self.position(),
                log,
            )
        what = picked if picked == step.object else f"{picked} (the step names {step.object})"
        x, y, _ = self._pose(picked)
        err = math.dist((x, y), step.place)
        if err > PLACE_TOLERANCE:
            return StepReport(
                step.index,
                StepStatus.FAILED,
                f"picked {what}; it came to rest {err * 1000:.0f} mm from its place point",
                time.monotonic() - t0,
                self.position(),
                log,
            )
        return StepReport(
            step.index,
            StepStatus.DONE,
            f"{step.description or step.object}: picked {what}, done "
            f"({err * 1000:.1f} mm from the place point)",
            time.monotonic() - t0,
            self.position(),
            log,
        )

    # ------------------------------------------------------------------ motion
    def _check(self, cancel: threading.Event | None) -> None:
        if self._stop.is_set():
            raise _Interrupted("stopped")
        if cancel is not None and cancel.is_set():
            raise _Interrupted("cancelled")

    def _run(
        self,
        ops: list[Op],
        step: Step | None,
        cancel: threading.Event | None,
        log: list[tuple[str, str]] | None = None,
    ) -> None:
        """Run a motion program; ``log`` gets one (operation, outcome) pair per operation,
        the stand-in's counterpart of the delta's G-code exchanges."""
        for op in ops:
            self._check(cancel)
            if op.kind == "move":
                self._move_to(op.xyz, op.speed, cancel)
            elif op.kind == "wait":
                self.settle(0.05)
            elif op.kind == "grip":
                assert step is not None
                self._grip(step)
                self.settle(self.profile.gripper.dwell_ms / 1000.0)
            elif op.kind == "release":
                self._release()
                self.settle(self.profile.gripper.dwell_ms / 1000.0 if step else 0.0)
            if log is not None:
                head = op.label if op.label.startswith(op.kind) else f"{op.kind} {op.label}"
                sent = head + (
                    f" to ({op.xyz[0]:.3f}, {op.xyz[1]:.3f}, {op.xyz[2]:.3f}) at {op.speed:.2f} m/s"
                    if op.xyz is not None
                    else ""
                )
                x, y, z = self.effector
                log.append((sent, f"done at ({x:.3f}, {y:.3f}, {z:.3f})"))

    def _move_to(self, target, speed: float, cancel) -> None:
        """Straight line with a trapezoidal speed profile (the delta's acceleration)."""
        start = self.effector
        dist = math.dist(start, target)
        if dist < 1e-6:
            return
        acc = self.profile.motion.acceleration
        t_acc = speed / acc
        d_acc = 0.5 * acc * t_acc**2
        if 2 * d_acc > dist:
            t_acc = math.sqrt(dist / acc)
            d_acc, t_flat = dist / 2, 0.0
            speed = acc * t_acc
        else:
            t_flat = (dist - 2 * d_acc) / speed
        total = 2 * t_acc + t_flat
        n = max(1, int(math.ceil(total / self.dt)))
        for k in range(1, n + 1):
            t = min(total, k * self.dt)
            if t < t_acc:
                s = 0.5 * acc * t * t
            elif t < t_acc + t_flat:
                s = d_acc + speed * (t - t_acc)
            else:
                td = total - t
                s = dist - 0.5 * acc * td * td
            f = min(1.0, s / dist)
            self.effector = tuple(a + f * (b - a) for a, b in zip(start, target, strict=True))
            self._move_gripper(self.effector)
            if self._grasp is not None:
                p.changeConstraint(
                    self._grasp,
                    jointChildPivot=self.effector,
                    maxForce=GRASP_FORCE,
                    physicsClientId=self.client,
                )
            self._tick()
            self._check(cancel)
        self.effector = tuple(target)

    def _pose(self, oid: str) -> tuple[float, float, float]:
        """Footprint centre and bottom height of an object."""
        pos, _ = p.getBasePositionAndOrientation(self.bodies[oid], physicsClientId=self.client)
        return (pos[0], pos[1], pos[2] - self._height[oid] / 2)

    def _at_grip_point(self, opening: float | None) -> list[str]:
        """Objects the closing fingers would meet at the effector: footprint around the
        point, side at its height, narrow enough for the opening; widest first (the
        fingers close on the outermost one: a pot, not the apple in it)."""
        ex, ey, ez = self.effector
        found = []
        for oid in self.bodies:
            x, y, z = self._pose(oid)
            sx, sy = size_m(self.scene, oid)
            if abs(ex - x) > sx / 2 or abs(ey - y) > sy / 2:
                continue
            if not (z - GRIP_Z_TOLERANCE <= ez <= z + self._height[oid] + GRIP_Z_TOLERANCE):
                continue
            if opening is not None and min(sx, sy) > opening:
                continue  # wider than the open fingers: they are inside it
            found.append((sx * sy, z, oid))
        return [oid for _, _, oid in sorted(found, key=lambda t: (-t[0], -t[1], t[2]))]

    def _grip(self, step: Step) -> None:
        """Grip whatever is at the pick point (not the object the step names): a
        perception error has its physical consequence."""
        opening = step.grip_width + GRIP_MARGIN if step.grip_width > 0 else None
        found = self._at_grip_point(opening)
        ex, ey, ez = self.effector
        if not found:
            near = min(
                self.bodies,
                key=lambda o: math.dist(self._pose(o)[:2], (ex, ey)),
                default=None,
            )
            hint = ""
            if near is not None:
                nx, ny, nz = self._pose(near)
                hint = f"; nearest is {near} at ({nx:.3f}, {ny:.3f}), bottom {nz:.3f} m"
            raise DriverError(
                f"grip for {step.object}: nothing to grasp at ({ex:.3f}, {ey:.3f}, {ez:.3f}) m"
                + hint
            )
        picked = found[0]
        body = self.bodies[picked]
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
        inv_pos, inv_orn = p.invertTransform(pos, orn)
        local, _ = p.multiplyTransforms(inv_pos, inv_orn, self.effector, (0, 0, 0, 1))
        self._grasp = p.createConstraint(
            body,
            -1,
            -1,
            -1,
            p.JOINT_FIXED,
            (0, 0, 0),
            local,
            self.effector,
            childFrameOrientation=orn,
            physicsClientId=self.client,
        )
        p.changeConstraint(self._grasp, maxForce=GRASP_FORCE, physicsClientId=self.client)
        self.holding = picked
        self._picked = picked
        self._finger_gap = step.grip_width or 0.05
        self._move_gripper(self.effector)

    def _release(self) -> None:
        if self._grasp is not None:
            p.removeConstraint(self._grasp, physicsClientId=self.client)
        self._grasp = None
        self.holding = None
        self._finger_gap = 0.12

    # ------------------------------------------------------------------ read-back
    def read_arrangement(self) -> Arrangement:
        """Positions and support relations from the physics: an object stands on the
        body that pushes it up hardest (contact normal pointing up)."""
        ids = {b: oid for oid, b in self.bodies.items()}
        positions, on = {}, {}
        for oid, body in self.bodies.items():
            positions[oid] = tuple(round(v, 5) for v in self._pose(oid))
            push: dict[int, float] = {}
            for c in p.getContactPoints(bodyA=body, physicsClientId=self.client):
                other, normal_on_b, force = c[2], c[7], c[9]
                if other == body:
                    continue
                if normal_on_b[2] > 0.5:  # B is below A, pushing it up
                    push[other] = push.get(other, 0.0) + force
            if not push:
                on[oid] = "?" if self.holding != oid else None
                continue
            best = max(push, key=push.get)
            on[oid] = ids.get(best) if best != self.table else None
        return Arrangement(positions, on)

    def check_goal(self, scene: Scene | None = None, tolerance: float = 0.01) -> GoalReport:
        """The table against ``scene``'s goal (default: the stand-in's own task, the true
        goal) by class, position and stacking, not by id: each goal object is matched
        to a body of its class (nearest pairs first), then needs that body within
        ``tolerance`` of its goal position (stacked objects: their stack's) standing on
        the body matched to its goal base. Two identical forks swapped still count as
        reached; a missing or extra object does not."""
        scene = scene or self.scene
        arr = self.read_arrangement()
        goal = resolve_positions(scene, "goal")
        goal_xy = {o.id: scene.cell_to_m(goal[o.id]) for o in scene.objects}
        body_cls = {oid: self.scene.obj(oid).cls for oid in self.bodies}
        match: dict[str, str] = {}  # goal id -> stand-in object id
        for cls in sorted({o.cls for o in scene.objects}):
            pairs = sorted(
                (math.dist(goal_xy[o.id], arr.positions[b][:2]), o.id, b)
                for o in scene.objects
                if o.cls == cls
                for b in body_cls
                if body_cls[b] == cls
            )
            for _, gid, b in pairs:
                if gid not in match and b not in match.values():
                    match[gid] = b
        named = {b: gid for gid, b in match.items()}
        checks = []
        for o in scene.objects:
            b = match.get(o.id)
            if b is None:
                msg = f"{o.id}: no {o.cls} on the stand-in is left for it"
                checks.append(ObjectCheck(o.id, False, math.inf, o.goal.on, None, msg))
                continue
            x, y, _ = arr.positions[b]
            err = math.dist((x, y), goal_xy[o.id])
            below = arr.on[b]
            got = named.get(below, below) if below is not None else None
            want_below = match.get(o.goal.on) if o.goal.on is not None else None
            ok = err <= tolerance and below == want_below and below != "?"
            if o.goal.on is not None and want_below is None:
                ok = False
            where = f"on {got}" if got else "on the table"
            want = f"on {o.goal.on}" if o.goal.on else "on the table"
            alias = "" if b == o.id else f" (the stand-in's {b})"
            msg = f"{o.id}{alias}: {err * 1000:.1f} mm from its goal, {where}"
            if not ok:
                msg += f" (wanted within {tolerance * 1000:.0f} mm, {want})"
            checks.append(ObjectCheck(o.id, ok, err, o.goal.on, got, msg))
        for b in sorted(set(self.bodies) - set(match.values())):
            x, y, _ = arr.positions[b]
            msg = f"{b}: a {body_cls[b]} at ({x:.3f}, {y:.3f}) that the goal does not have"
            checks.append(ObjectCheck(b, False, math.inf, None, arr.on[b], msg))
        return GoalReport(ok=all(c.ok for c in checks), objects=checks)

    # ------------------------------------------------------------------ camera
    @property
    def camera(self) -> SimCamera:
        """The overhead camera (``driver.camera.grab()``; ``driver.camera()`` works too)."""
        if self._camera is None:
            self._camera = SimCamera(self)
        return self._camera


class _Interrupted(Exception):
    pass

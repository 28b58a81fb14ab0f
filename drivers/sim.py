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

import pybullet as p

from drivers.base import (
    Driver,
    DriverError,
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
from drivers.sim_goal import Arrangement, GoalReport, check_goal, read_arrangement
from drivers.sim_motion import (
    GRIP_MARGIN,
    Xyz,
    at_grip_point,
    attach,
    follow,
    square_in_jaws,
    trapezoid,
)
from drivers.sim_world import OPEN_GAP, GripperVisual, RestWatch, build_table
from drivers.workspace import check_steps
from planning.catalogue import Catalogue, default_catalogue
from planning.scene import Scene, resolve_positions

PLACE_TOLERANCE = 0.015  # m: a placed object further than this from its place point fails

__all__ = ["PLACE_TOLERANCE", "Arrangement", "GoalReport", "SimDriver"]


class SimDriver(Driver):
    """The PyBullet stand-in: a simulated table, objects and delta-like gripper."""

    name = "sim"
    profile: RobotProfile  # always loaded (the bundled one by default)
    default_time_step: float = 1.0 / 240.0  # s per physics tick when the caller names none

    def __init__(
        self,
        scene: Scene,
        gui: bool = False,
        catalogue: Catalogue | None = None,
        profile: RobotProfile | str | None = None,
        time_step: float | None = None,
        real_time: bool | None = None,
    ) -> None:
        self.scene = scene
        self.catalogue = catalogue or default_catalogue()
        self.profile = profile if isinstance(profile, RobotProfile) else load_profile(profile)
        self.table_size = (scene.grid[0] * scene.resolution, scene.grid[1] * scene.resolution)
        time_step = time_step or self.default_time_step
        self.dt = time_step
        self.real_time = gui if real_time is None else real_time
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        if self.client < 0:
            raise DriverError("PyBullet could not start" + (" a GUI (no display?)" if gui else ""))
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        p.setTimeStep(time_step, physicsClientId=self.client)
        p.setPhysicsEngineParameter(numSolverIterations=80, physicsClientId=self.client)
        self._build_table()
        self._gripper = GripperVisual(self.client)
        self.bodies: dict[str, int] = {}
        self._height: dict[str, float] = {}
        self._grasp: int | None = None
        self.holding: str | None = None
        self._picked: str | None = None  # what the last step's grip took hold of
        self._stop = threading.Event()
        self._camera: SimCamera | None = None
        self._rest = RestWatch(self.client)  # at rest and nothing held: ticks skip physics
        home = self.profile.calibration.to_table(*self.profile.motion.home)
        self.home_xyz: Xyz = (self.table_size[0] / 2, self.table_size[1] / 2, min(home[2], 0.45))
        self.effector: Xyz = self.home_xyz
        self.gripper_open = True
        self._move_gripper(self.effector)
        self.layout("start")

    # ------------------------------------------------------------------ world

    def _build_table(self) -> None:
        """Sets ``self.table``, the table body. A subclass may dress it differently (the
        pipeline benchmark's staged stand-in gives it the renderer's colour and a skirt
        beyond its edge, so that a view never sees past it)."""
        self.table = build_table(self.client, self.table_size)

    def _move_gripper(self, xyz: Xyz) -> None:
        self._gripper.move(xyz)

    def hide_gripper(self) -> list[int]:
        """Park the gripper's visuals out of the camera's view (returns what was moved)."""
        return self._gripper.hide()

    def show_gripper(self) -> None:
        self._move_gripper(self.effector)

    def _remove_objects(self) -> None:
        self._release()
        self._rest.disturb()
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
        """Let the physics run for ``seconds``, or less once every body has come to rest
        (it always looks again first, so bodies moved from outside do settle)."""
        self._rest.disturb()
        for _ in range(int(seconds / self.dt)):
            if self._rest.resting and not self.real_time:
                return
            self._tick()

    def _tick(self) -> None:
        """One physics tick; skipped while nothing is held and the world is at rest (an
        empty move then costs no solver time; a grip or release wakes it)."""
        if not self._rest.resting or self._grasp is not None:
            p.stepSimulation(physicsClientId=self.client)
            if self._grasp is None:
                self._rest.ticked(self.bodies.values())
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
        x, y, z = self.effector
        return (round(x, 5), round(y, 5), round(z, 5))

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        if p.isConnected(self.client):
            p.disconnect(self.client)

    def __enter__(self) -> SimDriver:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def true_scene(self) -> Scene:
        """The task the stand-in lays out: its ground truth (the oracle's)."""
        return self.scene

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
                self._move_to(op.target, op.speed, cancel)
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

    def _move_to(self, target: Xyz, speed: float, cancel: threading.Event | None) -> None:
        """Straight line with a trapezoidal speed profile (the delta's acceleration)."""
        acc = self.profile.motion.acceleration
        moved = False
        for xyz in trapezoid(self.effector, target, speed, acc, self.dt):
            moved = True
            self.effector = xyz
            self._move_gripper(self.effector)
            if self._grasp is not None:
                follow(self.client, self._grasp, self.effector)
            self._tick()
            self._check(cancel)
        if moved:
            self.effector = target

    def _pose(self, oid: str) -> tuple[float, float, float]:
        """Footprint centre and bottom height of an object."""
        pos, _ = p.getBasePositionAndOrientation(self.bodies[oid], physicsClientId=self.client)
        return (pos[0], pos[1], pos[2] - self._height[oid] / 2)

    def _at_grip_point(self, opening: float | None) -> list[str]:
        """Objects the closing fingers would meet at the effector, widest first."""
        poses = {oid: self._pose(oid) for oid in self.bodies}
        sizes = {oid: size_m(self.scene, oid) for oid in self.bodies}
        return at_grip_point(self.effector, poses, sizes, self._height, opening)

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
        arr = self.read_arrangement()
        if arr.on.get(picked) is None:  # inside a cup, the cup's wall holds it as it is
            riders = [self.bodies[o] for o in arr.riders(picked)]
            size = size_m(self.scene, picked)
            square_in_jaws(self.client, self.bodies[picked], riders, self.effector, size)
        self._grasp = attach(self.client, self.bodies[picked], self.effector)
        self._rest.disturb()
        self.holding = picked
        self._picked = picked
        self._gripper.gap = step.grip_width or 0.05
        self._move_gripper(self.effector)

    def _release(self) -> None:
        if self._grasp is not None:
            p.removeConstraint(self._grasp, physicsClientId=self.client)
            self._rest.disturb()
        self._grasp = None
        self.holding = None
        self._gripper.gap = OPEN_GAP

    # ------------------------------------------------------------------ read-back
    def read_arrangement(self) -> Arrangement:
        """Positions and support relations from the physics (``drivers.sim_goal``)."""
        poses = {oid: self._pose(oid) for oid in self.bodies}
        return read_arrangement(self.client, self.bodies, self.table, poses, self.holding)

    def check_goal(self, scene: Scene | None = None, tolerance: float = 0.01) -> GoalReport:
        """The table against ``scene``'s goal (default: the stand-in's own task, the true
        goal) by class, position and stacking, not by id (``drivers.sim_goal.check_goal``)."""
        body_cls = {oid: self.scene.obj(oid).cls for oid in self.bodies}
        return check_goal(self.read_arrangement(), scene or self.scene, body_cls, tolerance)

    # ------------------------------------------------------------------ camera
    @property
    def camera(self) -> SimCamera:
        """The overhead camera (``driver.camera.grab()``; ``driver.camera()`` works too)."""
        if self._camera is None:
            self._camera = SimCamera(self)
        return self._camera


class _Interrupted(Exception):
    pass

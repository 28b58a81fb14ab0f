"""What the stand-in's jaws and solids do to flush packing: a gripped object is turned
square and centred across the jaws, and an object lowered flush against another does
not catch on it (collision shapes inside the footprint)."""

from __future__ import annotations

import math

import pybullet as p

from drivers.base import StepStatus
from drivers.sim import SimDriver
from drivers.steps import plan_to_steps
from planning.plan import Action
from planning.scene import Placement, Scene, SceneObject


def _yaw(drv: SimDriver, oid: str) -> float:
    _, orn = p.getBasePositionAndOrientation(drv.bodies[oid], physicsClientId=drv.client)
    return math.degrees(p.getEulerFromQuaternion(orn)[2])


def _tilt(drv: SimDriver, oid: str) -> float:
    _, orn = p.getBasePositionAndOrientation(drv.bodies[oid], physicsClientId=drv.client)
    roll, pitch, _ = p.getEulerFromQuaternion(orn)
    return math.degrees(max(abs(roll), abs(pitch)))


def test_a_turned_box_gripped_off_centre_is_placed_square_on_its_point() -> None:
    box = SceneObject("box-1", "box", (23, 23), Placement(at=(30, 50)), Placement(at=(70, 50)))
    scene = Scene("jaws", (100, 100), (box,))
    with SimDriver(scene) as drv:
        body = drv.bodies["box-1"]
        pos, _ = p.getBasePositionAndOrientation(body, physicsClientId=drv.client)
        turned = p.getQuaternionFromEuler((0, 0, math.radians(4.0)))
        # 8 mm off across the jaws (x for a square footprint), turned by 4 degrees
        moved = (pos[0] + 0.008, pos[1], pos[2])
        p.resetBasePositionAndOrientation(body, moved, turned, physicsClientId=drv.client)
        drv.settle(0.3)
        (step,) = plan_to_steps(scene, [Action("move", "box-1", to=(70, 50))], speed=0.3)
        rep = drv.execute(step)
        assert rep.status is StepStatus.DONE, rep.message
        x, y, _ = drv._pose("box-1")
        assert abs(_yaw(drv, "box-1")) < 0.5
        assert math.dist((x, y), (0.70, 0.50)) < 0.002


def test_a_pot_lowered_flush_against_another_stands_level() -> None:
    """Two pots of 21 cm whose footprints touch (the planner packs them so): the second
    one is let down beside the first. With solids as wide as the footprint
    (``sim_bodies.COLLISION_INSET = 0``) it caught on the first one's handle and stood
    35 degrees askew (pipeline task 24 of seed 12)."""
    pots = (
        SceneObject("pot-1", "pot", (21, 21), Placement(at=(35, 64)), Placement(at=(35, 64))),
        SceneObject("pot-2", "pot", (21, 21), Placement(at=(71, 36)), Placement(at=(36, 43))),
        SceneObject("pear-1", "pear", (7, 7), Placement(on="pot-2"), Placement(on="pot-2")),
    )
    scene = Scene("flush", (100, 100), pots)
    with SimDriver(scene) as drv:
        for oid in ("pot-1", "pot-2"):  # handles towards each other, as in that task
            pos, _ = p.getBasePositionAndOrientation(drv.bodies[oid], physicsClientId=drv.client)
            turned = p.getQuaternionFromEuler((0, 0, math.pi / 2))
            p.resetBasePositionAndOrientation(
                drv.bodies[oid], pos, turned, physicsClientId=drv.client
            )
        drv.settle(0.3)
        (step,) = plan_to_steps(scene, [Action("move", "pot-2", to=(36, 43))], speed=0.3)
        rep = drv.execute(step)
        drv.settle(0.5)
        assert rep.status is StepStatus.DONE, rep.message
        assert _tilt(drv, "pot-2") < 1.0
        assert drv.check_goal().ok

"""The PyBullet stand-in (DIRECT mode): layout, physical pick-and-place with stacks
riding on their base, read-back, goal check, camera."""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import numpy as np
import pytest

from drivers.base import StepStatus
from drivers.scenegen import buffer_task, buffer_tasks
from drivers.sim import SimDriver
from drivers.sim_bodies import hex_rgba
from drivers.steps import plan_to_steps
from planning.catalogue import default_catalogue
from planning.scene import Placement, Scene, SceneObject
from tools.sim_check import run_on_sim


@pytest.fixture(scope="module")
def task():
    # a short task whose start already holds a stack (spoon in a mug) and whose plan
    # builds a buffer, carries it and takes it apart
    for t in buffer_tasks(30, 0):
        f = t.features
        if f["start stacks"] and f["carried moves"] and f["unstacks"] and len(t.actions) <= 5:
            return t
    raise AssertionError("no suitable generated task")


def test_layout_reads_back_the_start_arrangement(task):
    with SimDriver(task.scene) as drv:
        arr = drv.read_arrangement()
        for o in task.scene.objects:
            assert arr.on[o.id] == o.start.on, o.id
            if o.start.on is None:
                x, y = task.scene.cell_to_m(o.start.at)
                assert np.hypot(arr.positions[o.id][0] - x, arr.positions[o.id][1] - y) < 0.002
        assert not drv.check_goal().ok  # the start is not the goal


def test_plan_with_buffers_reaches_the_goal_physically(task):
    run = run_on_sim(task.scene, task.actions)
    assert run.stacks >= 1 and run.carried >= 1 and run.unstacks >= 1
    assert run.ok, (run.step_failures, run.goal.message)
    assert run.goal.max_error <= 0.01


def test_goal_check_catches_a_wrong_stack_and_a_wrong_position(task):
    scene = task.scene
    with SimDriver(scene) as drv:
        drv.layout("goal")
        assert drv.check_goal().ok
        # nudge one object 3 cm: the check must name it and the error
        oid = next(
            o.id
            for o in scene.objects
            if o.goal.on is None and not any(x.goal.on == o.id for x in scene.objects)
        )
        import pybullet as p

        body = drv.bodies[oid]
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=drv.client)
        p.resetBasePositionAndOrientation(
            body, (pos[0] + 0.03, pos[1], pos[2]), orn, physicsClientId=drv.client
        )
        drv.settle(0.2)
        rep = drv.check_goal()
        bad = [c for c in rep.objects if not c.ok]
        assert [c.id for c in bad] == [oid] and 0.025 < bad[0].error < 0.035
        assert oid in rep.message


def test_stop_from_another_thread_interrupts_and_reports_what_is_held():
    t = buffer_task(3)
    steps = plan_to_steps(t.scene, t.actions)
    with SimDriver(t.scene, real_time=True) as drv:
        drv.home()
        timer = threading.Timer(0.8, drv.stop)
        timer.start()
        t0 = time.monotonic()
        rep = drv.execute(steps[0])
        timer.join()
        assert rep.status is StepStatus.INTERRUPTED
        assert time.monotonic() - t0 < 2.0
        assert "holding" in rep.message
        nxt = drv.execute(steps[1]) if drv.holding else None
        if nxt is not None:
            assert nxt.status is StepStatus.FAILED and "release" in nxt.message


def test_grip_where_nothing_is_fails_clearly(task):
    steps = plan_to_steps(task.scene, task.actions)
    wrong = replace(steps[0], pick=(steps[0].pick[0] + 0.2, steps[0].pick[1]))
    with SimDriver(task.scene) as drv:
        rep = drv.execute(wrong)
        assert rep.status is StepStatus.FAILED and "nothing to grasp" in rep.message


def _camera_scene() -> Scene:
    objs = [
        ("box-1", "box", (23, 23), (30, 30)),
        ("apple-1", "apple", (7, 7), (70, 30)),
        ("mug-1", "mug", (9, 9), (70, 70)),
        ("bowl-1", "bowl", (15, 15), (30, 70)),
    ]
    return Scene(
        "camera",
        (100, 100),
        tuple(SceneObject(i, c, s, Placement(at=a), Placement(at=a)) for i, c, s, a in objs),
    )


def test_camera_renders_objects_where_they_are_in_catalogue_colours():
    cat = default_catalogue()
    scene = _camera_scene()
    with SimDriver(scene) as drv:
        img = drv.camera.grab()
        assert img.dtype == np.uint8 and img.shape == (drv.camera.height, drv.camera.width, 3)
        assert drv.camera() is drv.camera
        dets = {d.id: d for d in drv.camera.detections()}
        assert set(dets) == set(scene.ids)
        table_px = img[5, 5].astype(float)
        for oid, d in dets.items():
            x0, y0, x1, y1 = d.box_px
            u, v = drv.camera.project([(d.table_xy[0], d.table_xy[1], 0.0)])[0]
            assert x0 < u < x1 and y0 < v < y1
            assert d.cls == scene.obj(oid).cls

        def at(oid, dx=0.0):
            x, y = dets[oid].table_xy
            u, v = drv.camera.project([(x + dx, y, cat.get(dets[oid].cls).height)])[0]
            return img[int(v) - 2 : int(v) + 3, int(u) - 2 : int(u) + 3].reshape(-1, 3).mean(axis=0)

        box = at("box-1")
        want = np.array(hex_rgba(cat.get("box").colour)[:3][::-1]) * 255  # BGR
        assert np.abs(box - want).max() < 60 and np.abs(box - table_px).max() > 20
        b, g, r = at("apple-1")
        assert r > 1.5 * g and r > 1.5 * b  # the red apple
        b, g, r = at("mug-1", dx=0.04)  # the blue mug's wall
        assert b > r and b > g
        # pixel -> table on the table plane inverts the projection
        u, v = drv.camera.project([(0.2, 0.8, 0.0)])[0]
        assert np.allclose(drv.camera.pixel_to_table(u, v), (0.2, 0.8), atol=1e-6)

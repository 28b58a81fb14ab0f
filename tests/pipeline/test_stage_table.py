"""The staged stand-in's table is the renderer's (its colour, a skirt beyond the edge):
a driver refactor once built the plain table instead, and every benchmark photo changed."""

from __future__ import annotations

import pybullet as p

from dbrp_console.pipeline.stage import TABLE_SKIRT, stage_task
from dbrp_console.pipeline.tasks import TaskSpec, draw_task_scene, task_seed
from drivers.render import KitchenRenderer, variation
from drivers.sim_bodies import hex_rgba


def test_the_staged_table_has_the_look_colour_and_a_skirt():
    renderer = KitchenRenderer(64, 64)
    spec = TaskSpec(3, 0, 3)
    staged = stage_task(
        lambda a: draw_task_scene(spec, a, renderer.catalogue),
        lambda a: task_seed(3, 0, a),
        renderer,
        variation("none"),
    )
    try:
        sim = staged.sim
        colour = p.getVisualShapeData(sim.table, physicsClientId=sim.client)[0][7]
        want = hex_rgba(staged.look.table_colour)
        assert all(abs(a - b) < 1e-3 for a, b in zip(colour, want))
        lo, hi = p.getAABB(sim.table, physicsClientId=sim.client)
        assert lo[0] < -TABLE_SKIRT + 0.01 and hi[1] > sim.table_size[1] + TABLE_SKIRT - 0.01
    finally:
        staged.close()

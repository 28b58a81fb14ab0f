"""The benchmark with the shipped perception weights: two tasks of five objects from
two images each, no human correction, and the single-view reading the closed loop uses."""

from __future__ import annotations

import pytest

from vision.weights import DEFAULT_WEIGHTS

pytestmark = pytest.mark.skipif(
    not DEFAULT_WEIGHTS.exists(),
    reason=f"no trained perception weights on this branch yet ({DEFAULT_WEIGHTS.name} "
    "under vision/weights/): the end-to-end run with perception needs them",
)


def test_two_tasks_of_five_objects_with_the_shipped_weights(tmp_path):
    from dbrp_console.pipeline.artifacts import load_rows
    from dbrp_console.pipeline.bench import run_pipeline
    from tests.pipeline.helpers import small_options

    out = tmp_path / "run"
    s = run_pipeline(out, small_options(), 2, workers=0)
    rows = load_rows(out / "tasks.jsonl")
    assert s.ran == 2
    for r in rows:
        assert r["solved"], (r["cause"], r["goal"])
        assert r["cost_executed"] == pytest.approx(r["cost_planned"], abs=1e-6)


def test_single_view_reads_the_table_the_believed_start_describes():
    from dbrp_console.pipeline.eyes import VisionEyes
    from dbrp_console.pipeline.stage import stage_task
    from dbrp_console.pipeline.tasks import TaskSpec, draw_task_scene, task_seed
    from dbrp_console.pipeline.verify import believed_after, compare, seen_table
    from drivers.render import KitchenRenderer, variation

    spec = TaskSpec(0, 0, 5)
    with KitchenRenderer() as r:
        staged = stage_task(
            lambda a: draw_task_scene(spec, a), lambda a: task_seed(0, 0, a), r, variation("none")
        )
        try:
            eyes = VisionEyes.load()
            seen = eyes.view(staged.images["initial"], staged.rigs["initial"].camera)
            assert len(seen) == 5
            assert compare(seen_table(seen), believed_after(staged.scene, [], 0)) == []
        finally:
            staged.close()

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


def test_an_over_exposed_pair_is_read_through_the_tone_curve():
    """Task 18 of the 5-object jitter run (seed 12): the strongest light of the jitter
    clips 98-99 % of both images' pixels. Read as they are, the white paper cup and the
    spoon on it are found in the target image only, so the pair drops them; read through
    ``vision.exposure.compensated`` all five objects are found, where they are."""
    import math

    from dbrp_console.pipeline.eyes import VisionEyes
    from dbrp_console.pipeline.stage import stage_task
    from dbrp_console.pipeline.tasks import TaskSpec, draw_task_scene, task_seed
    from drivers.render import KitchenRenderer, variation
    from planning.scene import resolve_positions

    spec = TaskSpec(12, 18, 5, "both")
    with KitchenRenderer() as r:
        staged = stage_task(
            lambda a: draw_task_scene(spec, a, r.catalogue),
            lambda a: task_seed(12, 18, a),
            r,
            variation("both"),
        )
        try:
            eyes = VisionEyes.load()
            ps = eyes.pair(
                staged.images["initial"],
                staged.images["target"],
                staged.rigs["initial"].camera,
                staged.rigs["target"].camera,
            )
        finally:
            staged.close()
    assert [w.split(" (")[0] for w in ps.warnings] == [
        "initial image: over-exposed",
        "target image: over-exposed",
    ]
    truth = staged.scene
    assert sorted(o.cls for o in ps.objects) == sorted(o.cls for o in truth.objects)
    start = resolve_positions(truth, "start")
    cup = next(o for o in ps.objects if o.cls == "paper-cup")
    true_cup = truth.cell_to_m(start["paper-cup-1"])
    assert math.dist(cup.initial.scene_xy, true_cup) < 0.01


def _off_goal_eyes():
    """The shipped perception, except that its first pair reading puts the goal of one
    object that moves on the table 1.2 cm off, as a half-hidden knife's reading does."""
    from dataclasses import replace

    from dbrp_console.pipeline.eyes import VisionEyes

    class OffGoalEyes(VisionEyes):
        moved: str | None = None

        def pair(self, initial, target, camera_initial, camera_target):
            got = super().pair(initial, target, camera_initial, camera_target)
            if self.moved is not None:
                return got
            bases = {o.target.on for o in got.objects}
            o = next(
                o
                for o in got.objects
                if o.target.on is None and o.initial.on is None and o.id not in bases
            )
            x, y = o.target.xy
            view = replace(o.target, xy=(x + 0.012, y), scene_xy=(x + 0.012, y))
            got.objects = [replace(p, target=view) if p is o else p for p in got.objects]
            self.moved = o.id
            return got

    return OffGoalEyes(VisionEyes.load().perceiver)


@pytest.mark.parametrize("settle", [False, True])
def test_a_goal_read_off_is_set_right_by_the_settle_pass_and_only_by_it(settle):
    from dbrp_console.pipeline.runner import TaskTrace, run_task
    from drivers.render import KitchenRenderer
    from tests.pipeline.helpers import small_options

    eyes = _off_goal_eyes()
    trace = TaskTrace()
    opts = small_options(verify_steps=True, settle=settle)
    with KitchenRenderer() as r:
        try:
            row = run_task(0, opts, eyes, r, trace)
        finally:
            if trace.staged is not None:
                trace.staged.close()
    if not settle:  # the plan set it where the reading said: 1.2 cm off, and missed
        assert not row["solved"]  # the goal check names true ids: the class is the same
        assert row["goal"].startswith(eyes.moved.rsplit("-", 1)[0])
        assert "settle" not in row
        return
    assert row["solved"], row["goal"]
    acted = [m for m in row["settle"] if m["acted"]]
    assert [m["object"] for m in acted] == [eyes.moved]
    assert acted[0]["shift_cm"][0] == pytest.approx(1.2, abs=0.3)
    assert row["settle_actions"] == 1 and row["settle_cost"] > 0
    # refereed and logged as the plan's steps are (steps.json, the recording)
    (logged,) = [e for e in trace.step_log if e["segment"] == "settle"]
    assert logged["status"] == "done" and logged["faults"] == []
    assert logged["step"] == row["actions_executed"] + 1
    (truth,) = row["settle_truth"]  # to report only: 1.2 cm off before, near its goal after
    assert truth["before_cm"] == pytest.approx(1.2, abs=0.3) and truth["after_cm"] < 0.4
    # the look after the move finds it where the target image shows it
    last = [m for m in row["settle"] if m["object"] == eyes.moved][-1]
    assert not last["acted"] and abs(last["shift_cm"][0]) < 0.3

"""The report from run folders: solved beside the paper, open and closed loop side by
side, the failure table and a contact sheet of the failed tasks."""

from __future__ import annotations

import json

import cv2
import numpy as np

from dbrp_console.pipeline.artifacts import task_dir
from dbrp_console.pipeline.report import CAPTION_LINES, FONT, caption, wrap, write_report


def _run(folder, closed: bool, rows: list[dict], replans: int = 1, settle: bool = False) -> None:
    opts = {
        "settle": settle,
        "objects": 5,
        "jitter": "both",
        "seed": 3,
        "perception": "vision",
        "verify_steps": closed,
        "auto_replan": replans if closed else 0,
    }
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(
        json.dumps({"format": "dbrp-pipeline-run/1", "options": opts, "sha256": "ab" * 32})
    )
    (folder / "tasks.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    for r in rows:
        d = task_dir(folder, r["index"])
        d.mkdir(parents=True)
        for name in ("initial", "target", "final"):
            cv2.imwrite(str(d / f"{name}.png"), np.full((64, 64, 3), 90, np.uint8))


def _row(index: int, solved: bool, executed: int, cause=None, replans: int = 0) -> dict:
    return {
        "index": index,
        "name": f"task-{index:04d}",
        "solved": solved,
        "actions_planned": 4,
        "actions_executed": executed,
        "cost_planned": 3.0,
        "cost_executed": 3.0 if solved and not replans else 2.0,
        "cost_true": 2.9,
        "perception_ok": cause is None,
        "replans": replans,
        "cause": cause,
        "execution_faults": [],
        "silent": False,
        "goal": "g",
        "stopped": None,
        "seconds": {"stage": 1.0, "perceive": 0.2, "plan": 1.0, "execute": 5.0},
    }


def test_report_tables_and_contact_sheet(tmp_path):
    miss = {"stage": "perception", "kind": "count", "message": "missed mug-1 (at (0.2, 0.3))"}
    washed = {"perception_warnings": ["initial image: over-exposed (99% of its pixels ...)"]}
    _run(tmp_path / "open", False, [_row(0, True, 4), _row(1, False, 4, miss) | washed])
    mended = _row(1, True, 6, None, replans=1) | {
        "mended": ["task-0001-replan1: spoon-1 and basket-1 overlapped by 1 cell(s) along x"]
    }
    _run(tmp_path / "closed", True, [_row(0, True, 4) | {"mended": []}, mended])
    path = write_report([tmp_path / "open", tmp_path / "closed"], tmp_path / "docs", "dbrp ...")
    text = path.read_text()
    assert "| 5 objects, jitter both, vision, open loop | `abababab" in text
    assert "**1/2**" in text and "**2/2**" in text and "18/20 real tasks" in text
    # open and closed loop side by side: 1/2 vs 2/2, one extra action per task on average
    assert (
        "| 5 objects, jitter both, seed 3: 2 tasks (auto-replan 1) | 1/2 | 2/2 | 1.00 | 1 |" in text
    )
    assert "| task-0001 | perception: count | missed mug-1" in text
    assert "(at (0.2, 0.3)); perception warned: initial image: over-exposed (99% of" in text
    sheet = tmp_path / "docs" / "contact-5-both-s3-open-vision.png"
    img = cv2.imread(str(sheet))
    assert img is not None and img.shape[1] == 3 * 200  # initial, target, final
    assert caption(_row(1, False, 4, miss) | washed) == (
        "perception: count: missed mug-1 (at (0.2, 0.3)) | perception warned: "
        "initial image: over-exposed (99% of its pixels ...)"
    )
    assert caption(_row(1, False, 4, miss)).endswith("(at (0.2, 0.3))")
    # executed = planned counts solved tasks without a replan
    assert "| 1/1 |" in text
    # the tasks whose readings were mended, and rows from before the runner said so
    assert (
        "| 5 objects, jitter both, vision, closed loop (auto-replan 1) | 0 | 0 | task-0001 |"
        in text
    )
    assert "| 5 objects, jitter both, vision, open loop | 0 | 0 | not recorded |" in text


def test_a_long_cause_is_wrapped_to_the_sheet_not_cut_off():
    text = "perception: count: perceived 6 objects, the table has 5; extra spoon-2 (on bowl-1) " * 2
    lines = wrap(text, 588)
    assert 1 < len(lines) <= CAPTION_LINES
    assert all(cv2.getTextSize(s, FONT, 0.42, 1)[0][0] <= 588 for s in lines)
    assert " ".join(lines).split() == text.split()  # every word, none lost
    long = wrap("x" * 400 + " tail " * 200, 588)
    assert len(long) == CAPTION_LINES and long[-1].endswith("...")


def test_the_bound_on_each_true_scene_is_reported_and_cached(tmp_path):
    from planning.bound_groups import bound_over_assignments
    from planning.scene_io import save_scene
    from tests.pipeline.helpers import task_scene

    _run(tmp_path / "open", False, [_row(0, True, 4), _row(1, True, 4)])
    scenes = [task_scene(0, k) for k in (0, 1)]
    for k, sc in enumerate(scenes):
        save_scene(sc, task_dir(tmp_path / "open", k) / "scene.json")
    bounds = [bound_over_assignments(sc, "ds").value for sc in scenes]
    assert all(0 < b < 1e9 for b in bounds)
    text = write_report([tmp_path / "open"], tmp_path / "docs").read_text()
    mean = sum(bounds) / 2
    ratio_true = sum(b / 2.9 for b in bounds) / 2
    ratio_exec = sum(b / 3.0 for b in bounds) / 2
    assert f"| 2.900 | {mean:.3f} | {ratio_true:.3f}, {ratio_exec:.3f} |" in text
    cached = (tmp_path / "open" / "bounds.jsonl").read_text().splitlines()
    assert [json.loads(x)["scene"] for x in cached] == [
        "tasks/0000/scene.json",
        "tasks/0001/scene.json",
    ]
    # a second report reads the cache and computes nothing again
    write_report([tmp_path / "open"], tmp_path / "docs")
    assert len((tmp_path / "open" / "bounds.jsonl").read_text().splitlines()) == 2


def test_two_closed_loop_runs_of_the_same_tasks_each_get_a_row_beside_the_open_loop(tmp_path):
    miss = {"stage": "perception", "kind": "count", "message": "missed mug-1"}
    _run(tmp_path / "open", False, [_row(0, True, 4), _row(1, False, 4, miss)])
    _run(tmp_path / "c1", True, [_row(0, True, 4), _row(1, False, 5, miss, replans=1)])
    _run(tmp_path / "c2", True, [_row(0, False, 3, miss), _row(1, True, 6, None, replans=2)], 2)
    text = write_report(
        [tmp_path / "open", tmp_path / "c1", tmp_path / "c2"], tmp_path / "docs"
    ).read_text()
    assert "| 5 objects, jitter both, seed 3: 2 tasks (auto-replan 1) | 1/2 | 1/2 | 0.50 |" in text
    assert "| 5 objects, jitter both, seed 3: 2 tasks (auto-replan 2) | 1/2 | 1/2 | 0.50 |" in text
    # a contact sheet each, named by seed and replans: neither closed run's overwrites
    # the other's (both failed a task, each a different one)
    sheets = {
        name: cv2.imread(str(tmp_path / "docs" / f"contact-5-both-s3-{name}-vision.png"))
        for name in ("open", "closed1", "closed2")
    }
    assert all(img is not None for img in sheets.values())
    assert "![](contact-5-both-s3-closed2-vision.png)" in text


def test_the_settle_pass_gets_its_own_table_and_contact_sheet(tmp_path):
    knife = {"object": "knife-1", "look": 1, "shift_cm": [-1.02, -1.04], "score": 0.93}
    off = {"stage": "perception", "kind": "position", "message": "knife-1 1.4 cm off"}
    settled = _row(0, True, 4) | {
        "settle": [knife | {"acted": True, "status": "done"},
                   {"object": "pot-1", "look": 1, "shift_cm": [0.01, 0.08], "score": 0.9,
                    "acted": False, "status": ""},
                   {"object": "fork-1", "look": 1, "shift_cm": None, "score": None,
                    "acted": False, "status": "too little of it in view"}],
        "settle_actions": 1,
        "settle_cost": 1.128,
        "settle_truth": [{"object": "knife-2", "before_cm": 1.42, "after_cm": 0.22}],
    }  # fmt: skip
    nothing = _row(2, False, 4) | {  # a first move that picked nothing: its truth is None
        "settle": [
            {"object": "pot-1", "look": 1, "shift_cm": [0.6, 0.0], "score": 0.8, "acted": True,
             "status": "done"},
            {"object": "box-1", "look": 1, "shift_cm": [0.0, 0.7], "score": 0.9, "acted": True,
             "status": "done"},
        ],
        "settle_actions": 2,
        "settle_cost": 2.0,
        "settle_truth": [None, {"object": "box-1", "before_cm": 0.7, "after_cm": 0.1}],
    }  # fmt: skip
    _run(tmp_path / "c", True, [_row(1, False, 4, off)], replans=2)
    _run(tmp_path / "cs", True, [settled, _row(1, False, 4, off)], replans=2, settle=True)
    _run(tmp_path / "cs2", True, [nothing], replans=1, settle=True)
    runs = [tmp_path / "c", tmp_path / "cs", tmp_path / "cs2"]
    text = write_report(runs, tmp_path / "docs").read_text()
    assert (
        "2: pot-1 by (-0.60, -0.00), 0.80; 2: box-1 by (-0.00, -0.70), 0.90 (truly 0.70 -> 0.10"
        in text
    )
    assert "auto-replan 2), settled to the target image |" in text
    row = next(x for x in text.splitlines() if x.startswith("| 5 objects") and "settled to" in x
               and "0: knife-1" in x)  # fmt: skip
    moved = "0: knife-1 by (+1.02, +1.04), 0.93 (truly 1.42 -> 0.22 cm off)"
    assert f"| 1/2 | 1 | {moved} | 1.128 | 1/1 | 3 (1 / 1) |" in row
    # a settled run's contact sheet does not overwrite the unsettled run's
    for name in ("closed2", "closed2-settle"):
        assert (tmp_path / "docs" / f"contact-5-both-s3-{name}-vision.png").exists()


def test_a_bad_task_row_is_named_by_file_row_and_field(tmp_path):
    import pytest

    from dbrp_console.pipeline.report import load_run

    for k, (change, message) in enumerate(
        (
            ({"cost_true": "abc"}, "row 2 (task 1): \"cost_true\" must be a number, got 'abc'"),
            ({"index": "one"}, 'row 2: "index" must be a task number'),
            ({"seconds": [1, 2]}, 'row 2 (task 1): "seconds" must be an object'),
        )
    ):
        folder = tmp_path / f"r{k}"
        _run(folder, False, [_row(0, True, 4), _row(1, True, 4)])
        rows = [_row(0, True, 4), {**_row(1, True, 4), **change}]
        (folder / "tasks.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
        with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
            load_run(folder)

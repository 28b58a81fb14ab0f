"""The heading cue (vision.heading): a knife drawn with its handle on one side reads as
turned against the same knife drawn the other way round, the matching then pairs two
look-alike knives by the way they point, and a sidecar's bad ``headings`` entry is
refused with a message naming the file."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest

from vision.consensus import cost_matrix, reconcile
from vision.decode import Detection
from vision.heading import (
    HEADING_CAP,
    ClassHeading,
    HeadingError,
    HeadingModel,
    gap,
    lie,
    signature,
)
from vision.heading_fit import MIN_SEPARATION, class_rows
from vision.weights import DEFAULT_WEIGHTS, WeightsError, load_weights, sidecar_path

TABLE = (90, 130, 110)  # BGR
HANDLE = (40, 40, 160)
BLADE = (200, 200, 205)


def _knife(img: np.ndarray, x0: int, y0: int, handle_left: bool) -> Detection:
    """Draw a 60 x 10 px knife (handle 40 %) and return its detection."""
    x1, y1 = x0 + 60, y0 + 10
    split = x0 + 24 if handle_left else x1 - 24
    left, right = (HANDLE, BLADE) if handle_left else (BLADE, HANDLE)
    cv2.rectangle(img, (x0, y0 + 2), (split, y1 - 2), left, -1)
    cv2.rectangle(img, (split, y0), (x1, y1), right, -1)
    box = (float(x0), float(y0), float(x1), float(y1))
    return Detection("knife", 0.9, {"knife": 0.9}, ((x0 + x1) / 2, (y0 + y1) / 2), box, box)


def _table(h: int = 80, w: int = 200) -> np.ndarray:
    return np.full((h, w, 3), TABLE, np.uint8)


PEAR = (60, 190, 200)  # BGR: yellow-green
STEM = (20, 40, 70)  # dark brown
POT = (40, 40, 45)  # a dark floor around it


def _pear(img: np.ndarray, cam, xy: tuple[float, float], lean: tuple[float, float]) -> Detection:
    """Draw a pear as a disc at its top's height (0.09 m) with a stem ``lean`` (m) from
    its top centre, in ``cam``'s image; return its detection."""
    top = cam.project(np.array([[xy[0], xy[1], 0.09]]))[0]
    stem = cam.project(np.array([[xy[0] + lean[0], xy[1] + lean[1], 0.09]]))[0]
    r = cam.project(np.array([[xy[0] + 0.035, xy[1], 0.09]]))[0][0] - top[0]
    centre = (int(round(top[0])), int(round(top[1])))
    cv2.circle(img, centre, int(round(r)), PEAR, -1)
    cv2.circle(img, (int(round(stem[0])), int(round(stem[1]))), 3, STEM, -1)
    box = (top[0] - r, top[1] - r, top[0] + r, top[1] + r)
    return Detection("pear", 0.9, {"pear": 0.9}, (float(top[0]), float(top[1])), box, box)


def test_a_pear_is_read_by_where_its_stem_leans_on_the_table() -> None:
    from planning.camera import look_at

    cams = [look_at((0.5 + dx, 0.5, 1.2), (0.5, 0.5, 0.0), (0, 1, 0), (400, 400), 50.0)
            for dx in (0.0, 0.04)]  # fmt: skip
    imgs = [np.full((400, 400, 3), POT, np.uint8) for _ in range(3)]
    # the same pear in two places (one near the image's edge, where the perspective
    # moves its top within its box), and a second pear turned a quarter
    da = _pear(imgs[0], cams[0], (0.3, 0.35), (0.0, 0.02))
    db = _pear(imgs[1], cams[1], (0.72, 0.7), (0.0, 0.02))
    dc = _pear(imgs[2], cams[1], (0.72, 0.7), (0.02, 0.0))
    sa, sb, sc = (
        signature(i, d, c, 0.09) for i, d, c in zip(imgs, (da, db, dc), (cams[0], cams[1], cams[1]))
    )
    assert sa is not None and sb is not None and sc is not None
    assert sa == pytest.approx([0.0, 0.02], abs=0.003)  # metres on the table
    assert gap(sa, sb) < -0.01
    assert gap(sa, sc) > 0.01
    # a pear without a stem in view has no lean (no cost either way), though a dark
    # floor around it shows within its box: it lies outside the pear's outline
    plain = np.full((400, 400, 3), POT, np.uint8)
    r = (da.box_full[2] - da.box_full[0]) / 2
    cv2.circle(plain, (int(round(da.point[0])), int(round(da.point[1]))), int(0.6 * r), PEAR, -1)
    assert signature(plain, da, cams[0], 0.09) is None


def test_lie_of_boxes() -> None:
    assert lie((0, 0, 60, 10)) == 1
    assert lie((0, 0, 10, 60)) == -1
    assert lie((0, 0, 30, 25)) == 0


def test_a_knife_the_other_way_round_reads_as_turned() -> None:
    a, b, c = _table(), _table(), _table()
    da = _knife(a, 20, 20, handle_left=True)
    db = _knife(b, 110, 50, handle_left=True)  # the same way, elsewhere
    dc = _knife(c, 110, 50, handle_left=False)  # turned
    sa, sb, sc = signature(a, da), signature(b, db), signature(c, dc)
    assert sa is not None and sb is not None and sc is not None
    assert sa.shape == (4, 16, 4)
    assert gap(sa, sb) < -0.1
    assert gap(sa, sc) > 0.1
    # standing along the image, both turned a quarter the same way: the same reading
    ra, rc = (np.ascontiguousarray(np.rot90(x)) for x in (a, c))
    box_a = (
        da.box_full[1],
        a.shape[1] - da.box_full[2],
        da.box_full[3],
        a.shape[1] - da.box_full[0],
    )
    box_c = (
        dc.box_full[1],
        c.shape[1] - dc.box_full[2],
        dc.box_full[3],
        c.shape[1] - dc.box_full[0],
    )
    va = Detection("knife", 0.9, {"knife": 0.9}, (0, 0), box_a, box_a)
    vc = Detection("knife", 0.9, {"knife": 0.9}, (0, 0), box_c, box_c)
    assert lie(va.box_full) == -1
    sva, svc = signature(ra, va), signature(rc, vc)
    assert sva is not None and svc is not None
    assert gap(sva, svc) > 0.1
    # a square box is not read without a camera, nor one that is not finite
    sq = (10.0, 10.0, 40.0, 38.0)
    assert signature(a, Detection("knife", 0.9, {"knife": 0.9}, (0, 0), sq, sq)) is None
    nan = (float("nan"), 20.0, 80.0, 30.0)
    assert signature(a, Detection("knife", 0.9, {"knife": 0.9}, (0, 0), box_a, nan)) is None


def test_cost_is_zero_for_the_same_look_and_capped_when_turned() -> None:
    c = ClassHeading(same=(-0.2, 0.05), turned=(0.1, 0.05))
    assert c.separation == pytest.approx(6.0)
    assert c.cost(-0.3) == 0.0 and c.cost(-0.2) == 0.0
    # nothing while the gap looks more like the same object's, then rising to the cap
    assert c.cost(-0.1) == 0.0 and c.cost(-0.06) == 0.0
    costs = [c.cost(g) for g in (-0.04, -0.03, -0.02, -0.01)]
    assert costs[0] > 0.0 and all(x < y for x, y in zip(costs, costs[1:]))
    assert c.cost(0.1) == c.cost(0.5) == HEADING_CAP
    # a class whose two spreads coincide (no heading to see) costs nothing
    assert ClassHeading((0.0, 0.01), (0.0, 0.01)).cost(0.05) == 0.0


def test_two_look_alike_knives_that_trade_places_are_paired_by_their_heading() -> None:
    a, b = _table(), _table()
    left_a = _knife(a, 10, 30, handle_left=True)
    right_a = _knife(a, 130, 30, handle_left=False)
    # in the target they traded places: each now stands where the other stood
    left_b = _knife(b, 128, 32, handle_left=True)
    right_b = _knife(b, 12, 32, handle_left=False)
    dets_a, dets_b = [left_a, right_a], [right_b, left_b]
    xy_a = np.array([[0.1, 0.5], [0.6, 0.5]])
    xy_b = np.array([[0.11, 0.5], [0.59, 0.5]])  # the distance prefers the swap
    plain = reconcile(dets_a, dets_b, cost_matrix(dets_a, dets_b, xy_a=xy_a, xy_b=xy_b))
    assert {(m.initial, m.target) for m in plain.objects} == {(0, 0), (1, 1)}
    model = HeadingModel({"knife": ClassHeading((-0.2, 0.05), (0.1, 0.05))})
    sig_a = [signature(a, d) for d in dets_a]
    sig_b = [signature(b, d) for d in dets_b]
    heading = model.costs(dets_a, dets_b, sig_a, sig_b)
    assert heading[0, 1] == 0.0 and heading[0, 0] == HEADING_CAP
    cons = reconcile(
        dets_a, dets_b, cost_matrix(dets_a, dets_b, xy_a=xy_a, xy_b=xy_b, heading=heading)
    )
    assert {(m.initial, m.target) for m in cons.objects} == {(0, 1), (1, 0)}


def test_sidecar_entries() -> None:
    assert HeadingModel.from_sidecar({}) is None
    row = {"same": [-0.2, 0.05], "turned": [0.1, 0.05], "used": True}
    off = {"same": [0.0, 0.01], "turned": [0.0, 0.01], "used": False}
    model = HeadingModel.from_sidecar({"headings": {"classes": {"knife": row, "bowl": off}}})
    assert model is not None and set(model.classes) == {"knife"}
    with pytest.raises(HeadingError, match="field 'headings' is malformed"):
        HeadingModel.from_sidecar({"headings": ["knife"]})

    def refused(entry: dict, message: str, classes: list[str] | None = None) -> None:
        with pytest.raises(HeadingError, match=message):
            HeadingModel.from_sidecar({"headings": {"classes": entry}}, classes)

    refused({"knife": {"used": True}}, r"class 'knife': 'same' must be two finite numbers")
    refused({"knife": dict(row, same="12")}, "'same' must be two finite numbers, got '12'")
    refused({"knife": dict(row, same=[0.0, 0.1, 3])}, "'same' must be two finite")
    refused({"knife": dict(row, turned=[float("nan"), 0.1])}, "'turned' must be two finite")
    refused({"knife": dict(row, same=[True, 0.1])}, "'same' must be two finite")
    refused({"knife": dict(row, same=[-0.2, 0.0])}, "class 'knife': 'same' has a spread of 0")
    refused({"knife": dict(row, used="no")}, "class 'knife': 'used' must be true or false")
    refused({"kniffe": row}, "class 'kniffe': not a class of these weights", ["knife", "fork"])


def test_a_bad_headings_entry_names_the_sidecar(tmp_path) -> None:
    path = tmp_path / "perception.pt"
    shutil.copy(DEFAULT_WEIGHTS, path)
    side = json.loads(sidecar_path(DEFAULT_WEIGHTS).read_text())
    side["headings"] = {"classes": {"knife": {"used": True, "same": "x"}}}
    sidecar_path(path).write_text(json.dumps(side))
    with pytest.raises(WeightsError, match=r"perception\.json: field 'headings', class 'knife'"):
        load_weights(path)


def test_fit_uses_a_class_only_where_turned_instances_read_apart() -> None:
    rng = np.random.default_rng(0)
    same = {
        "knife": list(rng.normal(-0.18, 0.05, 60)),
        "bowl": list(rng.normal(0.0, 0.01, 60)),
        "pear": list(rng.normal(0.0, 0.01, 5)),
    }
    turned = {
        "knife": list(rng.normal(0.12, 0.05, 40)),
        "bowl": list(rng.normal(0.003, 0.01, 40)),
        "pear": list(rng.normal(0.05, 0.01, 5)),
    }
    rows = class_rows(same, turned)
    assert rows["knife"]["used"] and rows["knife"]["separation"] > 4
    assert not rows["bowl"]["used"] and rows["bowl"]["separation"] < MIN_SEPARATION
    assert rows["pear"] == {"pairs": [5, 5], "used": False}  # too few to fit
    model = HeadingModel.from_sidecar({"headings": {"classes": rows}})
    assert model is not None and set(model.classes) == {"knife"}


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    from drivers.vision_data import DataSpec, generate

    out = tmp_path_factory.mktemp("render")
    generate(out, DataSpec(seed=424244, objects=(8, 10)), 2, workers=1)
    return out


def test_fit_headings_through_the_command_line(rendered, tmp_path, capsys, monkeypatch) -> None:
    from dbrp_console.cli import main
    from vision import heading_fit

    monkeypatch.setattr(heading_fit, "MIN_PAIRS", 1)  # two pairs: every class fits
    path = tmp_path / "perception.pt"
    shutil.copy(DEFAULT_WEIGHTS, path)
    shutil.copy(sidecar_path(DEFAULT_WEIGHTS), sidecar_path(path))
    args = ["vision", "fit-headings", "--data", str(rendered), "--weights", str(path)]
    assert main([*args, "--threads", "1"]) == 0
    out = capsys.readouterr().out
    assert f"wrote headings into {sidecar_path(path)}" in out
    side = json.loads(sidecar_path(path).read_text())
    fit = side["headings"]
    assert fit["data"]["seed"] == 424244 and fit["data"]["pairs"] == 2
    rows = fit["classes"]
    assert rows and all(r["pairs"][0] >= 1 for r in rows.values())
    # the same instance reads as itself: its gap lies below the turned ones' on the
    # classes that point (knife, fork, spoon or banana, where the two pairs have both)
    pointed = [r for c, r in rows.items() if c in {"knife", "fork", "spoon", "banana"}]
    assert any("separation" in r for r in pointed)
    assert all(r["same"][0] < r["turned"][0] for r in pointed if "separation" in r)
    p = load_weights(path)  # the fit loads back
    assert p.headings is None or set(p.headings.classes) <= set(rows)
    assert (
        side["position_fusion"]
        == json.loads(sidecar_path(DEFAULT_WEIGHTS).read_text())["position_fusion"]
    )


def test_fit_positions_through_the_command_line(rendered, tmp_path, capsys, monkeypatch) -> None:
    from dbrp_console.cli import main
    from vision import fusion

    monkeypatch.setattr(fusion, "MIN_READINGS", 0)  # two pairs: not every class has ten
    path = tmp_path / "perception.pt"
    shutil.copy(DEFAULT_WEIGHTS, path)
    shutil.copy(sidecar_path(DEFAULT_WEIGHTS), sidecar_path(path))
    args = ["vision", "fit-positions", "--data", str(rendered), "--weights", str(path)]
    assert main([*args, "--threads", "1"]) == 0
    assert f"wrote position_fusion into {sidecar_path(path)}" in capsys.readouterr().out
    side = json.loads(sidecar_path(path).read_text())
    assert side["position_fusion"]["data"]["seed"] == 424244
    assert all(0.0 <= w <= 1.0 for w in side["position_fusion"]["weights"].values())
    assert side["headings"] == json.loads(sidecar_path(DEFAULT_WEIGHTS).read_text())["headings"]


def test_fit_headings_refuses_every_training_seed_and_an_empty_limit(tmp_path, capsys) -> None:
    from dbrp_console.cli import main
    from dbrp_console.commands.vision_perception_cmd import training_seeds
    from tests.vision import synth

    seeds = training_seeds(json.loads(sidecar_path(DEFAULT_WEIGHTS).read_text()))
    assert seeds == {1, 2, 3}  # the shipped chain: seed 1, then fine-tuned on 2 and 3
    data = synth.write_dataset(tmp_path / "d", 1, seed=1)  # the first round's seed
    path = tmp_path / "perception.pt"
    shutil.copy(DEFAULT_WEIGHTS, path)
    shutil.copy(sidecar_path(DEFAULT_WEIGHTS), sidecar_path(path))
    before = sidecar_path(path).read_text()
    for cmd in ("fit-headings", "fit-positions"):
        args = ["vision", cmd, "--data", str(data), "--weights", str(path)]
        assert main(args) != 0
        err = capsys.readouterr().err
        assert "seed 1 is the training data's" in err and "Traceback" not in err
        assert main([*args, "--limit", "0"]) != 0
        assert "--limit: must be at least 1 pair" in capsys.readouterr().err
    assert sidecar_path(path).read_text() == before  # no refusal wrote the sidecar

"""Reading the data format: faults name the file and the field; YOLO export and import
round trip; the training view of a pair; the perceived scene's conversion."""

from __future__ import annotations

import json

import pytest

from planning.scene import check_scene
from tests.vision import synth
from vision.data import Dataset, DatasetError, dataset_train_images, read_labels
from vision.perceived import ObjectView, PerceivedObject, PerceivedScene
from vision.yolo import export_yolo, import_yolo


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return synth.write_dataset(tmp_path_factory.mktemp("synth"), 3, seed=11)


def test_read_pairs(data) -> None:
    ds = Dataset(data)
    assert len(ds) == 3 and ds.info.seed == 11 and len(ds.info.classes) == 12
    rec = ds.pair(0)
    assert {o.instance for o in rec.initial.objects} == {o.instance for o in rec.target.objects}
    imgs = dataset_train_images(ds)
    assert len(imgs) == 6
    for img, lab in zip(imgs[:2], (rec.initial, rec.target)):
        for child, base in img.relations:
            assert lab.objects[child].on == lab.objects[base].instance


def test_faults_name_file_and_field(data, tmp_path) -> None:
    with pytest.raises(DatasetError, match="no such data folder"):
        Dataset(tmp_path / "none")
    (tmp_path / "dataset.json").write_text(json.dumps({"format": "x"}))
    with pytest.raises(DatasetError, match=r"dataset\.json: field 'format'"):
        Dataset(tmp_path)
    lab_path = data / "pairs" / "000000" / "initial.labels.json"
    lab = json.loads(lab_path.read_text())
    del lab["objects"][0]["top_px"]
    bad = tmp_path / "bad.labels.json"
    bad.write_text(json.dumps(lab | {"camera": str(lab_path.parent / "initial.camera.json")}))
    with pytest.raises(DatasetError, match=r"bad\.labels\.json: objects\[0\] .*'top_px'"):
        read_labels(bad)
    lab = json.loads(lab_path.read_text())
    lab["objects"][0]["box_full"] = [10, 10, 5, 20]
    bad.write_text(json.dumps(lab | {"camera": str(lab_path.parent / "initial.camera.json")}))
    with pytest.raises(DatasetError, match="box_full"):
        read_labels(bad)
    bad.write_text(json.dumps(lab | {"camera": "nowhere.json"}))
    with pytest.raises(DatasetError, match="nowhere.json"):
        read_labels(bad)


def test_yolo_round_trip(data, tmp_path) -> None:
    ds = Dataset(data)
    n = export_yolo(ds, tmp_path / "yolo")
    assert n == 6
    back = import_yolo(tmp_path / "yolo", list(ds.info.classes))
    assert len(back) == 6
    truth = dataset_train_images(ds)
    for got, want in zip(back, truth):
        vis = [o for o in want.objects if o.box_visible is not None]
        assert len(got.objects) == len(vis)
        for g, w in zip(got.objects, vis):
            assert g.label == w.label
            assert max(abs(a - b) for a, b in zip(g.box_visible, w.box_visible)) < 0.01
            assert max(abs(a - b) for a, b in zip(g.point, w.point)) < 0.01
        kept = [k for k, o in enumerate(want.objects) if o.box_visible is not None]
        want_rel = {
            (kept.index(c), kept.index(b)) for c, b in want.relations if c in kept and b in kept
        }
        assert set(got.relations) == want_rel


def test_yolo_faults(tmp_path) -> None:
    (tmp_path / "images").mkdir()
    (tmp_path / "labels").mkdir()
    import cv2
    import numpy as np

    cv2.imwrite(str(tmp_path / "images" / "a.png"), np.zeros((10, 10, 3), np.uint8))
    (tmp_path / "labels" / "a.txt").write_text("0 0.5 0.5 0.2\n")
    with pytest.raises(DatasetError, match=r"a\.txt: line 1"):
        import_yolo(tmp_path, ["fork"])
    (tmp_path / "labels" / "a.txt").write_text("3 0.5 0.5 0.2 0.2\n")
    with pytest.raises(DatasetError, match="class 3 outside"):
        import_yolo(tmp_path, ["fork"])


def _view(xy, on=None):
    return ObjectView((0, 0, 1, 1), (0, 0, 1, 1), (0, 0), xy, xy, on, 0.9, 0.9, 0.1)


def test_perceived_scene_to_planner_scene() -> None:
    objs = [
        PerceivedObject(
            "box-1", "box", {"box": 1.0}, (0.23, 0.23), _view((0.3, 0.3)), _view((0.7, 0.7)), 0.99
        ),
        PerceivedObject(
            "fork-1",
            "fork",
            {"fork": 1.0},
            (0.17, 0.03),
            _view((0.31, 0.3), "box-1"),
            _view((0.2, 0.8)),
            0.99,
        ),
    ]
    scene = PerceivedScene(objs).to_scene((1.0, 1.0))
    assert check_scene(scene) == []
    fork = scene.obj("fork-1")
    assert fork.start.on == "box-1" and fork.goal.at == (20, 80) and fork.size == (17, 3)

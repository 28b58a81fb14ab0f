"""Weights files load after their checksum is checked, and every bad one is refused with a
message that names the file and what is wrong."""

from __future__ import annotations

import json

import pytest

from vision.weights import (
    DEFAULT_WEIGHTS,
    WeightsError,
    load_weights,
    new_perception,
    read_sidecar,
    save_weights,
    sha256_of,
    sidecar_path,
)


@pytest.fixture
def saved(tmp_path):
    p = new_perception(input_size=64, detector_width=8, relation_width=8)
    path = save_weights(p, tmp_path / "w.pt", {"training": {"steps": 0}})
    return path


def _rewrite_sidecar(path, **changes) -> None:
    side = json.loads(sidecar_path(path).read_text())
    side.update(changes)
    sidecar_path(path).write_text(json.dumps(side))


def test_round_trip(saved) -> None:
    p = load_weights(saved)
    assert p.input_size == 64 and len(p.classes) == 12 and len(p.groups) == 4
    assert p.sidecar["sha256"] == sha256_of(saved)


def test_missing_file_and_sidecar(tmp_path, saved) -> None:
    with pytest.raises(WeightsError, match="no such weights file"):
        load_weights(tmp_path / "none.pt")
    sidecar_path(saved).unlink()
    with pytest.raises(WeightsError, match=r"w\.json: missing sidecar"):
        load_weights(saved)


def test_corrupt_file_fails_the_checksum(saved) -> None:
    data = bytearray(saved.read_bytes())
    data[len(data) // 2] ^= 0xFF
    saved.write_bytes(bytes(data))
    with pytest.raises(WeightsError, match=r"w\.pt: checksum mismatch"):
        load_weights(saved)


def test_garbage_with_matching_checksum_is_not_unpickled(saved) -> None:
    saved.write_bytes(b"not a torch file at all")
    _rewrite_sidecar(saved, sha256=sha256_of(saved))
    with pytest.raises(WeightsError, match="not a readable torch weights file"):
        load_weights(saved)


def test_mismatched_classes_and_shapes(saved) -> None:
    side = read_sidecar(saved)
    _rewrite_sidecar(saved, classes=list(reversed(side["classes"])))
    with pytest.raises(WeightsError, match="trained for classes"):
        load_weights(saved)
    _rewrite_sidecar(saved, classes=side["classes"], detector={"width": 16})
    with pytest.raises(WeightsError, match="detector weights do not fit the network"):
        load_weights(saved)


def test_bad_sidecar(saved) -> None:
    sidecar_path(saved).write_text("{not json")
    with pytest.raises(WeightsError, match="not JSON"):
        load_weights(saved)
    sidecar_path(saved).write_text(json.dumps({"format": "other"}))
    with pytest.raises(WeightsError, match="field 'format'"):
        load_weights(saved)


def test_shipped_weights_load_and_are_small() -> None:
    p = load_weights()
    total = DEFAULT_WEIGHTS.stat().st_size + sidecar_path(DEFAULT_WEIGHTS).stat().st_size
    assert total < 20e6
    side = p.sidecar
    for key in ("classes", "input_size", "data", "training", "metrics", "sha256", "format"):
        assert key in side, key
    assert side["training"]["detector_steps"] > 0 and "seed" in side["training"]
    assert side["data"]["seed"] is not None


@pytest.mark.parametrize("size", [20000, 8, "big"])
def test_input_size_out_of_range_is_named(saved, size) -> None:
    _rewrite_sidecar(saved, input_size=size)
    with pytest.raises(WeightsError, match=r"w\.json: .*input.size"):
        load_weights(saved)


@pytest.mark.parametrize(
    ("fusion", "why"),
    [
        ([0.5], "must be an object"),
        ({"weights": [1]}, "class: weight"),
        ({"weights": {"knife": "x"}}, "'knife': weight must be a number"),
        ({"weights": {"knife": float("nan")}}, "'knife': weight must be a number"),
        ({"weights": {"knife": 3.0}}, "in 0..1"),
        ({"weights": {"teapot": 0.5}}, "'teapot': not a class"),
    ],
)
def test_bad_position_fusion_is_refused_at_load(saved, fusion, why) -> None:
    _rewrite_sidecar(saved, position_fusion=fusion)
    with pytest.raises(WeightsError, match=rf"w\.json: field 'position_fusion'.*{why}"):
        load_weights(saved)


def test_good_position_fusion_loads(saved) -> None:
    _rewrite_sidecar(saved, position_fusion={"weights": {"knife": 0.2, "fork": 1}})
    assert load_weights(saved).sidecar["position_fusion"]["weights"]["knife"] == 0.2

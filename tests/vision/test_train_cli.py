"""Training through the command line: from a data folder, and ``--init`` fine-tuning on
rendered images exported as YOLO text labels; the result is a loadable weights file
whose sidecar records data, steps and seed; eval writes its report and JSON."""

from __future__ import annotations

import json

import pytest
import torch

from dbrp_console.cli import main
from tests.vision import synth
from vision.weights import load_weights, new_perception, save_weights


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return synth.write_dataset(tmp_path_factory.mktemp("synth"), 4, seed=21)


def test_init_fine_tuning_on_yolo_export(data, tmp_path, capsys) -> None:
    fits = {
        "position_fusion": {"weights": {"knife": 0.2}},
        "headings": {"classes": {"knife": {"used": False, "pairs": [0, 0]}}},
    }
    init = save_weights(
        new_perception(input_size=96, detector_width=8, relation_width=8),
        tmp_path / "init.pt",
        {"data": {"seed": None}, **fits},
    )
    assert main(["vision", "export-yolo", "--data", str(data), "-o", str(tmp_path / "y")]) == 0
    before = load_weights(init).detector.state_dict()
    rc = main(
        [
            "vision",
            "train",
            "--data",
            str(tmp_path / "y"),
            "--init",
            str(init),
            "--steps",
            "3",
            "--relation-steps",
            "2",
            "--batch",
            "2",
            "--seed",
            "5",
            "--threads",
            "1",
            "-o",
            str(tmp_path / "tuned.pt"),
        ]
    )
    assert rc == 0
    tuned = load_weights(tmp_path / "tuned.pt")
    side = tuned.sidecar
    assert side["data"]["format"] == "yolo" and side["training"]["seed"] == 5
    assert side["training"]["init"] == load_weights(init).sidecar["sha256"]
    # the init's fits were measured on its networks: the new weights do not inherit them
    assert "position_fusion" not in side and "headings" not in side
    assert "not carried over from --init" in capsys.readouterr().out
    after = tuned.detector.state_dict()
    changed = [k for k in before if not torch.equal(before[k], after[k])]
    assert changed, "fine-tuning changed no weight"
    assert tuned.input_size == 96  # the architecture comes from --init
    assert side["init_from"]["data"] == {"seed": None}  # the init's provenance is kept


def test_a_report_lists_the_commands_behind_the_init_first() -> None:
    from dbrp_console.commands.vision_perception_cmd import _training_lines

    first = {"data": {}, "training": {"command": "dbrp vision train A", "seconds": {"total": 9}}}
    side = {"training": {"command": "dbrp vision train B --init A"}, "init_from": first}
    lines = _training_lines(side)
    assert lines == ["dbrp vision train A   # 9 s", "dbrp vision train B --init A   # ? s"]


def test_init_with_a_new_input_size_fine_tunes_to_that_scale(data, tmp_path) -> None:
    init = save_weights(
        new_perception(input_size=64, detector_width=8, relation_width=8),
        tmp_path / "init.pt",
        {"data": {"seed": None}},
    )
    args = ["vision", "train", "--data", str(data), "--init", str(init), "--steps", "2"]
    args += ["--relation-steps", "1", "--batch", "2", "--threads", "1"]
    assert main(args + ["--input-size", "80", "-o", str(tmp_path / "big.pt")]) == 0
    big = load_weights(tmp_path / "big.pt")
    assert big.input_size == 80 and big.sidecar["input_size"] == 80
    assert big.sidecar["training"]["init"] == load_weights(init).sidecar["sha256"]
    assert main(args + ["--input-size", "8", "-o", str(tmp_path / "tiny.pt")]) == 2


def test_train_and_eval_from_a_data_folder(data, tmp_path, capsys) -> None:
    out = tmp_path / "w.pt"
    rc = main(
        [
            "vision",
            "train",
            "--data",
            str(data),
            "--steps",
            "2",
            "--relation-steps",
            "2",
            "--batch",
            "2",
            "--input-size",
            "64",
            "--threads",
            "1",
            "-o",
            str(out),
        ]
    )
    assert rc == 0
    assert load_weights(out).sidecar["data"]["seed"] == 21
    capsys.readouterr()
    rc = main(
        [
            "vision",
            "eval",
            "--data",
            str(data),
            "--weights",
            str(out),
            "--out",
            str(tmp_path / "rep"),
            "--json",
            "--limit",
            "2",
            "--threads",
            "1",
        ]
    )
    assert rc == 0
    figures = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert figures["pairs"] == 2 and set(figures) >= {"object_f1", "scene_accuracy"}
    assert (tmp_path / "rep" / "report.md").exists()


def test_bad_inputs_are_one_line(tmp_path, capsys) -> None:
    assert (
        main(
            [
                "vision",
                "train",
                "--data",
                str(tmp_path / "no"),
                "--steps",
                "1",
                "-o",
                str(tmp_path / "w.pt"),
            ]
        )
        == 2
    )
    assert "no such data folder" in capsys.readouterr().err
    (tmp_path / "bad.pt").write_bytes(b"junk")
    assert (
        main(
            [
                "vision",
                "eval",
                "--data",
                str(tmp_path),
                "--weights",
                str(tmp_path / "bad.pt"),
                "--out",
                str(tmp_path / "r"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "bad.json: missing sidecar" in err and "Traceback" not in err

"""Bad input to ``dbrp vision ...`` ends in one line naming the file, field or option,
with exit code 2, no traceback, and nothing already recorded is lost."""

from __future__ import annotations

import json

import pytest

from dbrp_console.cli import main
from tests.vision import synth
from vision.weights import new_perception, save_weights, sidecar_path


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return synth.write_dataset(tmp_path_factory.mktemp("synth"), 2, seed=31)


@pytest.fixture
def weights(tmp_path):
    """Tiny untrained weights with a recorded fit that a bad command must not replace."""
    fits = {
        "position_fusion": {"weights": {"knife": 0.2}, "errors": {"knife": {"n": 50}}},
        "headings": {"classes": {"knife": {"used": False, "pairs": [30, 30]}}},
    }
    p = new_perception(input_size=64, detector_width=8, relation_width=8)
    return save_weights(p, tmp_path / "w.pt", {"data": {"seed": None}, **fits})


def _err(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize("action", ["fit-positions", "fit-headings"])
def test_fits_need_weights(data, action, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["vision", action, "--data", str(data)])
    assert exc.value.code == 2 and "--weights" in _err(capsys)


@pytest.mark.parametrize(
    ("action", "why"),
    [("fit-positions", "too few position readings"), ("fit-headings", "no class had")],
)
def test_a_thin_fit_keeps_the_recorded_one(data, weights, action, why, capsys) -> None:
    before = sidecar_path(weights).read_text()
    args = ["vision", action, "--data", str(data), "--weights", str(weights), "--limit", "1"]
    assert main(args + ["--threads", "1"]) == 2
    err = _err(capsys)
    assert why in err and "recorded fit is kept" in err
    assert sidecar_path(weights).read_text() == before
    assert main(args + ["--threads", "0"]) == 2
    assert "--threads" in _err(capsys)


def _no_nan(text: str) -> object:
    """Parse JSON, refusing NaN and Infinity (not JSON, though Python writes them)."""

    def refuse(name: str) -> None:
        raise AssertionError(f"{name} in JSON")

    return json.loads(text, parse_constant=refuse)


def _eval(data, weights, out, *more: str) -> list[str]:
    args = ["vision", "eval", "--data", str(data), "--weights", str(weights)]
    return args + ["--out", str(out), "--threads", "1", "--json", *more]


@pytest.mark.parametrize(
    ("more", "option"),
    [
        (["--limit", "0"], "--limit"),
        (["--limit", "-1"], "--limit"),
        (["--keep", "0"], "--keep"),
        (["--keep", "1.5"], "--keep"),
        (["--threads", "-4"], "--threads"),
    ],
)
def test_eval_option_ranges(data, weights, tmp_path, more, option, capsys) -> None:
    before = sidecar_path(weights).read_text()
    assert main(_eval(data, weights, tmp_path / "r", "--record", *more)) == 2
    assert option in _err(capsys)
    assert sidecar_path(weights).read_text() == before and not (tmp_path / "r").exists()


def test_eval_out_that_cannot_be_written(data, weights, tmp_path, capsys) -> None:
    (tmp_path / "file").write_text("x")
    assert main(_eval(data, weights, tmp_path / "file")) == 2
    assert "--out" in _err(capsys)
    assert main(_eval(data, weights, tmp_path / "file" / "r")) == 2
    assert "is a file, not a folder" in _err(capsys)


def test_eval_names_an_unreadable_pair_image(data, weights, tmp_path, capsys) -> None:
    import shutil

    bad = tmp_path / "d"
    shutil.copytree(data, bad)
    (bad / "pairs" / "000001" / "target.png").write_bytes(b"not a png")
    assert main(_eval(bad, weights, tmp_path / "r")) == 2
    assert "000001/target.png: not a readable image" in _err(capsys)


def test_eval_records_null_not_nan_and_keeps_the_whole_run(data, weights, tmp_path, capsys):
    # untrained networks detect nothing: no position error to take a median of
    assert main(_eval(data, weights, tmp_path / "r", "--record")) == 0
    full = _no_nan(capsys.readouterr().out.strip().splitlines()[-1])
    assert full["position_error_cm_median"] is None
    assert main(_eval(data, weights, tmp_path / "r", "--record", "--limit", "1")) == 0
    _no_nan((tmp_path / "r" / "result.json").read_text())
    metrics = _no_nan(sidecar_path(weights).read_text())["metrics"]
    assert sorted(m["pairs"] for m in metrics.values()) == [1, 2]  # the full run is kept


def _train(data, out, *more: str) -> list[str]:
    args = ["vision", "train", "--data", str(data), "--steps", "1", "--relation-steps", "1"]
    return args + ["--batch", "1", "--input-size", "64", "--threads", "1", "-o", str(out), *more]


@pytest.mark.parametrize(
    ("more", "option"),
    [
        (["--threads", "0"], "--threads"),
        (["--batch", "0"], "--batch"),
        (["--limit", "0"], "--limit"),
        (["--relation-steps", "-1"], "--relation-steps"),
        (["--crop", "-3"], "--crop"),
        (["--crop", "100000"], "--crop"),
        (["--crop", "33"], "--crop"),
        (["--input-size", "100000"], "--input-size"),
        (["--lr", "nan"], "--lr"),
    ],
)
def test_train_option_ranges(data, tmp_path, more, option, capsys) -> None:
    assert main(_train(data, tmp_path / "w.pt", *more)) == 2
    assert option in _err(capsys)
    assert list(tmp_path.iterdir()) == []


def test_train_output_is_checked_before_training(data, tmp_path, capsys) -> None:
    (tmp_path / "file").write_text("x")
    (tmp_path / "dir.pt").mkdir()
    for out, why in [
        (tmp_path / "a.json", "must end in .pt"),
        (tmp_path / "dir.pt", "is a folder"),
        (tmp_path / "file" / "w.pt", "is a file, not a folder"),
    ]:
        assert main(_train(data, out)) == 2
        err = _err(capsys)
        assert why in err and "-o/--output" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir.pt", "file"]
    # a missing folder is made
    assert main(_train(data, tmp_path / "new" / "w.pt")) == 0
    assert (tmp_path / "new" / "w.json").exists()
    assert not list((tmp_path / "new").glob("*.tmp"))


def _detect(data, weights, *more: str) -> list[str]:
    pair = data / "pairs" / "000000"
    return ["vision", "detect", "--pair", str(pair), "--weights", str(weights), *more]


@pytest.mark.parametrize(
    ("more", "why"),
    [
        (["-o", "{tmp}"], "-o/--output"),
        (["-o", "{tmp}/x.txt"], "not an image type"),
        (["-o", "{tmp}/file/x.png"], "is a file, not a folder"),
        (["--scene", "{tmp}/file/s.json"], "--scene"),
        (["--scene", "{tmp}"], "--scene"),
        (["--table-size", "0x0"], "--table-size"),
        (["--table-size", "abc"], "--table-size"),
        (["--initial", "{tmp}/a.png"], "--initial"),
    ],
)
def test_detect_options_are_checked(data, weights, tmp_path, more, why, capsys) -> None:
    (tmp_path / "file").write_text("x")
    more = [m.replace("{tmp}", str(tmp_path)) for m in more]
    assert main(_detect(data, weights, *more)) == 2
    assert why in _err(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "w.json", "w.pt"]


def test_detect_refuses_a_camera_made_for_another_image_size(data, weights, tmp_path, capsys):
    from planning.camera import load_camera, save_camera

    pair = data / "pairs" / "000000"
    cam = load_camera(pair / "initial.camera.json")
    small = type(cam)(cam.K, cam.R, cam.t, (80, 80), cam.dist, cam.source, cam.error_px)
    save_camera(small, tmp_path / "cam.json")
    args = ["vision", "detect", "--initial", str(pair / "initial.png")]
    args += ["--target", str(pair / "target.png"), "--camera", str(tmp_path / "cam.json")]
    assert main([*args, "--weights", str(weights)]) == 2
    assert "cam.json: made for 80x80 images, but" in _err(capsys)


def test_detect_writes_what_it_is_asked(data, weights, tmp_path, capsys) -> None:
    more = ["-o", str(tmp_path / "d" / "x.png"), "--scene", str(tmp_path / "s.json")]
    assert main(_detect(data, weights, *more)) == 0
    assert (tmp_path / "d" / "x.png").stat().st_size > 0 and (tmp_path / "s.json").exists()


def test_export_yolo_inputs(data, tmp_path, capsys) -> None:
    import shutil

    (tmp_path / "file").write_text("x")
    export = ["vision", "export-yolo", "--data"]
    for args, why in [
        ([str(data), "-o", str(tmp_path / "file")], "not a folder"),
        ([str(data), "-o", str(tmp_path / "file" / "y")], "is a file, not a folder"),
        ([str(data), "-o", str(data)], "inside --data"),
        ([str(data), "-o", str(data / "pairs" / "y")], "inside --data"),
        ([str(data), "-o", str(tmp_path / "y"), "--limit", "0"], "--limit"),
        ([str(data), "-o", str(tmp_path / "y"), "--limit", "-1"], "--limit"),
    ]:
        assert main(export + args) == 2
        assert why in _err(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
    assert sorted(p.name for p in data.iterdir()) == ["dataset.json", "pairs"]
    bad = tmp_path / "d"
    shutil.copytree(data, bad)
    (bad / "pairs" / "000000" / "target.png").unlink()
    assert main(export + [str(bad), "-o", str(tmp_path / "y")]) == 2
    assert "000000/target.png: missing image" in _err(capsys)


def test_detect_names_a_missing_pair_folder(data, weights, tmp_path, capsys) -> None:
    args = ["vision", "detect", "--pair", str(tmp_path / "none"), "--weights", str(weights)]
    assert main(args) == 2
    assert f"--pair {tmp_path / 'none'}: no such pair folder" in _err(capsys)

"""Bad input to ``dbrp vision ...`` ends in one line naming the file, field or option,
with exit code 2, no traceback, and nothing already recorded is lost."""

from __future__ import annotations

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

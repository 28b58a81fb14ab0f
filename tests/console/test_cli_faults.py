"""``dbrp``'s last line of defence: a path it cannot write and a fault no check foresaw
each get one line on stderr and an exit code, never a traceback."""

from __future__ import annotations

import pytest

from dbrp_console import cli
from dbrp_console.commands import bound_cmd


def _with_handler(monkeypatch, fault: BaseException) -> None:
    """``dbrp bound`` raises ``fault`` (its handler is looked up when the parser is built)."""

    def raise_it(args):
        raise fault

    monkeypatch.setattr(bound_cmd, "run", raise_it)


def test_an_unwritable_path_is_named(monkeypatch, capsys):
    _with_handler(monkeypatch, PermissionError(13, "Permission denied", "/root/x.json"))
    assert cli.main(["bound", "scenes/demo.scene.json"]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.strip() == "dbrp: error: /root/x.json: Permission denied"


def test_an_unforeseen_fault_is_one_line_and_the_traceback_is_on_request(monkeypatch, capsys):
    _with_handler(monkeypatch, ZeroDivisionError("division by zero"))
    monkeypatch.delenv("DBRP_TRACEBACK", raising=False)
    assert cli.main(["bound", "scenes/demo.scene.json"]) == cli.EXIT_FAILED
    err = capsys.readouterr().err
    assert err.startswith("dbrp: internal error: ZeroDivisionError: division by zero")
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    monkeypatch.setenv("DBRP_TRACEBACK", "1")
    with pytest.raises(ZeroDivisionError):
        cli.main(["bound", "scenes/demo.scene.json"])


def test_small_option_faults_are_refused(capsys, tmp_path):
    assert cli.main(["emulator", "--error-on", " "]) == cli.EXIT_BAD_INPUT
    assert "--error-on: give a command word" in capsys.readouterr().err
    args = ["bench", "paper-check", "--results", "r.csv", "--scenes", str(tmp_path)]
    assert cli.main([*args, "--tol", "-1"]) == cli.EXIT_BAD_INPUT
    assert "--tol must be 0 or more, got -1.0" in capsys.readouterr().err

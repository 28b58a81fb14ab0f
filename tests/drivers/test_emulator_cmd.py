"""``dbrp emulator`` as a separate process: prints its port first, serves the driver."""

import os
import subprocess
import sys
from pathlib import Path

from drivers.base import StepStatus
from drivers.delta import DeltaSerialDriver
from drivers.scenegen import buffer_task
from drivers.steps import plan_to_steps

from .conftest import fast_profile

ROOT = Path(__file__).resolve().parents[2]


def _start(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-m", "dbrp_console.cli", "emulator", *args],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _serve_one_step(proc):
    try:
        url = proc.stdout.readline().strip()
        drv = DeltaSerialDriver(url, fast_profile())
        drv.connect()
        drv.home()
        t = buffer_task(1)
        rep = drv.execute(plan_to_steps(t.scene, t.actions)[0])
        drv.close()
        return url, rep
    finally:
        proc.terminate()
        proc.wait(timeout=5)


def test_emulator_process_on_a_pty():
    url, rep = _serve_one_step(_start("--pty", "--time-scale", "0.02", "--quiet"))
    assert url.startswith("/dev/pts/")
    assert rep.status is StepStatus.DONE, rep.message


def test_emulator_process_on_tcp_with_faults():
    url, rep = _serve_one_step(
        _start("--tcp", "0", "--time-scale", "0.02", "--garble", "0.1", "--seed", "4")
    )
    assert url.startswith("socket://127.0.0.1:")
    assert rep.status is StepStatus.DONE, rep.message


def test_bad_options_are_named(capsys):
    """In-process (the same ``main`` the process runs): each bad option exits 2 naming it,
    before any port opens."""
    from dbrp_console.cli import main

    for args, msg in (
        (["--drop-ack", "1.5"], "--drop-ack"),
        (["--profile", "/nope.toml"], "/nope.toml"),
        (["--time-scale", "0"], "--time-scale"),
    ):
        code = main(["emulator", *args])
        err = capsys.readouterr().err
        assert code == 2 and msg in err and "Traceback" not in err, (args, err)

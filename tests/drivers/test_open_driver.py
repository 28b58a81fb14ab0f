"""Choosing a driver by name, as the console does."""

import pytest

import drivers
from drivers.base import Driver, DriverError, StepStatus
from drivers.scenegen import buffer_task
from drivers.steps import plan_to_steps

TASK = buffer_task(1)


def test_emulator_driver_runs_a_step_and_cleans_up():
    drv = drivers.open_driver("emulator", time_scale=0.02)
    assert isinstance(drv, Driver)
    try:
        drv.connect()
        drv.home()
        step = plan_to_steps(TASK.scene, TASK.actions)[0]
        assert drv.execute(step).status is StepStatus.DONE
    finally:
        drv.close()
    assert drv.emulator.transport._closed.is_set()


def test_sim_and_serial_by_name():
    sim = drivers.open_driver("sim", scene=TASK.scene)
    try:
        assert isinstance(sim, Driver) and sim.name == "sim"
    finally:
        sim.close()
    ser = drivers.open_driver("serial", port_url="loop://")
    assert isinstance(ser, Driver) and ser.port_url == "loop://"


@pytest.mark.parametrize(
    "name,kw,msg",
    [
        ("robot", {}, "unknown driver 'robot'"),
        ("sim", {}, "driver sim: needs scene=..."),
        ("serial", {"baud": 9600}, "unknown option(s) baud"),
        (
            "serial",
            {"profile": "/nonexistent/robot.toml"},
            "cannot read robot profile /nonexistent/robot.toml",
        ),
    ],
)
def test_bad_requests_are_clear(name, kw, msg):
    with pytest.raises(DriverError) as err:
        drivers.open_driver(name, **kw)
    assert msg in str(err.value)

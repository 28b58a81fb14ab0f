"""The driver registry: built-ins, a third-party driver through the ``dbrp.drivers``
entry-point group (a real ``*.dist-info`` on ``sys.path``), and the base class's defaults."""

from __future__ import annotations

import pytest

from drivers import registry as reg
from drivers.base import Driver, DriverError, GripperState, NotSupportedError
from drivers.scenegen import buffer_task
from drivers.steps import plan_to_steps
from tests.drivers.toy_driver import ToyDriver

TASK = buffer_task(1)


@pytest.fixture
def toy_installed(tmp_path, monkeypatch):
    """Install a distribution that registers ``toy`` (and a broken ``broken``)."""
    info = tmp_path / "dbrp_toy_driver-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: dbrp-toy-driver\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[dbrp.drivers]\n"
        "toy = tests.drivers.toy_driver:ToyDriver\n"
        "broken = tests.drivers.toy_driver:NotADriver\n"
        "sim = tests.drivers.toy_driver:ToyDriver\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_builtins_have_descriptions_and_load_lazily():
    names = reg.driver_names()
    assert names[:3] == ("sim", "serial", "emulator")
    entries = reg.all_drivers()
    assert entries["sim"].description == "PyBullet stand-in"
    assert entries["serial"].needs == ("port_url",)
    assert issubclass(entries["serial"].load(), Driver)


def test_entry_point_driver_is_listed_opened_and_checked(toy_installed):
    entries = reg.all_drivers()
    assert "toy" in entries and "broken" not in entries
    assert entries["toy"].description == "A toy robot that reports every step done."
    assert entries["sim"].target == "drivers.sim:SimDriver"  # a clash never replaces a built-in
    drv = reg.open_driver("toy", reach=0.5)
    assert isinstance(drv, ToyDriver) and drv.reach == 0.5
    with pytest.raises(DriverError, match=r"driver toy: unknown option\(s\) port_url"):
        reg.open_driver("toy", port_url="loop://")
    with pytest.raises(DriverError, match="broken: tests.drivers.toy_driver:NotADriver is not a"):
        reg.open_driver("broken")


def test_entry_point_driver_reaches_dbrp_run_and_the_connect_screen(toy_installed):
    from dbrp_console.cli import build_parser
    from dbrp_console.robot import driver_labels, open_robot
    from dbrp_console.session import ConnectConfig

    args = build_parser().parse_args(["run", "--driver", "toy", "--scene", "x.json"])
    assert args.driver == "toy"
    assert driver_labels()["toy"] == "A toy robot that reports every step done."
    # the console passes only the options the driver takes (no port, no profile, no scene)
    drv = open_robot(ConnectConfig(driver="toy", port="loop://", profile="x.toml"), TASK.scene)
    assert isinstance(drv, ToyDriver)


def test_unregistered_name_lists_the_known_ones():
    with pytest.raises(DriverError, match=r"unknown driver 'toy' \(expected one of sim, serial"):
        reg.open_driver("toy")


def test_base_defaults_of_a_minimal_driver():
    with ToyDriver() as drv:
        drv.connect()
        steps = plan_to_steps(TASK.scene, TASK.actions)
        assert drv.check_steps(steps) is None  # no workspace known: nothing refused
        assert drv.gripper().state is GripperState.UNTRACKED
        assert drv.check_goal(TASK.scene) is None and drv.camera is None
        with pytest.raises(NotSupportedError, match="driver toy cannot open its gripper"):
            drv.release()
        with pytest.raises(NotSupportedError, match="driver toy cannot lay out a scene"):
            drv.layout("goal")
    assert drv.closed == 1


def test_a_driver_must_implement_the_core_operations():
    class Half(Driver):
        def connect(self) -> None:
            pass

    with pytest.raises(TypeError, match="abstract"):
        Half()  # type: ignore[abstract]


def test_delta_reports_its_gripper_from_its_known_state():
    from drivers.delta import DeltaSerialDriver, DriverState

    drv = DeltaSerialDriver(port_url="loop://")
    drv.state = DriverState(connected=True, homed=True, gripper="closed", holding="mug-1")
    assert (drv.gripper().state, drv.gripper().holding) == (GripperState.CLOSED, "mug-1")
    drv.state = DriverState(connected=True, homed=True, gripper="unknown")
    assert drv.gripper().state is GripperState.UNKNOWN and drv.gripper().holding is None
    drv.state = DriverState(connected=True, homed=True, gripper="open")
    assert drv.gripper().state is GripperState.OPEN

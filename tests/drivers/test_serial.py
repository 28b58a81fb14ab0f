"""The delta driver over a pseudo-terminal against the firmware emulator: a whole plan,
every injected fault, stop from another thread, and the workspace gate."""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import pytest

from drivers.base import StepStatus
from drivers.delta import DeltaSerialDriver
from drivers.emulator import Faults
from drivers.link import FirmwareError, LinkTimeout
from drivers.scenegen import buffer_task
from drivers.steps import plan_to_steps
from drivers.workspace import WorkspaceError

from .conftest import fast_profile

TASK = buffer_task(1)
STEPS = plan_to_steps(TASK.scene, TASK.actions)


def run_all(drv, steps=STEPS):
    return [drv.execute(s) for s in steps]


def assert_gripped_at_rest(em):
    grips = [e for e in em.events if e.kind == "grip"]
    assert grips and not any(e.moving for e in grips), (
        "the gripper must only act while the arm stands still"
    )


def test_plan_runs_over_a_pty_and_ends_where_the_last_step_does(rig):
    em, drv, log = rig()
    assert em.url.startswith("/dev/pts/")
    drv.check_steps(STEPS)
    reports = run_all(drv)
    assert [r.status for r in reports] == [StepStatus.DONE] * len(STEPS)
    assert all(r.exchanges for r in reports)
    last = STEPS[-1]
    x, y, _ = drv.position()
    assert abs(x - last.place[0]) < 1e-3 and abs(y - last.place[1]) < 1e-3
    assert drv.state.gripper == "open" and drv.state.holding is None
    assert_gripped_at_rest(em)
    # every line on the wire was numbered and checksummed
    sent = [t for d, t in log if d == "send"]
    assert all(t.startswith("N") and "*" in t for t in sent)
    assert drv.link.stats.retries == drv.link.stats.resends == 0


def test_tcp_loopback_transport(rig):
    em, drv, _ = rig(tcp=True)
    assert em.url.startswith("socket://127.0.0.1:")
    assert drv.execute(STEPS[0]).status is StepStatus.DONE


@pytest.mark.parametrize(
    "faults,stat",
    [
        (Faults(garble=0.25, seed=1), "resends"),
        (Faults(resend=0.25, seed=2), "resends"),
        (Faults(drop_ack=0.15, seed=3), "acked_by_resend"),
    ],
)
def test_line_faults_are_recovered_and_every_step_completes_once(rig, faults, stat):
    em, drv, _ = rig(faults=faults)
    reports = run_all(drv)
    assert [r.status for r in reports] == [StepStatus.DONE] * len(STEPS), [
        r.message for r in reports
    ]
    assert getattr(drv.link.stats, stat) > 0
    # no command ran twice: the emulator saw exactly one move per move op
    moves = [e for e in em.events if e.kind == "move"]
    from drivers.program import moves as move_ops
    from drivers.program import step_program

    want = sum(len(move_ops(step_program(s, drv.profile.motion))) for s in STEPS)
    assert len(moves) == want
    assert_gripped_at_rest(em)


def test_busy_keepalives_extend_the_deadline(rig):
    # M400 blocks ~1 s while the ack timeout is 0.3 s: only the busy lines keep it alive
    em, drv, _ = rig(
        profile=fast_profile(ack_timeout=0.3, retries=0), time_scale=0.1, busy_interval=0.1
    )
    drv.link.command("G1 X300 Y300 Z-1100 F3000")
    t0 = time.monotonic()
    drv.link.command("M400")
    assert time.monotonic() - t0 > 0.6
    assert drv.link.stats.busy > 0 and drv.link.stats.retries == 0


def test_without_keepalives_the_same_wait_times_out(rig):
    em, drv, _ = rig(
        profile=fast_profile(ack_timeout=0.3, retries=0), time_scale=0.1, busy_interval=30.0
    )
    drv.link.command("G1 X300 Y300 Z-1100 F3000")
    with pytest.raises(LinkTimeout, match="M400"):
        drv.link.command("M400")


def test_firmware_error_fails_the_step_with_the_state_known(rig):
    em, drv, _ = rig(faults=Faults(error_on=("M280",)), home=False)
    with pytest.raises(Exception) as err:  # homing opens the gripper: refused
        drv.home()
    assert "M280" in str(err.value) and "injected" in str(err.value)
    em.faults = Faults()
    drv.home()
    em.faults = Faults(error_on=("M280",))
    rep = drv.execute(STEPS[0])
    assert rep.status is StepStatus.FAILED
    assert "M280" in rep.message and "injected" in rep.message
    assert rep.position is not None and "gripper" in rep.message
    assert drv.link.is_open  # the link is still in step: position queries work
    assert drv.position() == rep.position


def test_vanished_port_fails_cleanly(rig):
    em, drv, _ = rig(faults=Faults(disconnect_after=20))
    rep = drv.execute(STEPS[0])
    assert rep.status is StepStatus.FAILED and "vanished" in rep.message
    assert not drv.state.connected
    again = drv.execute(STEPS[1])
    assert again.status is StepStatus.FAILED and "not connected" in again.message


def test_no_reply_at_all_gives_up_after_bounded_retries(rig):
    em, drv, _ = rig(profile=fast_profile(ack_timeout=0.15, retries=2))
    em.faults = Faults(delay=5.0)  # the firmware goes silent
    t0 = time.monotonic()
    with pytest.raises(LinkTimeout, match="after 2 retries"):
        drv.link.command("M114")
    assert time.monotonic() - t0 < 2.0


def test_stop_from_another_thread_interrupts_at_once(rig):
    em, drv, log = rig(time_scale=0.5)  # slow enough to stop mid-move
    step = STEPS[0]
    timer = threading.Timer(0.5, drv.stop)
    timer.start()
    t0 = time.monotonic()
    rep = drv.execute(step)
    timer.join()
    assert rep.status is StepStatus.INTERRUPTED, rep.message
    assert time.monotonic() - t0 < 2.0
    stop_t = next(e.t for e in em.events if e.kind == "quick_stop")
    assert not any(e.kind == "move" and e.t > stop_t for e in em.events), (
        "a move was sent after the stop"
    )
    assert not em.moving
    # the reported position is where the emulator really stopped
    want = drv.profile.calibration.to_table(*em.position)
    assert all(abs(a - b) < 1e-3 for a, b in zip(rep.position, want, strict=True))
    # the quick stop went out unnumbered, not queued behind the command in flight
    assert ("send", drv.profile.dialect.quick_stop) in log
    # the driver is usable again afterwards
    em.time_scale = 0.02
    assert drv.execute(replace(step, index=9)).status is StepStatus.DONE


def test_unreachable_plan_is_refused_before_anything_is_sent(rig):
    em, drv, log = rig()
    bad = STEPS + [replace(STEPS[0], index=len(STEPS), place=(1.7, 0.5))]
    n_before = em.received
    with pytest.raises(WorkspaceError) as err:
        drv.check_steps(bad)
    assert f"step {len(STEPS) + 1}" in str(err.value) and "(1.700, 0.500" in str(err.value)
    assert em.received == n_before
    rep = drv.execute(bad[-1])
    assert rep.status is StepStatus.FAILED and "not sent" in rep.message
    assert em.received == n_before  # nothing at all went to the robot


def test_emulator_refuses_unreachable_moves_itself(rig):
    em, drv, _ = rig()
    with pytest.raises(FirmwareError, match="out of reach"):
        drv.link.command("G1 X2000 Y0 Z-1000 F3000")
    assert drv.link.command("M114").lines  # still in step


def test_emergency_stop_halts_and_is_reported(rig):
    em, drv, _ = rig()
    drv.emergency_stop()
    time.sleep(0.1)
    assert em.killed
    rep = drv.execute(STEPS[0])
    assert rep.status is StepStatus.FAILED and "emergency" in rep.message


def test_bad_port_is_a_clear_error():
    drv = DeltaSerialDriver("/dev/does-not-exist-42", fast_profile())
    with pytest.raises(Exception, match="cannot open serial port '/dev/does-not-exist-42'"):
        drv.connect()

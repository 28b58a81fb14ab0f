"""Fault table: run a plan on the serial driver against the emulator on a pseudo-terminal
once per injected fault and record what the driver did and the state it ended in.

    python -m tools.fault_report            # writes docs/drivers/faults.md

Every row is checked, not just described: a "recovered" row needs every step DONE, each
move executed exactly once by the emulator and the gripper acting only at rest; a
"stopped cleanly" row needs the step reported FAILED/INTERRUPTED, nothing sent after the
stop or failure that moves the arm, and the driver's reported position equal to the
emulator's.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from drivers.base import StepStatus
from drivers.delta import DeltaSerialDriver
from drivers.emulator import Faults
from drivers.emulator_io import start_emulator
from drivers.profile import LinkSettings, RobotProfile, default_profile
from drivers.program import moves, step_program
from drivers.scenegen import buffer_task
from drivers.steps import plan_to_steps
from drivers.workspace import WorkspaceError

DOC = Path(__file__).resolve().parents[1] / "docs" / "drivers" / "faults.md"
TIME_SCALE = 0.02


@dataclass
class Scenario:
    name: str
    option: str
    faults: Faults
    expect: str  # "recovered" | "stopped"
    ack_timeout: float = 0.4
    retries: int = 3
    time_scale: float = TIME_SCALE
    busy_interval: float = 0.1
    action: Callable | None = None  # custom run (stop, emergency, unreachable)


@dataclass
class Row:
    scenario: Scenario
    statuses: list[str]
    did: str
    final: str
    verdict: str
    ok: bool
    excerpt: list[str]


def _profile(s: Scenario) -> RobotProfile:
    return replace(
        default_profile(),
        link=LinkSettings(
            ack_timeout=s.ack_timeout, retries=s.retries, error_grace=0.2, home_timeout=2.0
        ),
    )


def _stop_mid_move(drv, em, steps):
    em.time_scale = 0.5
    threading.Timer(0.6, drv.stop).start()
    return [drv.execute(steps[0])]


def _estop_mid_move(drv, em, steps):
    em.time_scale = 0.5
    threading.Timer(0.6, drv.emergency_stop).start()
    reps = [drv.execute(steps[0])]
    return reps + [drv.execute(steps[1])]


def _unreachable(drv, em, steps):
    bad = [*steps, replace(steps[0], index=len(steps), place=(1.45, 0.50))]
    try:
        drv.check_steps(bad)
    except WorkspaceError as exc:
        drv._refusal = str(exc)
        return []
    return [drv.execute(s) for s in bad]


SCENARIOS = [
    Scenario("no fault (baseline)", "", Faults(), "recovered"),
    Scenario("bit flips on the line", "--garble 0.2", Faults(garble=0.2, seed=1), "recovered"),
    Scenario(
        "resend requests for intact lines", "--resend 0.2", Faults(resend=0.2, seed=2), "recovered"
    ),
    Scenario(
        "lost acknowledgements", "--drop-ack 0.15", Faults(drop_ack=0.15, seed=3), "recovered"
    ),
    Scenario("latency", "--delay 0.05", Faults(delay=0.05), "recovered"),
    Scenario(
        "all of the above at once",
        "--garble 0.1 --resend 0.1 --drop-ack 0.1 --delay 0.01",
        Faults(garble=0.1, resend=0.1, drop_ack=0.1, delay=0.01, seed=5),
        "recovered",
    ),
    Scenario(
        "long moves, ack timeout shorter than a move (busy keep-alives)",
        "--time-scale 0.3 (ack timeout 0.3 s, no retries)",
        Faults(),
        "recovered",
        ack_timeout=0.3,
        retries=0,
        time_scale=0.3,
    ),
    Scenario(
        "firmware error on the gripper command",
        "--error-on M280",
        Faults(error_on=("M280",)),
        "stopped",
    ),
    Scenario(
        "port vanishes mid-plan", "--disconnect-after 40", Faults(disconnect_after=40), "stopped"
    ),
    Scenario(
        "firmware goes silent",
        "--delay 5 (ack timeout 0.4 s, 2 retries)",
        Faults(delay=5.0),
        "stopped",
        retries=2,
    ),
    Scenario(
        "operator stop mid-move (stop() from another thread)",
        "-",
        Faults(),
        "stopped",
        action=_stop_mid_move,
    ),
    Scenario("emergency stop mid-move", "-", Faults(), "stopped", action=_estop_mid_move),
    Scenario(
        "plan leaves the workspace",
        "- (a place point at x = 1.45 m)",
        Faults(),
        "stopped",
        action=_unreachable,
    ),
]


def run_scenario(s: Scenario, steps) -> Row:
    prof = _profile(s)
    em = start_emulator(prof, None, time_scale=s.time_scale, busy_interval=s.busy_interval)
    emu = em.emulator
    wire: list[str] = []
    t0 = time.monotonic()
    drv = DeltaSerialDriver(
        em.url,
        prof,
        on_line=lambda d, t: wire.append(
            f"{time.monotonic() - t0:7.3f} {'>>' if d == 'send' else '<<' if d == 'recv' else '--'} {t}"
        ),
    )
    drv._refusal = ""
    try:
        drv.connect()
        drv.home()
        emu.faults = s.faults  # faults start with the plan, after homing
        sent_before = emu.received
        if s.action is not None:
            reports = s.action(drv, emu, steps)
        else:
            reports = []
            for st in steps:  # a failed step ends the run, as the console would
                reports.append(drv.execute(st))
                if reports[-1].status is not StepStatus.DONE:
                    break
        time.sleep(0.05)
        st = drv.link.stats if drv.link else None
        statuses = [r.status.value for r in reports]
        did = []
        if st is not None:
            for label, v in (
                ("retransmissions after an ack timeout", st.retries),
                ("resends on request", st.resends),
                ("lines the firmware already had", st.acked_by_resend),
                ("busy keep-alives", st.busy),
                ("firmware errors", st.errors),
                ("stale replies dropped", st.stale),
            ):
                if v:
                    did.append(f"{v} {label}")
        bad = [r for r in reports if r.status is not StepStatus.DONE]
        if bad:
            did.append(
                f"step {bad[0].step + 1} {bad[0].status.value}: {bad[0].message.split('; state:')[0]}"
            )
        if drv._refusal:
            did.append(f"plan refused before sending: {drv._refusal}")
        emu_pos = drv.profile.calibration.to_table(*emu.position)
        final = (
            f"driver: {drv.state.describe()}; emulator: at ({emu_pos[0]:.3f}, {emu_pos[1]:.3f}, "
            f"{emu_pos[2]:.3f}) m, gripper {'closed' if emu.gripper_closed else 'open'}, "
            f"{'moving' if emu.moving else 'still'}"
            + (", HALTED" if emu.killed else "")
            + (", port closed" if emu.disconnected else "")
        )
        ok, verdict = _verify(s, reports, steps, drv, emu, sent_before)
    finally:
        drv.close()
        em.stop()
    return Row(
        s, statuses, "; ".join(did) or "nothing special", final, verdict, ok, _excerpt(wire, s)
    )


def _verify(s: Scenario, reports, steps, drv, emu, sent_before) -> tuple[bool, str]:
    moves_done = [e for e in emu.events if e.kind == "move"]
    grips_moving = [e for e in emu.events if e.kind == "grip" and e.moving]
    if s.expect == "recovered":
        want = sum(len(moves(step_program(st, drv.profile.motion))) for st in steps)
        ok = (
            len(reports) == len(steps)
            and all(r.status is StepStatus.DONE for r in reports)
            and len(moves_done) == want
            and not grips_moving
        )
        return ok, (
            "recovered: all steps done, each move executed once"
            if ok
            else f"NOT recovered ({len(moves_done)} moves executed, {want} planned)"
        )
    if s.action is _unreachable:
        ok = not reports and emu.received == sent_before and "step" in drv._refusal
        return ok, "stopped cleanly: nothing sent" if ok else "NOT clean"
    last = reports[-1] if reports else None
    first_bad = next((r for r in reports if r.status is not StepStatus.DONE), None)
    ok = first_bad is not None and first_bad.status in (StepStatus.FAILED, StepStatus.INTERRUPTED)
    ok = ok and not emu.moving and not grips_moving
    stop_t = next((e.t for e in emu.events if e.kind in ("quick_stop", "kill", "disconnect")), None)
    if stop_t is not None:
        ok = ok and not any(e.kind == "move" and e.t > stop_t for e in emu.events)
    if drv.state.connected and not drv.state.halted and drv.state.position_ok:
        real = drv.profile.calibration.to_table(*emu.position)
        ok = ok and all(abs(a - b) < 1e-3 for a, b in zip(drv.state.position, real, strict=True))
        known = "position read back"
    else:
        known = "driver marked " + ("halted" if drv.state.halted else "disconnected")
    if last is not None and last.status is StepStatus.DONE:
        ok = False
    return ok, (
        f"stopped cleanly: step {first_bad.step + 1} {first_bad.status.value}, {known}"
        if ok
        else "NOT clean"
    )


def _excerpt(wire: list[str], s: Scenario) -> list[str]:
    keys = ("Resend", "Error", "busy", "ack timeout", "vanished", "M410", "M112", "ok garbled")
    for k, line in enumerate(wire):
        if any(key in line for key in keys) and "M110" not in line:
            return wire[max(0, k - 3) : k + 5]
    return []


def report(rows: list[Row], steps) -> str:
    n_rec = sum(1 for r in rows if r.scenario.expect == "recovered")
    lines = [
        "# Serial driver fault table",
        "",
        "Command: `python -m tools.fault_report` (writes this file).",
        "",
        f"Each row: the emulator (`drivers.emulator`, same as `dbrp emulator`) on a pseudo-terminal, "
        f"the bundled profile with a short ack timeout, homing without faults, then the faults switched on "
        f"and the {len(steps)}-step plan of generated scene `buffers-1` (a stack built, carried and "
        f"taken apart) executed step by step; a failed step ends the run. Emulator time scale "
        f"{TIME_SCALE} unless stated.",
        "",
        "A row is *recovered* only if every step is DONE, the emulator executed each planned move exactly "
        "once and the gripper acted only at rest; *stopped cleanly* only if the step is reported "
        "FAILED/INTERRUPTED (never DONE), nothing moved the arm after the stop/failure, the arm is "
        "still, and the driver's reported position equals the emulator's (or the driver is marked "
        "disconnected/halted).",
        "",
        f"Summary: {sum(r.ok for r in rows)} / {len(rows)} rows as expected "
        f"({sum(r.ok for r in rows if r.scenario.expect == 'recovered')} / {n_rec} recovered, "
        f"{sum(r.ok for r in rows if r.scenario.expect != 'recovered')} / {len(rows) - n_rec} stopped cleanly).",
        "",
        "| fault | option | steps | what the driver did | final state | verdict |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        cell = [
            r.scenario.name,
            f"`{r.scenario.option}`" if r.scenario.option not in ("", "-") else r.scenario.option,
            " ".join(r.statuses) or "none run",
            r.did,
            r.final,
            ("" if r.ok else "**UNEXPECTED** ") + r.verdict,
        ]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cell) + " |")
    lines += [
        "",
        "## Wire excerpts",
        "",
        "First fault-related exchange of each row (`>>` host to firmware, "
        "`<<` firmware to host, `--` link notes; seconds since connect).",
        "",
    ]
    for r in rows:
        if r.excerpt:
            lines += [f"### {r.scenario.name}", "", "```", *r.excerpt, "```", ""]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m tools.fault_report", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("--out", type=Path, default=DOC)
    args = ap.parse_args(argv)
    task = buffer_task(1)
    steps = plan_to_steps(task.scene, task.actions)
    rows = []
    for s in SCENARIOS:
        row = run_scenario(s, steps)
        rows.append(row)
        print(
            f"{'ok ' if row.ok else 'BAD'} {s.name}: {' '.join(row.statuses)} -- {row.verdict}",
            flush=True,
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(report(rows, steps))
    print(f"{sum(r.ok for r in rows)} / {len(rows)} rows as expected; written to {args.out}")
    return 0 if all(r.ok for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())

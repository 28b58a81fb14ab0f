"""Transcript: the serial driver executing a whole plan against ``dbrp emulator`` on a
pseudo-terminal, every line on the wire recorded.

    python -m tools.transcript          # writes docs/drivers/serial_transcript.md

The emulator runs as its own process (``dbrp emulator --pty``), exactly as an operator
would start it; the driver connects to the device path it prints.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

from drivers.delta import DeltaSerialDriver
from drivers.profile import default_profile
from drivers.scenegen import buffer_task
from drivers.steps import plan_to_steps

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "drivers" / "serial_transcript.md"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m tools.transcript", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("--seed", type=int, default=0, help="generated scene (drivers.scenegen) to run")
    ap.add_argument("--time-scale", type=float, default=0.05)
    ap.add_argument("--out", type=Path, default=DOC)
    args = ap.parse_args(argv)
    cmd = [
        sys.executable,
        "-m",
        "dbrp_console.cli",
        "emulator",
        "--pty",
        "--time-scale",
        str(args.time_scale),
        "--busy-interval",
        "0.5",
        "--quiet",
    ]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    wire: list[str] = []
    try:
        port = proc.stdout.readline().strip()
        if not port:
            print(f"the emulator did not start: {proc.stderr.read()}", file=sys.stderr)
            return 1
        task = buffer_task(args.seed)
        steps = plan_to_steps(task.scene, task.actions)
        t0 = time.monotonic()

        def log(direction: str, text: str) -> None:
            arrow = {"send": ">>", "recv": "<<"}.get(direction, "--")
            wire.append(f"{time.monotonic() - t0:8.3f} {arrow} {text}")

        drv = DeltaSerialDriver(port, default_profile(), on_line=log)
        drv.check_steps(steps)
        drv.connect()
        drv.home()
        results = []
        for st in steps:
            wire.append(
                f"{time.monotonic() - t0:8.3f} -- step {st.index + 1}: {st.description}"
                f" (carrying {', '.join(st.carried) or 'nothing'})"
            )
            rep = drv.execute(st)
            results.append((st, rep))
            wire.append(
                f"{time.monotonic() - t0:8.3f} -- step {st.index + 1} {rep.status.value}: {rep.message}"
            )
        drv.close()
    finally:
        proc.terminate()
        proc.wait(timeout=5)
    lines = [
        "# Serial driver transcript: a plan with dynamic buffers over a pseudo-terminal",
        "",
        f"Command: `python -m tools.transcript --seed {args.seed}` (writes this file). It started "
        f"`{' '.join(['dbrp'] + cmd[3:])}` as a separate process, which printed `{port}`; "
        f"`DeltaSerialDriver('{port}', scenes/robots/delta.toml)` connected to it, checked the whole "
        f"plan against the workspace, homed and executed the {len(steps)} steps of generated scene "
        f"`{task.scene.name}`.",
        "",
        "| step | action | carried | status | seconds |",
        "|---|---|---|---|---|",
    ]
    for st, rep in results:
        lines.append(
            f"| {st.index + 1} | {st.description} | {', '.join(st.carried) or '-'} | "
            f"{rep.status.value} | {rep.seconds:.2f} |"
        )
    lines += [
        "",
        f"{sum(r.status.value == 'done' for _, r in results)} / {len(results)} steps done; "
        f"the arm ended at {drv.state.position} m (table frame).",
        "",
        "`>>` host to firmware (line number, command, XOR checksum), `<<` firmware to host, "
        "`--` step boundaries; seconds since the driver opened the port.",
        "",
        "```",
        *wire,
        "```",
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print(f"{len(results)} steps, {len(wire)} lines; written to {args.out}")
    return 0 if all(r.status.value == "done" for _, r in results) else 1


if __name__ == "__main__":
    sys.exit(main())

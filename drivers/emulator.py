"""A firmware emulator for the delta robot: speaks the profile's dialect (Marlin-style
G-code by default), enforces the kinematics and workspace, takes (scaled) real time per
move, reports its position, and injects seeded faults.

The core (:class:`FirmwareEmulator`) knows nothing about ports: a transport
(``drivers.emulator_io``) feeds it bytes and it writes reply lines back, so the same
core runs on a pseudo-terminal, a TCP socket, or in-process under tests.

Like Marlin with ``EMERGENCY_PARSER``, the quick stop and emergency stop are acted on
the moment they arrive, even while a command blocks (``M400``); unnumbered, they get
no ``ok``. A move is queued (``ok`` at once) unless one is still running, in which case
it waits (planner depth 1); ``M400``/``G4``/``G28`` block until motion ends, printing
``echo:busy: processing`` every ``busy_interval`` seconds.
"""

from __future__ import annotations

import math
import queue
import random
import threading
import time
from collections.abc import Callable

from drivers import gcode
from drivers.emulator_model import EmulatorEvent as EmulatorEvent  # re-exported
from drivers.emulator_model import Faults as Faults  # re-exported
from drivers.emulator_model import Motion, move_seconds
from drivers.kinematics import inverse
from drivers.profile import RobotProfile
from drivers.workspace import first_unreachable, reach


class FirmwareEmulator:
    def __init__(
        self,
        profile: RobotProfile,
        faults: Faults | None = None,
        time_scale: float = 1.0,
        busy_interval: float = 2.0,
        max_speed: float | None = None,
    ) -> None:
        if time_scale <= 0:
            raise ValueError(f"--time-scale: must be positive, got {time_scale}")
        self.profile = profile
        self.faults = faults or Faults()
        self.time_scale = time_scale
        self.busy_interval = busy_interval
        self.max_speed = (max_speed or 2.0 * profile.motion.travel_speed) * 1000.0  # mm/s
        self.rng = random.Random(self.faults.seed)
        d = profile.dialect
        self.codes = {
            "home": d.code("home"),
            "move": d.code("move"),
            "wait": d.code("wait"),
            "grip": d.code("grip"),
            "dwell": d.code("dwell"),
            "position": d.code("position"),
            "quick_stop": d.code("quick_stop"),
            "emergency_stop": d.code("emergency_stop"),
            "reset_line": d.code("reset_line"),
        }
        self.events: list[EmulatorEvent] = []
        self.homed = False
        self.killed = False
        self.disconnected = False
        self.gripper_angle = profile.gripper.open_angle
        self.feed = profile.motion.travel_speed * 60000.0  # mm/min
        self.last_n = 0
        self.received = 0
        self._motion = Motion(profile.motion.home, profile.motion.home, 0.0, 0.0)
        self._stop_gen = 0
        self._cond = threading.Condition()
        self._lines: queue.Queue[str | None] = queue.Queue()
        self._buf = b""
        self._write: Callable[[str], None] = lambda line: None
        self._on_disconnect: Callable[[], None] = lambda: None
        self._worker: threading.Thread | None = None
        self._t0 = time.monotonic()
        self.url = ""  # set by the transport it runs on

    # ------------------------------------------------------------------ wiring
    def attach(self, write: Callable[[str], None], on_disconnect: Callable[[], None]) -> None:
        """Give the core its output (one reply line per call) and the port's hang-up."""
        self._write = write
        self._on_disconnect = on_disconnect

    def start(self) -> None:
        self._worker = threading.Thread(target=self._work, name="emulator-worker", daemon=True)
        self._worker.start()

    def shutdown(self) -> None:
        self._lines.put(None)
        with self._cond:
            self._stop_gen += 1
            self._cond.notify_all()

    # ------------------------------------------------------------------ state
    @property
    def position(self) -> tuple[float, float, float]:
        with self._cond:
            return self._motion.at(time.monotonic())

    @property
    def moving(self) -> bool:
        with self._cond:
            return time.monotonic() < self._motion.t1

    @property
    def gripper_closed(self) -> bool:
        g = self.profile.gripper
        return abs(self.gripper_angle - g.close_angle) < abs(self.gripper_angle - g.open_angle)

    def _event(self, kind: str, detail: str) -> None:
        now = time.monotonic()
        with self._cond:
            pos, moving = self._motion.at(now), now < self._motion.t1
        self.events.append(EmulatorEvent(now - self._t0, kind, detail, pos, moving))

    # ------------------------------------------------------------------ input
    def feed_bytes(self, data: bytes) -> None:
        """Bytes from the port. Emergency commands act at once; the rest is queued."""
        self._buf += data
        while b"\n" in self._buf:
            raw, self._buf = self._buf.split(b"\n", 1)
            line = raw.decode("ascii", "replace").strip().strip("\r")
            if not line:
                continue
            f = gcode.unframe(line)
            code = gcode.words(f.command)[0]
            if f.n is None and code == self.codes["quick_stop"]:
                self._quick_stop("out of band")
            elif f.n is None and code == self.codes["emergency_stop"]:
                self._kill("out of band")
            else:
                self._lines.put(line)

    def _quick_stop(self, how: str) -> None:
        now = time.monotonic()
        with self._cond:
            here = self._motion.at(now)
            self._motion = Motion(here, here, now, now)
            self._stop_gen += 1
            self._cond.notify_all()
        self._event("quick_stop", how)
        self._reply("echo:quick stop: motion halted, queue flushed")

    def _kill(self, how: str) -> None:
        self._quick_stop(how)
        self.killed = True
        self._event("kill", how)
        self._reply("Error:Printer halted. kill() called!")

    # ------------------------------------------------------------------ output
    def _reply(self, line: str) -> None:
        if not self.disconnected:
            self._write(line)

    def _ok(self) -> None:
        self._reply("ok")

    def _disconnect(self) -> None:
        self.disconnected = True
        self._event("disconnect", f"port closed after {self.received} lines")
        self._on_disconnect()

    # ------------------------------------------------------------------ worker
    def _work(self) -> None:
        while True:
            line = self._lines.get()
            if line is None or self.disconnected:
                return
            try:
                self._handle(line)
            except Exception as exc:  # a bug here must not kill the port silently
                self._reply(f"Error:emulator fault: {exc}")
                self._ok()

    def _wait_motion(self, until: float | None = None) -> bool:
        """Block until motion ends (or ``until``), with busy keep-alives; False when a
        quick stop happened meanwhile."""
        gen = self._stop_gen
        last_busy = time.monotonic()
        while True:
            with self._cond:
                now = time.monotonic()
                end = self._motion.t1 if until is None else max(until, self._motion.t1)
                if now >= end or self._stop_gen != gen or self.killed:
                    return self._stop_gen == gen
                self._cond.wait(
                    min(end - now, max(0.0, last_busy + self.busy_interval - now), 0.05) + 1e-4
                )
            if time.monotonic() - last_busy >= self.busy_interval:
                last_busy = time.monotonic()
                self._reply("echo:busy: processing")

    def _handle(self, line: str) -> None:
        self.received += 1
        fa = self.faults
        if fa.disconnect_after is not None and self.received > fa.disconnect_after:
            self._disconnect()
            return
        if self.killed:
            return  # a halted Marlin answers nothing until reset
        # One draw per fault per line, always in this order, so a seed replays exactly.
        r_drop, r_garble, r_where, r_resend = (self.rng.random() for _ in range(4))
        if fa.delay:
            time.sleep(fa.delay)
        f = gcode.unframe(line)
        code, params = gcode.words(f.command)
        garble_in = r_garble < fa.garble and r_where < 0.5
        garble_out = r_garble < fa.garble and not garble_in
        if f.n is not None or f.has_checksum:
            if not f.checksum_ok or garble_in:
                if garble_in:
                    self._event("fault", f"garbled on arrival: {line}")
                self._reply(f"Error:checksum mismatch, Last Line: {self.last_n}")
                self._reply(f"Resend: {self.last_n + 1}")
                self._ok()
                return
            if code != self.codes["reset_line"] and f.n != self.last_n + 1:
                self._reply(
                    f"Error:Line Number is not Last Line Number+1, Last Line: {self.last_n}"
                )
                self._reply(f"Resend: {self.last_n + 1}")
                self._ok()
                return
            if r_resend < fa.resend:
                self._event("fault", f"resend requested for intact line N{f.n}")
                self._reply(
                    f"Error:Line Number is not Last Line Number+1, Last Line: {self.last_n}"
                )
                self._reply(f"Resend: {self.last_n + 1}")
                self._ok()
                return
            self.last_n = f.n if f.n is not None else self.last_n
        if code in {c.upper() for c in fa.error_on}:
            self._event("fault", f"injected error on {code}")
            self._reply(f"Error:{code} failed (injected fault)")
            self._ok()
            return
        send_ok = self._run(code, params, f.command)
        if not send_ok:
            return
        if r_drop < fa.drop_ack:
            self._event("fault", f"ok dropped for {f.command}")
            return
        if garble_out:
            bad = "".join(
                chr(ord(c) ^ (1 << self.rng.randrange(5))) if k == 0 else c
                for k, c in enumerate("ok")
            )
            self._event("fault", f"ok garbled to {bad!r} for {f.command}")
            self._reply(bad)
            return
        self._ok()

    # ------------------------------------------------------------------ commands
    def _run(self, code: str, p: dict[str, float], command: str) -> bool:
        """Execute one command; True when an ok should follow."""
        c = self.codes
        if code == c["reset_line"]:
            self.last_n = int(p.get("N", 0))
            return True
        if code == c["home"]:
            ok = self._wait_motion()
            if not ok:
                return True
            here = self.position
            dist = math.dist(here, self.profile.motion.home) if self.homed else 400.0
            self._start_move(self.profile.motion.home, self.max_speed / 2, dist)
            self._wait_motion()
            self.homed = True
            self._event("home", "homed")
            return True
        if code == c["move"] or code in ("G0", "G1"):
            return self._move(p)
        if code == c["wait"]:
            self._wait_motion()
            return True
        if code == c["dwell"]:
            if self._wait_motion():
                ms = p.get("P", p.get("S", 0.0) * 1000.0)
                self._wait_motion(until=time.monotonic() + ms / 1000.0 * self.time_scale)
            return True
        if code == c["grip"]:
            self.gripper_angle = p.get("S", self.gripper_angle)
            self._event(
                "grip",
                f"gripper to {self.gripper_angle:.0f} deg "
                f"({'closed' if self.gripper_closed else 'open'})",
            )
            return True
        if code == c["position"]:
            x, y, z = self.position
            ang = inverse(self.profile.geometry, x, y, z)
            self._reply(
                f"X:{x:.2f} Y:{y:.2f} Z:{z:.2f} E:0.00 Count A:{ang[0]:.2f} B:{ang[1]:.2f} C:{ang[2]:.2f}"
            )
            return True
        if code == c["quick_stop"]:
            self._quick_stop("queued")
            return True
        if code == c["emergency_stop"]:
            self._kill("queued")
            return False
        self._reply(f'echo:Unknown command: "{command}"')
        return True

    def _start_move(self, target, speed_mm_s: float, dist: float | None = None) -> None:
        now = time.monotonic()
        with self._cond:
            here = self._motion.at(now)
            dist = math.dist(here, target) if dist is None else dist
            secs = (
                move_seconds(dist, speed_mm_s, self.profile.motion.acceleration * 1000.0)
                * self.time_scale
            )
            self._motion = Motion(here, tuple(target), now, now + secs)
            self._cond.notify_all()

    def _move(self, p: dict[str, float]) -> bool:
        if not self.homed:
            self._reply("Error:Home XYZ first (G28) before moving")
            return True
        if not self._wait_motion():  # planner depth 1: wait for the running move
            self._reply("echo:move discarded by quick stop")
            return True
        here = self.position
        target = (p.get("X", here[0]), p.get("Y", here[1]), p.get("Z", here[2]))
        if "F" in p:
            if p["F"] <= 0:
                self._reply(f"Error:bad feed rate F{p['F']:g}")
                return True
            self.feed = p["F"]
        r = reach(self.profile, target)
        if not r.ok:
            self._reply(
                f"Error:Move out of reach: X{target[0]:.2f} Y{target[1]:.2f} Z{target[2]:.2f}: {r.reason}"
            )
            return True
        bad = first_unreachable(self.profile, here, target)
        if bad is not None:
            self._reply(
                f"Error:Move leaves the workspace near X{bad[0]:.2f} Y{bad[1]:.2f} Z{bad[2]:.2f}"
            )
            return True
        self._start_move(target, min(self.feed / 60.0, self.max_speed))
        self._event(
            "move", f"to X{target[0]:.2f} Y{target[1]:.2f} Z{target[2]:.2f} F{self.feed:.0f}"
        )
        return True

"""A G-code link over pyserial: one command in flight, numbered and checksummed lines,
``Resend:`` handling, ``busy:`` keep-alives, bounded retries, firmware errors and a
vanished port, each turned into a clear exception.

Any pyserial URL works (``/dev/ttyACM0``, ``/dev/pts/5``, ``socket://127.0.0.1:5000``,
``loop://``). A reader thread owns the receive side; :meth:`GcodeLink.send_now` writes
out of band (quick stop, emergency stop) without waiting for the command in flight.

Reply rules (Marlin's host protocol):

- ``ok`` acknowledges the line in flight;
- ``busy: processing`` says the firmware is still working: the deadline restarts;
- ``Error:checksum mismatch`` / ``Error:Line Number ...`` then ``Resend: n`` then ``ok``:
  the ``ok`` belongs to the resend request, not to a command. ``n`` equal to the line in
  flight means "send it again"; ``n`` one past it means the firmware already took the
  line (its ``ok`` was lost on the way), so it counts as acknowledged;
- any other ``Error:`` is a firmware fault: the trailing ``ok`` (if any, within
  ``error_grace``) is consumed and :class:`FirmwareError` raised;
- nothing within ``ack_timeout``: the same line is sent again, at most ``retries`` times.
"""

from __future__ import annotations

import contextlib
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import serial

from drivers import gcode
from drivers.base import DriverError
from drivers.profile import LinkSettings


class LinkError(DriverError):
    """The link failed; the message says which command and why."""


class LinkTimeout(LinkError):
    pass


class FirmwareError(LinkError):
    def __init__(self, command: str, line: str) -> None:
        self.command = command
        self.line = line
        super().__init__(f"firmware refused {command!r}: {line}")


class PortLost(LinkError):
    pass


@dataclass
class LinkStats:
    sent: int = 0
    retries: int = 0
    resends: int = 0
    busy: int = 0
    acked_by_resend: int = 0
    errors: int = 0
    stale: int = 0


@dataclass
class Reply:
    n: int
    command: str
    lines: list[str] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def text(self) -> str:
        return " | ".join(self.lines + ["ok"])


LineCallback = Callable[[str, str], None]  # (direction "send" | "recv" | "note", text)
_ABORT = "\x00abort"  # queued by abort(): the command in flight gives up at once


class GcodeLink:
    def __init__(
        self,
        url: str,
        baud: int = 250000,
        settings: LinkSettings | None = None,
        on_line: LineCallback | None = None,
    ) -> None:
        self.url = url
        self.baud = baud
        self.settings = settings or LinkSettings()
        self.on_line = on_line
        self.stats = LinkStats()
        self.lost: str | None = None
        self._port: serial.SerialBase | None = None
        self._rx: queue.Queue[str | None] = queue.Queue()
        self._cmd_lock = threading.Lock()
        self._write_lock = threading.Lock()
        self._closing = threading.Event()
        self._reader: threading.Thread | None = None
        self._next_n = 1
        self._abort_reason = ""

    # ------------------------------------------------------------------ lifecycle
    def open(self) -> None:
        try:
            self._port = serial.serial_for_url(
                self.url, baudrate=self.baud, timeout=0.05, write_timeout=2.0
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError(f"cannot open serial port {self.url!r}: {exc}") from None
        self._reader = threading.Thread(
            target=self._read_loop, name=f"gcode-rx {self.url}", daemon=True
        )
        self._reader.start()

    def close(self) -> None:
        self._closing.set()
        if self._reader is not None:
            self._reader.join(timeout=1.0)
        if self._port is not None:
            with contextlib.suppress(serial.SerialException, OSError):
                self._port.close()
        self._port = None

    @property
    def is_open(self) -> bool:
        return self._port is not None and self.lost is None

    # ------------------------------------------------------------------ I/O
    def _note(self, direction: str, text: str) -> None:
        if self.on_line is not None:
            self.on_line(direction, text)

    def _read_loop(self) -> None:
        buf = b""
        port = self._port
        assert port is not None  # the reader thread starts after the port opened
        while not self._closing.is_set():
            try:
                chunk = port.read(max(1, port.in_waiting))
            except (
                Exception
            ) as exc:  # pyserial raises SerialException, OSError, TypeError on a dead fd
                if not self._closing.is_set():
                    self.lost = f"serial port {self.url} vanished ({exc})"
                    self._note("note", self.lost)
                    self._rx.put(None)
                return
            if not chunk:
                continue
            buf += chunk
            while b"\n" in buf:
                raw, buf = buf.split(b"\n", 1)
                text = raw.decode("ascii", "replace").strip()
                if text:
                    self._note("recv", text)
                    self._rx.put(text)

    def _write(self, text: str) -> None:
        if self.lost:
            raise PortLost(self.lost)
        if self._port is None:
            raise LinkError(f"serial port {self.url!r} is not open")
        try:
            with self._write_lock:
                self._note("send", text)
                self._port.write((text + "\n").encode("ascii"))
        except Exception as exc:
            self.lost = self.lost or f"serial port {self.url} vanished while writing ({exc})"
            raise PortLost(self.lost) from None

    def send_now(self, command: str) -> None:
        """Write ``command`` unnumbered at once, ahead of anything queued (out of band)."""
        self._write(command)

    def abort(self, reason: str) -> None:
        """Make the command in flight (if any) raise :class:`LinkError` now, e.g. after an
        emergency stop, when no acknowledgement will ever come."""
        self._abort_reason = reason
        self._rx.put(_ABORT)

    def _drain_stale(self) -> None:
        while True:
            try:
                item = self._rx.get_nowait()
            except queue.Empty:
                return
            if item is None:
                raise PortLost(self.lost or f"serial port {self.url} vanished")
            if item == _ABORT:
                continue
            self.stats.stale += 1
            self._note("note", f"stale reply ignored: {item}")

    # ------------------------------------------------------------------ commands
    def reset_numbering(self, template: str = "M110 N{n}") -> Reply:
        """Tell the firmware the next line is N1 (``M110``), sent as line N0."""
        with self._cmd_lock:
            self._next_n = 0
        return self.command(template.format(n=0))

    def command(self, command: str, timeout: float | None = None) -> Reply:
        """Send one command and wait for its acknowledgement."""
        with self._cmd_lock:
            return self._command(command, timeout or self.settings.ack_timeout)

    def _command(self, command: str, timeout: float) -> Reply:
        if self.lost:
            raise PortLost(self.lost)
        self._drain_stale()
        n = self._next_n
        line = gcode.frame(n, command)
        t_start = time.monotonic()
        self._write(line)
        self.stats.sent += 1
        deadline = t_start + timeout
        attempts = 0
        lines: list[str] = []
        after_resend: str | None = None  # None | "again" | "taken": how to treat the next ok
        error: str | None = None
        error_deadline = 0.0
        while True:
            now = time.monotonic()
            if error is not None and now >= error_deadline:
                self.stats.errors += 1
                self._next_n = n + 1
                raise FirmwareError(command, error)
            wait = (min(deadline, error_deadline) if error is not None else deadline) - now
            try:
                item = self._rx.get(timeout=max(0.0, min(wait, 0.05)))
            except queue.Empty:
                if time.monotonic() < deadline:
                    continue
                if after_resend == "taken":
                    break  # the firmware said it has the line; its ok never came
                if attempts >= self.settings.retries:
                    raise LinkTimeout(
                        f"no acknowledgement for line N{n} {command!r} from {self.url} after "
                        f"{attempts} retries ({timeout:g} s each)"
                    ) from None
                attempts += 1
                self.stats.retries += 1
                self._note(
                    "note",
                    f"ack timeout on N{n}: sending it again ({attempts}/{self.settings.retries})",
                )
                self._write(line)
                after_resend = None
                deadline = time.monotonic() + timeout
                continue
            if item is None:
                raise PortLost(self.lost or f"serial port {self.url} vanished")
            if item == _ABORT:
                raise LinkError(f"line N{n} {command!r} abandoned: {self._abort_reason}")
            if gcode.is_busy(item):
                self.stats.busy += 1
                deadline = time.monotonic() + timeout
                continue
            m = gcode.resend_line(item)
            if m is not None:
                if m == n:
                    self.stats.resends += 1
                    after_resend = "again"
                elif m == n + 1:
                    self.stats.acked_by_resend += 1
                    after_resend = "taken"
                else:
                    raise LinkError(
                        f"firmware asked to resend line {m} while line N{n} {command!r} "
                        f"is the one in flight; the link is out of step"
                    )
                deadline = time.monotonic() + timeout
                continue
            if gcode.is_line_error(item):
                continue
            if gcode.is_error(item):
                error, error_deadline = item, time.monotonic() + self.settings.error_grace
                continue
            if gcode.is_ok(item):
                if error is not None:
                    self.stats.errors += 1
                    self._next_n = n + 1
                    raise FirmwareError(command, error)
                if after_resend == "again":
                    after_resend = None
                    self._write(line)
                    deadline = time.monotonic() + timeout
                    continue
                break  # our ok, or the ok of a resend request for a line already taken
            lines.append(item)
        self._next_n = n + 1
        return Reply(n=n, command=command, lines=lines, seconds=time.monotonic() - t_start)

"""Transports for the firmware emulator: a pseudo-terminal or a loopback TCP port.

``start_emulator(...)`` runs the core on a transport in background threads and returns
the URL to give pyserial (``/dev/pts/N`` or ``socket://127.0.0.1:PORT``).
"""

from __future__ import annotations

import contextlib
import os
import select
import socket
import threading
import tty
from dataclasses import dataclass

from drivers.emulator import Faults, FirmwareEmulator
from drivers.profile import RobotProfile, default_profile


class _Transport:
    """What both transports share: one writer at a time, writes after close or to a
    gone client dropped silently (the emulator never dies of its client), close once."""

    def __init__(self) -> None:
        self._closed = threading.Event()
        self._wlock = threading.Lock()

    def _send(self, data: bytes) -> None:  # the transport's raw write
        raise NotImplementedError

    def _release(self) -> None:  # free the transport's descriptors
        raise NotImplementedError

    def write(self, line: str) -> None:
        if self._closed.is_set():
            return
        try:
            with self._wlock:
                self._send((line + "\n").encode("ascii", "replace"))
        except OSError:
            pass

    def close(self) -> None:
        if self._closed.is_set():
            return
        self._closed.set()
        self._release()


class PtyTransport(_Transport):
    """The emulator holds the master side; clients open :attr:`path` (the slave)."""

    def __init__(self) -> None:
        super().__init__()
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line discipline: bytes pass untouched
        self.path = os.ttyname(self._slave)
        self.url = self.path

    def serve(self, emu: FirmwareEmulator) -> None:
        while not self._closed.is_set():
            try:
                ready, _, _ = select.select([self.master], [], [], 0.05)
            except (OSError, ValueError):
                return
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                if self._closed.is_set():
                    return
                continue  # EIO while no client has the slave open
            if data:
                emu.feed_bytes(data)

    def _send(self, data: bytes) -> None:
        os.write(self.master, data)

    def _release(self) -> None:
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)


class TcpTransport(_Transport):
    """Listens on 127.0.0.1 only; one client at a time (``socket://127.0.0.1:PORT``)."""

    def __init__(self, port: int = 0) -> None:
        super().__init__()
        self._srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._srv.bind(("127.0.0.1", port))
        self._srv.listen(1)
        self._srv.settimeout(0.1)
        self.port = self._srv.getsockname()[1]
        self.url = f"socket://127.0.0.1:{self.port}"
        self.path = self.url
        self._client: socket.socket | None = None

    def serve(self, emu: FirmwareEmulator) -> None:
        while not self._closed.is_set():
            try:
                conn, _ = self._srv.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            conn.settimeout(0.05)
            self._client = conn
            while not self._closed.is_set():
                try:
                    data = conn.recv(4096)
                except TimeoutError:
                    continue
                except OSError:
                    break
                if not data:
                    break
                emu.feed_bytes(data)
            self._client = None
            conn.close()

    def _send(self, data: bytes) -> None:
        c = self._client
        if c is not None:  # no client yet (or it left): the line has nobody to reach
            c.sendall(data)

    def _release(self) -> None:
        c = self._client
        if c is not None:
            with contextlib.suppress(OSError):
                c.shutdown(socket.SHUT_RDWR)
            c.close()
        self._srv.close()


@dataclass
class RunningEmulator:
    emulator: FirmwareEmulator
    transport: PtyTransport | TcpTransport
    thread: threading.Thread

    @property
    def url(self) -> str:
        return self.transport.url

    def stop(self) -> None:
        self.emulator.shutdown()
        self.transport.close()
        self.thread.join(timeout=1.0)

    def __enter__(self) -> RunningEmulator:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def start_emulator(
    profile: RobotProfile | None = None,
    faults: Faults | None = None,
    time_scale: float = 1.0,
    busy_interval: float = 2.0,
    tcp_port: int | None = None,
) -> RunningEmulator:
    """Run an emulator in background threads on a new pty (default) or a TCP port."""
    profile = profile or default_profile()
    emu = FirmwareEmulator(profile, faults, time_scale=time_scale, busy_interval=busy_interval)
    transport: PtyTransport | TcpTransport = (
        PtyTransport() if tcp_port is None else TcpTransport(tcp_port)
    )
    emu.attach(transport.write, transport.close)
    emu.url = transport.url
    emu.start()
    th = threading.Thread(target=transport.serve, args=(emu,), name="emulator-io", daemon=True)
    th.start()
    return RunningEmulator(emu, transport, th)

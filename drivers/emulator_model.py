"""The firmware emulator's plain parts: the seeded fault settings (``Faults``), one
move in progress (``Motion``), the event log entry (``EmulatorEvent``) and the time a
trapezoidal move takes. :mod:`drivers.emulator` runs them and re-exports them."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Faults:
    """Fault injection: probabilities are per command, drawn from ``random.Random(seed)``."""

    drop_ack: float = 0.0  # run the command, never send its ok
    garble: float = (
        0.0  # flip a bit: half the time in the received line (checksum error), else in the ok
    )
    resend: float = 0.0  # ask for the line again although it arrived intact
    delay: float = 0.0  # seconds of latency before every reply
    error_on: tuple[str, ...] = ()  # command words answered with an Error: line (not run)
    disconnect_after: int | None = None  # the port vanishes when this many more lines arrive
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("drop_ack", "garble", "resend"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(
                    f"--{name.replace('_', '-')}: a probability must be in [0, 1], got {v}"
                )
        if self.delay < 0:
            raise ValueError(f"--delay: must not be negative, got {self.delay}")
        if self.disconnect_after is not None and self.disconnect_after < 0:
            raise ValueError(
                f"--disconnect-after: must not be negative, got {self.disconnect_after}"
            )


@dataclass
class Motion:
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    t0: float
    t1: float

    def at(self, now: float) -> tuple[float, float, float]:
        if now >= self.t1 or self.t1 <= self.t0:
            return self.end
        f = (now - self.t0) / (self.t1 - self.t0)
        return tuple(a + f * (b - a) for a, b in zip(self.start, self.end, strict=True))  # type: ignore[return-value]


@dataclass
class EmulatorEvent:
    """What the emulator did, for tests and fault reports."""

    t: float
    kind: str  # "move", "grip", "home", "quick_stop", "kill", "fault", "disconnect", ...
    detail: str
    position: tuple[float, float, float] | None = None
    moving: bool = False


def move_seconds(dist_mm: float, speed_mm_s: float, accel_mm_s2: float) -> float:
    """Time of a trapezoidal (or triangular) velocity profile over ``dist_mm``."""
    if dist_mm <= 0:
        return 0.0
    d_acc = speed_mm_s**2 / accel_mm_s2
    if dist_mm >= d_acc:
        return dist_mm / speed_mm_s + speed_mm_s / accel_mm_s2
    return 2.0 * math.sqrt(dist_mm / accel_mm_s2)

"""Shared fixtures: a firmware emulator on a pseudo-terminal and a driver connected to it."""

from __future__ import annotations

from dataclasses import replace

import pytest

from drivers.delta import DeltaSerialDriver
from drivers.emulator import Faults
from drivers.emulator_io import start_emulator
from drivers.profile import LinkSettings, default_profile

FAST = 0.02  # emulator time scale: a 1 m move takes ~70 ms


def fast_profile(ack_timeout: float = 0.4, retries: int = 3, error_grace: float = 0.2):
    return replace(
        default_profile(),
        link=LinkSettings(
            ack_timeout=ack_timeout, retries=retries, error_grace=error_grace, home_timeout=1.0
        ),
    )


@pytest.fixture
def rig():
    """``rig(faults=..., profile=..., busy_interval=...) -> (emulator core, driver, log)``;
    everything started is stopped afterwards."""
    started = []

    def make(
        faults: Faults | None = None,
        profile=None,
        busy_interval: float = 0.1,
        time_scale: float = FAST,
        tcp: bool = False,
        home: bool = True,
    ):
        profile = profile or fast_profile()
        em = start_emulator(
            profile,
            faults,
            time_scale=time_scale,
            busy_interval=busy_interval,
            tcp_port=0 if tcp else None,
        )
        log: list[tuple[str, str]] = []
        drv = DeltaSerialDriver(em.url, profile, on_line=lambda d, t: log.append((d, t)))
        started.append((em, drv))
        drv.connect()
        if home:
            drv.home()
        return em.emulator, drv, log

    yield make
    for em, drv in started:
        drv.close()
        em.stop()

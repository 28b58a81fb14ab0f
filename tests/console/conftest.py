"""Shared set-up for the console tests: the demo scene and sessions on a test-double robot."""

from __future__ import annotations

from pathlib import Path

import pytest

from dbrp_console.session import ConnectConfig, Session
from planning.scene_io import load_scene
from tests.console.fakes import FakeDriver

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "scenes" / "demo.scene.json"


@pytest.fixture
def demo_scene():
    return load_scene(DEMO)


@pytest.fixture
def make_session(tmp_path):
    made = []

    def make(name: str = "session", driver=None, **cfg) -> Session:
        s = Session.create(
            tmp_path / name, ConnectConfig(driver="serial", port="fake", task=str(DEMO), **cfg)
        )
        s.attach_driver(driver or FakeDriver())
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()

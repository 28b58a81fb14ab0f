"""The robot profile's ``[table]``: what a session with no task scene works on. The
bundled profile's table, the defaults when the section is absent, and every fault named
by file and field."""

from __future__ import annotations

import tomllib

import pytest

from drivers.profile import ProfileError, TableSettings, load_profile, profile_from_dict
from planning.resources import bundled_file


def _data() -> dict:
    return tomllib.loads(bundled_file("robots", "delta.toml").read_text())


def test_bundled_table_and_the_defaults():
    t = load_profile().table
    assert t == TableSettings((1.0, 1.0), 0.01, "stationary", (0.5, 0.5), 0.2)
    # the home on the table is where motion.home puts the tool
    prof = load_profile()
    x, y, _ = prof.calibration.to_table(*prof.motion.home)
    assert (round(x, 6), round(y, 6)) == t.home
    data = _data()
    del data["table"]
    assert profile_from_dict(data, "p.toml").table == TableSettings()


@pytest.mark.parametrize(
    ("field", "value", "why"),
    [
        ("mode", "flying", "table.mode: expected one of ('stationary', 'mobile'), got 'flying'"),
        ("size", [1.0], "table.size: expected a list of 2 numbers, got [1.0]"),
        ("size", [0.0, 1.0], "table.size: must be positive, got [0.0, 1.0]"),
        ("resolution", 2.0, "table.resolution: 2.0 m is larger than the table"),
        ("home", [1.5, 0.5], "table.home: [1.5, 0.5] is off the table [1.0, 1.0] m"),
        ("pick_place_cost", -1, "table.pick_place_cost: expected a number >= 0, got -1"),
        ("colour", "red", "table.colour: unknown field"),
    ],
)
def test_table_faults_name_the_field(field, value, why):
    data = _data()
    data["table"][field] = value
    with pytest.raises(ProfileError) as err:
        profile_from_dict(data, "lab.toml")
    assert str(err.value).startswith("lab.toml: ") and why in str(err.value)


@pytest.mark.parametrize(
    ("field", "value", "why"),
    [
        ("close_angle", 500, "gripper.close_angle: expected servo degrees 0..180, got 500"),
        ("open_angle", -5, "gripper.open_angle: expected servo degrees 0..180, got -5"),
        ("dwell_ms", -1, "gripper.dwell_ms: must not be negative, got -1"),
    ],
)
def test_gripper_faults_name_the_field(field, value, why):
    data = _data()
    data["gripper"][field] = value
    with pytest.raises(ProfileError) as err:
        profile_from_dict(data, "lab.toml")
    assert str(err.value).startswith("lab.toml: ") and why in str(err.value)

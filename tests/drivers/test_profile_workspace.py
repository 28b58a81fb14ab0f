"""Robot profiles (clear errors naming file and field) and the workspace check."""

import numpy as np
import pytest

from drivers.base import Step
from drivers.profile import ProfileError, default_profile_path, load_profile
from drivers.workspace import WorkspaceError, check_steps, reach, reachable_mask

PROFILE = load_profile()


def test_bundled_profile_reaches_the_whole_1m_table_up_to_450mm():
    xs = np.linspace(0.0, 1.0, 41)
    X, Y, Z = np.meshgrid(xs, xs, np.linspace(0.0, 0.45, 10), indexing="ij")
    pts = np.array(
        [
            PROFILE.calibration.to_robot(x, y, z)
            for x, y, z in zip(X.ravel(), Y.ravel(), Z.ravel(), strict=True)
        ]
    )
    assert reachable_mask(PROFILE, pts).all()


def test_far_above_the_table_corner_is_out_of_reach_with_reason():
    r = reach(PROFILE, PROFILE.calibration.to_robot(1.0, 1.0, 0.7))
    assert not r.ok and ("arm" in r.reason)


def test_calibration_round_trip_with_rotation(tmp_path):
    text = default_profile_path().read_text().replace("rotation_deg = 0.0", "rotation_deg = 30.0")
    p = tmp_path / "r.toml"
    p.write_text(text)
    cal = load_profile(p).calibration
    back = cal.to_table(*cal.to_robot(0.3, 0.8, 0.1))
    np.testing.assert_allclose(back, (0.3, 0.8, 0.1), atol=1e-12)


@pytest.mark.parametrize(
    "old,new,expect",
    [
        ("forearm = 1100.0", "forearm = -3", "geometry.forearm"),
        ("forearm = 1100.0", "", "geometry.forearm: missing"),
        ("joint_max_deg = 95.0", "joint_max_deg = -70.0", "limits"),
        ("origin = [-500.0, -500.0]", 'origin = "x"', "calibration.origin"),
        ('wait = "M400"', 'wait = "M400 {bogus}"', "dialect.wait"),
        ("baud = 250000", "baud = true", "port.baud"),
        ("[motion]", "[motion]\nhome = 3", "motion.home"),
    ],
)
def test_bad_profile_names_file_and_field(tmp_path, old, new, expect):
    text = default_profile_path().read_text()
    assert old in text
    if new.startswith("[motion]"):
        text = text.replace("home = [0.0, 0.0, -850.0]", "").replace(old, new)
    else:
        text = text.replace(old, new)
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ProfileError) as err:
        load_profile(p)
    assert str(p) in str(err.value) and expect in str(err.value)


def test_unreadable_and_non_toml_profiles(tmp_path):
    with pytest.raises(ProfileError, match="cannot read"):
        load_profile(tmp_path / "nope.toml")
    p = tmp_path / "x.toml"
    p.write_text("[geometry\n")
    with pytest.raises(ProfileError, match="not valid TOML"):
        load_profile(p)


def _step(i, pick, place, travel=0.2):
    return Step(
        index=i,
        object=f"o{i}",
        kind="move",
        pick=pick,
        place=place,
        pick_z=0.02,
        place_z=0.0,
        travel_z=travel,
        pick_base_z=0.0,
    )


def test_plan_check_names_step_and_point():
    ok = [_step(0, (0.1, 0.1), (0.9, 0.9)), _step(1, (0.5, 0.5), (0.2, 0.8))]
    check_steps(ok, PROFILE)
    bad = ok + [_step(2, (0.5, 0.5), (1.6, 0.5))]
    with pytest.raises(WorkspaceError) as err:
        check_steps(bad, PROFILE)
    assert err.value.step == 2
    assert "step 3" in str(err.value) and "over place" in str(err.value)


def test_segment_leaving_the_workspace_is_caught_even_when_ends_are_reachable():
    # With joints limited to 10..60 deg the workspace is not convex: both ends of this
    # segment are reachable, its middle is not. The sampler must find the gap.
    from dataclasses import replace

    from drivers.workspace import first_unreachable

    prof = replace(PROFILE, joint_min=10.0, joint_max=60.0)
    a, b = (-330.0, 378.0, -1275.0), (-342.0, 141.0, -1270.0)
    assert reach(prof, a).ok and reach(prof, b).ok
    mid = tuple((np.array(a) + np.array(b)) / 2)
    assert not reach(prof, mid).ok
    bad = first_unreachable(prof, a, b)
    assert bad is not None and not reach(prof, tuple(bad)).ok
    assert first_unreachable(PROFILE, a, b) is None  # the full joint range covers it

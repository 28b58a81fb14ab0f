"""``tools.track_probe``: with one slot it is the shipped tracked DP exactly, and with
every object tracked at once it stays below the optimum (exhaustive search)."""

from pathlib import Path

import pytest

from planning.problem import compile_problem
from planning.scene_io import load_scene
from planning.state import initial_state
from tools.track_probe import bound_slots

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.mark.parametrize("sid", [0, 1, 2, 3])
def test_one_slot_is_the_shipped_tracked_dp(sid):
    p = compile_problem(load_scene(f"{DATA / 'paper_phi0.5_g100.100_n5.jsonl'}#{sid}"))
    one, shipped = bound_slots(p, 1)
    assert one == pytest.approx(shipped, abs=1e-9)


def test_all_tracked_at_once_is_still_below_the_optimum():
    """Three boxes in a cycle of swaps: two must be put aside, and both buffers are priced
    at once; the optimum comes from exhaustive search on the tiny grid."""
    from tests.planning.helpers import obj, optimal_costs, tiny_scene

    scene = tiny_scene(
        [
            obj("box-1", "box", (0, 0), (0, 3)),
            obj("box-2", "box", (0, 3), (2, 3)),
            obj("box-3", "box", (2, 3), (0, 0)),
        ]
    )
    p = compile_problem(scene, "ds")
    optimum = optimal_costs(p)[initial_state(p).key][1]
    for slots in (1, 2, 3):
        value, shipped = bound_slots(p, slots)
        assert value <= optimum + 1e-9
    assert shipped <= optimum + 1e-9

"""The closed loop's comparison of the seen table with the believed one."""

from __future__ import annotations

from dbrp_console.pipeline.verify import TableObject, believed_after, compare
from planning.plan import Action
from planning.scene import Placement, Scene, SceneObject

BELIEVED = [
    TableObject("bowl-1", "bowl", (0.20, 0.20), None, (0.12, 0.12)),
    TableObject("apple-1", "apple", (0.20, 0.20), "bowl-1", (0.08, 0.08)),
    TableObject("fork-1", "fork", (0.60, 0.60), None, (0.15, 0.03)),
    TableObject("fork-2", "fork", (0.30, 0.70), None, (0.15, 0.03)),
]


def seen(*changes) -> list[TableObject]:
    """The believed table as perception would name it (its own ids), with changes."""
    out = [TableObject(f"s{k}", b.cls, b.xy, b.on, b.size) for k, b in enumerate(BELIEVED)]
    out[1] = TableObject("s1", "apple", (0.203, 0.198), "s0", (0.08, 0.08))
    for k, obj in changes:
        if obj is None:
            out.pop(k)
        else:
            out[k] = obj
    return out


def test_the_same_table_within_perception_noise_agrees():
    noisy = seen((2, TableObject("s2", "fork", (0.605, 0.596), None, (0.15, 0.03))))
    assert compare(noisy, BELIEVED) == []


def test_a_moved_object_is_found_with_its_distance():
    got = compare(seen((2, TableObject("s2", "fork", (0.64, 0.60), None, (0.15, 0.03)))), BELIEVED)
    assert [d.kind for d in got] == ["moved"]
    assert got[0].believed == "fork-1" and "4.0 cm" in got[0].message


def test_missing_unexpected_and_class_differences():
    got = compare(seen((3, None)), BELIEVED)
    assert [(d.kind, d.believed) for d in got] == [("missing", "fork-2")]
    extra = seen() + [TableObject("s9", "mug", (0.8, 0.2), None, (0.09, 0.09))]
    got = compare(extra, BELIEVED)
    assert [(d.kind, d.seen) for d in got] == [("unexpected", "s9")]
    got = compare(seen((3, TableObject("s3", "spoon", (0.30, 0.70), None, (0.15, 0.03)))), BELIEVED)
    assert [(d.kind, d.believed, d.seen) for d in got] == [("class", "fork-2", "s3")]


def test_a_fallen_stack_is_a_stacking_difference():
    fallen = seen((1, TableObject("s1", "apple", (0.21, 0.20), None, (0.08, 0.08))))
    got = compare(fallen, BELIEVED)
    assert [d.kind for d in got] == ["stacking"]
    assert "should stand on bowl-1, is seen on the table" in got[0].message


def test_believed_after_follows_the_plan():
    scene = Scene(
        "t",
        (100, 100),
        (
            SceneObject("bowl-1", "bowl", (15, 15), Placement(at=(20, 20)), Placement(at=(70, 30))),
            SceneObject("fork-1", "fork", (3, 17), Placement(at=(50, 50)), Placement(on="bowl-1")),
        ),
    )
    acts = [Action("stack", "fork-1", on="bowl-1"), Action("move", "bowl-1", to=(70, 30))]
    start = {o.id: o for o in believed_after(scene, acts, 0)}
    assert start["fork-1"].xy == (0.5, 0.5) and start["fork-1"].on is None
    end = {o.id: o for o in believed_after(scene, acts, 2)}
    assert end["fork-1"].on == "bowl-1" and end["fork-1"].xy == (0.7, 0.3)
    assert end["bowl-1"].xy == (0.7, 0.3)


def test_a_class_read_otherwise_within_its_group_is_not_serious():
    spoon = compare(
        seen((3, TableObject("s3", "spoon", (0.30, 0.70), None, (0.15, 0.03)))), BELIEVED
    )
    assert [d.serious for d in spoon] == [False]  # fork and spoon: both low-mass
    bowl = compare(seen((3, TableObject("s3", "bowl", (0.30, 0.70), None, (0.15, 0.15)))), BELIEVED)
    assert [(d.kind, d.serious) for d in bowl] == [("class", True)]


def test_only_differences_a_second_look_finds_again_are_confirmed():
    from dbrp_console.pipeline.verify import confirmed

    extra = TableObject("s9", "mug", (0.8, 0.2), None, (0.09, 0.09))
    first = compare(seen((3, None)) + [extra], BELIEVED)  # fork-2 missed, a mug extra
    assert sorted(d.kind for d in first) == ["missing", "unexpected"]
    # the second look sees the fork (a faint one the first dropped) and the mug again
    moved_mug = TableObject("t9", "mug", (0.82, 0.21), None, (0.09, 0.09))
    second = compare(seen() + [moved_mug], BELIEVED)
    assert [d.kind for d in confirmed(first, second)] == ["unexpected"]
    # a mug seen elsewhere, or an apple where the mug was, does not confirm it
    far = TableObject("t9", "mug", (0.5, 0.9), None, (0.09, 0.09))
    assert confirmed(first, compare(seen() + [far], BELIEVED)) == []
    apple = TableObject("t9", "apple", (0.8, 0.2), None, (0.07, 0.07))
    assert confirmed(first, compare(seen() + [apple], BELIEVED)) == []
    # the fork missed twice is confirmed
    assert [d.believed for d in confirmed(first, compare(seen((3, None)), BELIEVED))] == ["fork-2"]


def test_a_look_that_misses_an_object_seen_there_before_is_not_a_difference():
    from dbrp_console.pipeline.verify import as_misses, sightings

    first = compare(seen(), BELIEVED)
    sighted = sightings(BELIEVED, first)
    assert len(sighted) == len(BELIEVED)  # every object seen where it should be
    missed = as_misses(compare(seen((3, None)), BELIEVED), BELIEVED, sighted)
    assert [(d.kind, d.believed, d.serious) for d in missed] == [("missing", "fork-2", False)]
    # the same fork believed elsewhere now (the plan moved it): its miss is serious
    moved = [*BELIEVED[:3], TableObject("fork-2", "fork", (0.80, 0.70), None, (0.15, 0.03))]
    again = as_misses(compare(seen((3, None)), moved), moved, sighted)
    assert [(d.kind, d.serious) for d in again] == [("missing", True)]
    # never seen by a look (a phantom of the pair reading): serious from the start
    fresh = as_misses(compare(seen((3, None)), BELIEVED), BELIEVED, set())
    assert [d.serious for d in fresh] == [True]
    # a look that names an object (here: fork-2 missing) records no sighting of it
    assert ("fork-2", (0.3, 0.7), None) not in sightings(BELIEVED, missed)


def test_a_look_that_misses_an_object_read_only_faintly_there_is_not_a_difference():
    """The reading behind the plan kept fork-2 on the target image's word (0.04 in the
    image of the table, below a look's 0.3): a look that misses it there says nothing,
    one that misses it after the plan moved it does."""
    from dbrp_console.pipeline.verify import as_misses, faint_sightings

    scores = {"bowl-1": 0.9, "apple-1": 0.8, "fork-1": 0.7, "fork-2": 0.04}
    faint = faint_sightings(BELIEVED, scores, 0.3)
    assert faint == {("fork-2", (0.3, 0.7), None)}
    missed = as_misses(compare(seen((3, None)), BELIEVED), BELIEVED, set(), faint)
    assert [(d.kind, d.believed, d.serious) for d in missed] == [("missing", "fork-2", False)]
    assert "only faintly" in missed[0].message
    moved = [*BELIEVED[:3], TableObject("fork-2", "fork", (0.80, 0.70), None, (0.15, 0.03))]
    again = as_misses(compare(seen((3, None)), moved), moved, set(), faint)
    assert [(d.kind, d.serious) for d in again] == [("missing", True)]
    # a clear reading (0.7) of fork-1: missing it is serious
    gone = as_misses(compare(seen((2, None)), BELIEVED), BELIEVED, set(), faint)
    assert [(d.believed, d.serious) for d in gone] == [("fork-1", True)]


def _perceived(objs: list[tuple[str, str, tuple[float, float], str | None]]):
    from vision.perceived import ObjectView, PerceivedObject, PerceivedScene

    def view(xy, on):
        box = (0.0, 0.0, 1.0, 1.0)
        return ObjectView(box, box, (0.5, 0.5), xy, xy, on, 0.9, 0.9, 0.0)

    return PerceivedScene(
        [
            PerceivedObject(i, c, {c: 1.0}, (0.1, 0.1), view(xy, on), view(xy, on), 0.9)
            for i, c, xy, on in objs
        ]
    )


def test_a_replan_leaves_out_what_two_looks_could_not_find():
    from dbrp_console.pipeline.verify import Difference, without_unseen

    ps = _perceived(
        [
            ("bowl-1", "bowl", (0.20, 0.20), None),
            ("spoon-1", "spoon", (0.21, 0.20), "bowl-1"),  # the phantom in the bowl
            ("spoon-2", "spoon", (0.70, 0.70), None),
            ("fork-1", "fork", (0.60, 0.60), None),
        ]
    )
    believed = [
        TableObject("spoon-9", "spoon", (0.20, 0.20), "bowl-9", (0.15, 0.04)),
        TableObject("fork-9", "fork", (0.60, 0.60), None, (0.15, 0.03)),
    ]
    missing = [Difference("missing", "spoon-9: not seen", "spoon-9")]
    got = without_unseen(ps, missing, believed)
    assert [o.id for o in got.objects] == ["bowl-1", "spoon-2", "fork-1"]
    assert got.dropped == [("initial", "spoon", 0.9)]
    # a moved object is not dropped, nor one something stands on
    moved = [Difference("moved", "fork-9: seen 4 cm off", "fork-9", "s3")]
    assert without_unseen(ps, moved, believed) is ps
    base = [TableObject("bowl-9", "bowl", (0.20, 0.20), None, (0.12, 0.12))]
    gone_base = [Difference("missing", "bowl-9: not seen", "bowl-9")]
    assert without_unseen(ps, gone_base, base) is ps

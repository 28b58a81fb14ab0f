"""``tools.matching_sweep``: detections are named by their true instance on box overlap,
and a match counts as wrong only between instances that do not look alike."""

from pathlib import Path

from tools.matching_sweep import kept_instances, wrong_matches
from vision.consensus import Consensus, MatchedObject
from vision.data import ImageLabels, ObjectLabel
from vision.decode import Detection
from vision.evaluate import label_instances as instances


def _det(box: tuple[float, float, float, float]) -> Detection:
    centre = ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)
    return Detection("fork", 0.9, {"fork": 0.9}, centre, box, box)


def _matched(i: int, j: int) -> MatchedObject:
    return MatchedObject(i, j, "fork", {"fork": 1.0}, 0.9, 0.9)


def test_each_true_instance_names_at_most_one_detection_and_only_on_enough_overlap():
    labels = _labels([("fork-1", (0, 0, 10, 40)), ("fork-2", (30, 0, 40, 40))])
    dets = [_det((31, 1, 41, 41)), _det((0, 0, 10, 40)), _det((1, 2, 10, 38)), _det((60, 0, 70, 9))]
    # the better of two readings of fork-1 takes it; a detection on nothing is None
    assert instances(dets, labels) == ["fork-2", "fork-1", None, None]


def test_a_swap_is_wrong_unless_the_two_look_alike_and_unknowns_are_not_counted():
    cons = Consensus((_matched(0, 1), _matched(1, 0), _matched(2, 2)), (), ())
    truth = (["fork-1", "fork-2", None], ["fork-1", "fork-2", "fork-3"])
    assert wrong_matches(cons, truth, {}) == 2
    assert wrong_matches(cons, truth, {"fork-1": {"fork-2"}, "fork-2": {"fork-1"}}) == 0
    right = Consensus((_matched(0, 0), _matched(1, 1)), (), ())
    assert wrong_matches(right, truth, {}) == 0


def test_a_dropped_duplicate_does_not_take_the_instance_of_the_kept_reading():
    labels = _labels([("fork-1", (0, 0, 10, 40))])
    # the consensus kept the second, slightly worse reading of fork-1 in both images
    dets = [[_det((0, 0, 10, 40)), _det((1, 2, 10, 38))], [_det((1, 2, 10, 38))]]
    cons = Consensus((_matched(1, 0),), (0,), ())
    assert kept_instances(cons, dets, (labels, labels)) == ([None, "fork-1"], ["fork-1"])
    # before the consensus, the better reading takes it and the kept one is unnamed
    assert instances(dets[0], labels) == ["fork-1", None]


def _labels(objs: list[tuple[str, tuple[float, float, float, float]]]) -> ImageLabels:
    return ImageLabels(
        Path("unused.png"),
        None,  # type: ignore[arg-type]  # the camera is not read
        tuple(
            ObjectLabel(
                name,
                "fork",
                0,
                box,
                box,
                1.0,
                None,
                (0.0, 0.0),
                0.0,
                0.01,
                (0.0, 0.0),
                0.0,
                (0.02, 0.2),
            )
            for name, box in objs
        ),
    )

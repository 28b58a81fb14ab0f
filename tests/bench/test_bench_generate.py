"""Random scenes by the paper's protocol, and `dbrp scenes generate`."""

from __future__ import annotations

import json

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from dbrp_console.cli import main
from planning.catalogue import default_catalogue
from planning.generate import (
    GenerateConfig,
    GenerateError,
    generate_scene,
    generate_scenes,
    paper_side,
)
from planning.scene import check_scene
from planning.scene_io import iter_scenes, load_scene


@pytest.mark.parametrize(
    ("n", "phi", "grid", "d"),
    [
        (5, 0.5, (100, 100), 31),
        (8, 0.2, (100, 100), 15),
        (4, 0.2, (101, 201), 31),
        (8, 0.5, (100, 200), 35),
        (3, 0.2, (101, 101), 27),
    ],
)
def test_side_matches_the_authors_scenes(n, phi, grid, d):
    assert paper_side(n, phi, grid) == d


def test_side_rejects_bad_parameters():
    with pytest.raises(GenerateError, match="phi"):
        paper_side(5, 1.5, (100, 100))
    with pytest.raises(GenerateError, match="n:"):
        paper_side(0, 0.2, (100, 100))


@settings(max_examples=15, deadline=None)
@given(
    n=st.integers(1, 12),
    phi=st.sampled_from([0.1, 0.2, 0.35]),
    seed=st.integers(0, 2**16),
    stacks=st.booleans(),
    class_sizes=st.booleans(),
)
@example(n=3, phi=0.1, seed=1815, stacks=True, class_sizes=True)  # a spoon widening a mug's stack
def test_generated_scenes_are_valid_and_goal_differs(n, phi, seed, stacks, class_sizes):
    cfg = GenerateConfig(phi=phi, n=n, stacks=stacks, class_sizes=class_sizes)
    s = generate_scene(cfg, seed, 0)
    assert check_scene(s) == []
    assert len(s.objects) == n
    assert any(o.start != o.goal for o in s.objects)
    if not class_sizes:
        d = paper_side(n, phi, cfg.grid)
        assert all(o.size == (d, d) for o in s.objects)
    if not stacks:
        assert all(o.start.on is None and o.goal.on is None for o in s.objects)


def test_same_seed_same_scenes_and_index_independence():
    cfg = GenerateConfig(phi=0.2, n=6)
    a = generate_scenes(cfg, 3, seed=7)
    b = generate_scenes(cfg, 5, seed=7)
    assert a == b[:3]
    assert generate_scenes(cfg, 3, seed=8) != a


def test_stacks_follow_catalogue_rules():
    cat = default_catalogue()
    cfg = GenerateConfig(phi=0.15, n=10, stacks=True, stack_prob=0.9)
    seen = 0
    for k in range(6):
        s = generate_scene(cfg, 3, k)
        for o in s.objects:
            for p in (o.start, o.goal):
                if p.on is not None:
                    seen += 1
                    assert cat.can_stack(o.cls, s.obj(p.on).cls)
    assert seen > 0


def test_labels_cover_the_classes():
    cfg = GenerateConfig(phi=0.1, n=12)
    classes = {o.cls for k in range(10) for o in generate_scene(cfg, 0, k).objects}
    assert len(classes) == 12


def test_no_room_is_a_clear_error():
    cfg = GenerateConfig(phi=0.9, n=12, max_tries=20, max_restarts=3)
    with pytest.raises(GenerateError, match="no room"):
        generate_scene(cfg, 0, 0)


def test_cli_writes_paper_layout_that_loads_back(tmp_path, capsys):
    out = tmp_path / "phi_0.5" / "g100.100" / "n6"
    assert (
        main(
            [
                "scenes",
                "generate",
                "--phi",
                "0.5",
                "--n",
                "6",
                "--count",
                "3",
                "--seed",
                "4",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    files = sorted(out.glob("scene_*.json"))
    assert [f.name for f in files] == ["scene_0000.json", "scene_0001.json", "scene_0002.json"]
    data = json.loads(files[1].read_text())
    assert data["scene_id"] == 1 and data["grid_size"] == [100, 100] and data["num_objects"] == 6
    scenes = list(iter_scenes([out]))
    assert len(scenes) == 3
    again = tmp_path / "again"
    assert (
        main(
            [
                "scenes",
                "generate",
                "--phi",
                "0.5",
                "--n",
                "6",
                "--count",
                "3",
                "--seed",
                "4",
                "-o",
                str(again),
            ]
        )
        == 0
    )
    assert (again / "scene_0001.json").read_text() == files[1].read_text()


def test_cli_dbrp_format_mobile(tmp_path, capsys):
    out = tmp_path / "m"
    assert (
        main(
            [
                "scenes",
                "generate",
                "--phi",
                "0.2",
                "--n",
                "4",
                "--mode",
                "mobile",
                "--count",
                "2",
                "--format",
                "both",
                "--stacks",
                "--class-sizes",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    s = load_scene(out / "dbrp" / "scene_0000.scene.json")
    assert s.mode == "mobile" and s.grid == (101, 201)
    p = load_scene(out / "paper" / "scene_0000.json", mode="mobile")
    assert p.grid == s.grid and [o.cls for o in p.objects] == [o.cls for o in s.objects]


def test_cli_bad_input_exit_2(tmp_path, capsys):
    assert (
        main(
            [
                "scenes",
                "generate",
                "--phi",
                "0.95",
                "--n",
                "12",
                "--count",
                "1",
                "-o",
                str(tmp_path),
            ]
        )
        == 2
    )
    assert "cannot come near density 0.95" in capsys.readouterr().err  # refused at once
    args = ["scenes", "generate", "--phi", "0.3", "--n", "100000", "-o", str(tmp_path)]
    assert main(args) == 2
    assert "100000 square objects on a 100x100 grid" in capsys.readouterr().err
    args = ["scenes", "generate", "--phi", "0.2", "--n", "3", "--stack-prob", "0.5"]
    assert main([*args, "-o", str(tmp_path)]) == 2
    assert "--stack-prob needs --stacks" in capsys.readouterr().err
    assert (
        main(
            ["scenes", "generate", "--phi", "0.2", "--n", "3", "--count", "0", "-o", str(tmp_path)]
        )
        == 2
    )

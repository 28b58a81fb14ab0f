"""Rendered vision data (drivers.render, drivers.vision_data, ``dbrp vision generate``):
the camera file agrees with PyBullet's own projection, the labels agree with the scene,
the content depends on (seed, index) only, and bad options get exit 2 with a message."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from dbrp_console.cli import main
from drivers.render import KitchenRenderer, draw_appearance, variation
from drivers.vision_data import PAIR_FILES, DataSpec, render_pair
from planning.camera import from_gl_matrices, load_camera
from planning.catalogue import default_catalogue
from planning.kitchen import draw_kitchen_scene
from planning.scene import resolve_positions
from planning.scene_io import load_scene


@pytest.fixture(scope="module")
def renderer():
    r = KitchenRenderer(320, 320)
    yield r
    r.close()


def _gl_project(view, proj, pts, w, h):
    V = np.array(view).reshape(4, 4).T
    P = np.array(proj).reshape(4, 4).T
    clip = (P @ V @ np.c_[pts, np.ones(len(pts))].T).T
    ndc = clip[:, :3] / clip[:, 3:4]
    # window coordinates as the software renderer samples them: column u = window x,
    # row v = H - 1 - window y (measured in test_camera_file_agrees_with_the_rendered_image)
    return np.c_[(ndc[:, 0] + 1) / 2 * w, h - 1 - (ndc[:, 1] + 1) / 2 * h]


@pytest.mark.parametrize("jitter", ["none", "both"])
def test_camera_file_agrees_with_pybullet_projection(renderer, jitter):
    scene = draw_kitchen_scene(0)
    rng = random.Random(5)
    pts = np.array([[x, y, z] for x in (0.0, 0.3, 1.0) for y in (0.0, 0.7, 1.0) for z in (0, 0.1)])
    for _ in range(5):
        view, proj, _ = renderer._camera(scene, rng, variation(jitter))
        cam = from_gl_matrices(view, proj, (320, 320))
        cam2 = type(cam).from_json(json.loads(json.dumps(cam.to_json())))
        want = _gl_project(view, proj, pts, 320, 320)
        assert np.abs(cam2.project(pts) - want).max() < 0.5
        assert np.allclose(cam.pixel_to_table(cam.project(pts), pts[:, 2]), pts[:, :2], atol=1e-6)


def test_camera_file_agrees_with_the_rendered_image():
    """Small flat discs at known table points land where the camera file says."""
    c = p.connect(p.DIRECT)
    try:
        pts = [(0.2, 0.3), (0.8, 0.15), (0.55, 0.85), (0.1, 0.9)]
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=0.012, length=0.002, physicsClientId=c)
        bodies = [
            p.createMultiBody(0, -1, vis, basePosition=(x, y, 0.0), physicsClientId=c)
            for x, y in pts
        ]
        view = p.computeViewMatrix((0.53, 0.48, 1.55), (0.5, 0.51, 0.0), (0.03, 1.0, 0.0))
        proj = p.computeProjectionMatrixFOV(40.0, 1.0, 0.1, 3.0)
        _, _, _, _, seg = p.getCameraImage(
            480, 480, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=c
        )
        seg = np.asarray(seg).reshape(480, 480)
        cam = from_gl_matrices(view, proj, (480, 480))
        for b, (x, y) in zip(bodies, pts, strict=True):
            vv, uu = np.nonzero(seg == b)
            assert len(uu) > 50
            u, v = cam.project([(x, y, 0.001)])[0]
            assert abs(uu.mean() - u) < 0.25 and abs(vv.mean() - v) < 0.25
    finally:
        p.disconnect(c)


def test_labels_agree_with_the_scene(renderer):
    cat = default_catalogue()
    spec = DataSpec(seed=11, objects=(6, 10), width=320, height=320)
    for k in range(3):
        pair = render_pair(renderer, spec, k)
        scene = pair.scene
        for which, img in (("start", pair.initial), ("goal", pair.target)):
            assert img.bgr.shape == (320, 320, 3)
            labels = {o["instance"]: o for o in img.objects}
            assert sorted(labels) == sorted(scene.ids)
            cells = resolve_positions(scene, which)
            for o in scene.objects:
                lab = labels[o.id]
                assert lab["cls"] == o.cls and lab["label"] == cat.get(o.cls).label
                assert lab["on"] == getattr(o, which).on
                x, y = lab["table_xy"]
                cx, cy = scene.cell_to_m(cells[o.id])
                if lab["on"] is None:
                    assert np.hypot(x - cx, y - cy) < 0.01
                else:  # within its base's footprint
                    base = labels[lab["on"]]
                    assert abs(x - base["table_xy"][0]) <= base["size"][0] / 2
                    assert abs(y - base["table_xy"][1]) <= base["size"][1] / 2
                    assert lab["bottom_z"] > base["bottom_z"] + 0.005
                assert 0.0 <= lab["visible_fraction"] <= 1.0
                if lab["box_visible"] is not None:
                    x0, y0, x1, y1 = lab["box_visible"]
                    u, v = lab["top_px"]
                    assert x0 <= u <= x1 and y0 <= v <= y1, (o.id, lab)
                    f0, g0, f1, g1 = lab["box_full"]
                    assert f0 - 2 <= x0 and g0 - 2 <= y0 and x1 <= f1 + 2 and y1 <= g1 + 2
                assert np.isclose(lab["top_z"] - lab["bottom_z"], cat.get(o.cls).height)


def _run(*args) -> int:
    return main(["vision", "generate", *map(str, args)])


def _content(d: Path) -> dict[str, bytes]:
    return {str(f.relative_to(d)): f.read_bytes() for f in sorted(d.rglob("*")) if f.is_file()}


def test_generate_is_seeded_and_independent_of_workers(tmp_path):
    common = ["--count", 3, "--seed", 7, "--objects", "4-6", "--size", 160, 160]
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert _run(*common, "-o", a, "--workers", 1) == 0
    assert _run(*common, "-o", b, "--workers", 1) == 0
    assert _run(*common, "-o", c, "--workers", 2) == 0
    ca = _content(a)
    assert len([k for k in ca if k.startswith("pairs/")]) == 3 * len(PAIR_FILES)
    assert ca == _content(b) == _content(c)
    head = json.loads((a / "dataset.json").read_text())
    assert head["format"] == "dbrp-vision-data/1" and head["count"] == 3
    assert head["classes"] == default_catalogue().names and head["image_size"] == [160, 160]
    pair = a / "pairs" / "000001"
    scene = load_scene(pair / "scene.json")
    for name in ("initial", "target"):
        lab = json.loads((pair / f"{name}.labels.json").read_text())
        assert lab["format"] == "dbrp-vision-labels/1" and lab["image"] == f"{name}.png"
        assert {o["instance"] for o in lab["objects"]} == set(scene.ids)
        assert load_camera(pair / f"{name}.camera.json").size == (160, 160)
    # another seed gives other content; resuming skips complete pairs and extends
    d = tmp_path / "d"
    assert _run("--count", 1, "--seed", 8, "--objects", "4-6", "--size", 160, 160, "-o", d) == 0
    assert _content(d)["pairs/000000/scene.json"] != ca["pairs/000000/scene.json"]
    assert _run(*common[:1], 4, *common[2:], "-o", a, "--workers", 1) == 0
    assert (a / "pairs" / "000003").is_dir() and _content(a)["pairs/000000/initial.png"] == ca[
        "pairs/000000/initial.png"
    ]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--count", 0], "--count"),
        (["--objects", "7-3"], "--objects"),
        (["--objects", "many"], "--objects"),
        (["--objects", "2-40"], "--objects"),
        (["--workers", 0], "--workers"),
        (["--size", 10, 10], "--size"),
    ],
)
def test_bad_options_exit_2_with_a_message(tmp_path, capsys, args, message):
    base = {"--count": 1, "--seed": 0, "-o": tmp_path / "out"}
    for k in args[::2]:
        base.pop(k, None)
    flat = [str(v) for kv in base.items() for v in kv] + [str(a) for a in args]
    assert main(["vision", "generate", *flat]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_bad_folder_and_mismatched_dataset_exit_2(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert _run("--count", 1, "--seed", 0, "-o", f) == 2
    assert "not a folder" in capsys.readouterr().err
    d = tmp_path / "d"
    d.mkdir()
    (d / "dataset.json").write_text(
        json.dumps({"format": "dbrp-vision-data/1", "seed": 99, "objects": [4, 12]})
    )
    assert _run("--count", 1, "--seed", 0, "-o", d) == 2
    err = capsys.readouterr().err
    assert "dataset.json" in err and "'seed'" in err
    with pytest.raises(SystemExit) as exc:
        _run("--count", 1, "--seed", 0, "-o", d, "--jitter", "wild")
    assert exc.value.code == 2


def test_appearance_keeps_quarter_turns_consistent_with_the_scene():
    cat = default_catalogue()
    for seed in range(20):
        scene = draw_kitchen_scene(seed)
        look = draw_appearance(random.Random(seed), scene, cat)
        for o in scene.objects:
            fp = cat.get(o.cls).footprint
            cells = (round(fp[0] * 100), round(fp[1] * 100))
            if cells[0] != cells[1]:
                assert (look.quadrant[o.id] % 2 == 1) == (tuple(o.size) != cells)

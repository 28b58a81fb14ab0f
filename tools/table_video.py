"""A camera given as a video file, for a session from the robot alone (docs/architecture.md,
"A session from the robot alone"): render a scene's goal, then its start, with the
stand-in's overhead camera into a lossless two-frame video (FFV1 in AVI; frame 1 the
target, frame 2 the start, as an operator captures them) and write that camera's
``dbrp-camera/1`` file beside it.

    python -m tools.table_video --scene scenes/demo.scene.json -o table.avi
    dbrp run --driver emulator --camera table.avi --camera-file table.camera.json --yes
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2

from planning.camera import save_camera
from planning.scene import SceneError
from planning.scene_io import load_scene


def render_video(scene_path: str | Path, video: str | Path) -> tuple[Path, Path]:
    """Write ``video`` (target frame, start frame) and ``VIDEO-STEM.camera.json``."""
    from drivers.sim import SimDriver

    drv = SimDriver(load_scene(scene_path))
    try:
        frames = []
        for which in ("goal", "start"):
            drv.layout(which)
            frames.append(drv.camera.grab())
        cam = drv.camera.pinhole()
    finally:
        drv.close()
    video = Path(video)
    h, w = frames[0].shape[:2]
    out = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 1, (w, h))
    if not out.isOpened():
        raise OSError(f"{video}: OpenCV cannot write an FFV1 video here")
    for f in frames:
        out.write(f)
    out.release()
    return video, save_camera(cam, video.with_name(f"{video.stem}.camera.json"))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tools.table_video", description=__doc__)
    p.add_argument("--scene", required=True, metavar="FILE")
    p.add_argument("-o", "--output", required=True, metavar="VIDEO.avi")
    args = p.parse_args(argv)
    try:
        video, cam = render_video(args.scene, args.output)
    except (SceneError, OSError) as exc:
        print(f"table_video: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {video} (frame 1 target, frame 2 start) and {cam}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

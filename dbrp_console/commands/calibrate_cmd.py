"""``dbrp calibrate``: a camera file (``dbrp-camera/1``) for the table, from the stand-in's
camera, from marked points, or from an image of a ChArUco board; prints the
reprojection error (see ``vision.calibrate``)."""

from __future__ import annotations

from pathlib import Path

from dbrp_console.commands.common import fail
from dbrp_console.commands.vision_cmd import output_problem


def register(sub) -> None:
    p = sub.add_parser(
        "calibrate",
        help="calibrate the camera to the table frame",
        description="Write a dbrp-camera/1 file from one of: the stand-in's camera file "
        "(--from-sim), a points file with pixels and their table positions (--points, "
        "format dbrp-calibration-points/1), or an image of a ChArUco board lying face "
        "up on the table (--board IMAGE --board-spec "
        "'squares=7x5,square=0.04,marker=0.03,dict=4X4_50,origin=X:Y,yaw=DEG').",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--from-sim", metavar="CAMERA.json")
    src.add_argument("--points", metavar="FILE")
    src.add_argument("--board", metavar="IMAGE")
    p.add_argument("--board-spec", metavar="SPEC", help="board layout and place (with --board)")
    p.add_argument(
        "--intrinsics",
        metavar="CAMERA.json",
        help="take K and distortion from this camera file (pose only)",
    )
    p.add_argument("-o", "--output", required=True, metavar="camera.json")
    p.set_defaults(handler=run)


def run(args) -> int:
    from planning.camera import CameraFileError, load_camera, save_camera
    from vision.calibrate import (
        BoardSpec,
        CalibrationError,
        from_board,
        from_sim,
        read_points,
    )
    from vision.preprocess import read_image

    problem = _option_problem(args)
    if problem:
        return fail(problem)
    try:
        K = dist = None
        if args.intrinsics:
            intr = load_camera(args.intrinsics)
            K, dist = intr.K, intr.dist
        if args.from_sim:
            cal = from_sim(args.from_sim)
        elif args.points:
            px, table, size, k_file = read_points(args.points)
            cal = _from_points_file(
                args.points, px, table, size, K if K is not None else k_file, dist
            )
        else:
            if not args.board_spec:
                return fail("--board needs --board-spec (squares, square, marker, dict, origin)")
            spec = BoardSpec.parse(args.board_spec)
            cal = from_board(read_image(args.board), spec, K, dist)
    except (CalibrationError, CameraFileError, ValueError) as exc:
        return fail(str(exc))
    try:
        out = save_camera(cal.camera, Path(args.output))
    except OSError as exc:
        return fail(f"-o/--output {args.output}: cannot write ({exc.strerror or exc})")
    f = cal.camera.K[0, 0]
    c = cal.camera.centre
    where = "the stand-in's own camera, exact" if cal.points == 0 else f"over {cal.points} points"
    print(
        f"reprojection error {cal.error_px:.3f} px ({where}); "
        f"f = {f:.1f} px, camera at ({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}) m"
    )
    if cal.warning:
        print(f"warning: {cal.warning}")
    print(f"wrote {out}")
    return 0


def _option_problem(args) -> str | None:
    """Options the chosen source would silently ignore, and an output that cannot be
    written, or None (checked before anything is read)."""
    if args.board_spec and not args.board:
        return "--board-spec: only with --board (a points file or camera file has its own)"
    if args.intrinsics and args.from_sim:
        return "--intrinsics: not with --from-sim (the stand-in's camera file is exact)"
    return output_problem(args.output, "-o/--output")


def _from_points_file(path, px, table, size, K, dist):
    """:func:`vision.calibrate.from_points`, its refusals naming the points file."""
    from vision.calibrate import CalibrationError, from_points

    try:
        return from_points(px, table, size, K, dist)
    except CalibrationError as exc:
        raise CalibrationError(f"{path}: {exc}") from None

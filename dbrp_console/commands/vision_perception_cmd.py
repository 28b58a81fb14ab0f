"""``dbrp vision train | eval | detect | export-yolo``: the perception models' commands.

Registered into the ``dbrp vision`` subparser (``vision_cmd.py``) by
:func:`register_perception`; the data generator (``dbrp vision generate``) lives with
the stand-in's renderer. Every bad input ends in one line naming the file and field.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

from dbrp_console.commands.common import fail
from dbrp_console.commands.vision_cmd import output_problem
from planning.camera import CameraFileError, load_camera
from planning.catalogue import CatalogueError, load_catalogue

EXIT_BAD_INPUT = 2


def register_perception(vsub) -> None:
    """Add the perception subcommands to the ``vision`` subparsers ``vsub``."""
    t = vsub.add_parser(
        "train",
        help="train the detector and the relation network (fixed steps and seed)",
        description="Train both networks on CPU from a data folder (dbrp vision generate) "
        "or a YOLO folder (images/, labels/, classes.txt, relations.json). Fixed step "
        "counts and seeds, so a rerun reproduces the weights' metrics.",
    )
    t.add_argument("--data", required=True, metavar="DIR")
    t.add_argument("--steps", type=int, required=True, help="detector steps")
    t.add_argument("--relation-steps", type=int, help="relation network steps (default steps/3)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--batch", type=int, default=8)
    t.add_argument("--lr", type=float, help="learning rate (default 2e-3, 5e-4 with --init)")
    t.add_argument(
        "--input-size",
        type=int,
        help="network input long side, px (default 320; with --init, the init's: a new "
        "size there fine-tunes the networks to the new scale)",
    )
    t.add_argument("--threads", type=int, default=2)
    t.add_argument(
        "--crop",
        type=int,
        default=192,
        help="detector trains on random windows of this many input px, a multiple of 16 "
        "(0, or the input size or more: whole images)",
    )
    t.add_argument("--init", metavar="WEIGHTS", help="fine-tune these weights")
    t.add_argument("--limit", type=int, help="use only the first N pairs / images")
    t.add_argument("-o", "--output", required=True, metavar="WEIGHTS", help="output .pt file")
    t.add_argument("--catalogue", metavar="FILE")
    t.set_defaults(handler=train_cmd)

    e = vsub.add_parser(
        "eval",
        help="measure perception on a data folder and write the report",
        description="Object F1, class accuracy, position error, relation, matching and "
        "whole-scene accuracy, seconds per pair; report.md, confusion.png and "
        "result.json under --out.",
    )
    e.add_argument("--data", required=True, metavar="DIR")
    e.add_argument("--weights", metavar="FILE", help="weights (default: the shipped ones)")
    e.add_argument("--out", required=True, metavar="DIR")
    e.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    e.add_argument("--limit", type=int, help="only the first N pairs")
    e.add_argument("--title", default="Perception on generated scene pairs")
    e.add_argument("--threads", type=int, default=2)
    e.add_argument(
        "--no-flip",
        action="store_true",
        help="do not also read each image mirrored (faster, a little less exact)",
    )
    e.add_argument("--keep", type=float, help="score an object needs (mean of both images)")
    e.add_argument(
        "--record",
        action="store_true",
        help="also write the figures into the weights' sidecar (metrics)",
    )
    e.add_argument("--catalogue", metavar="FILE")
    e.set_defaults(handler=eval_cmd)

    d = vsub.add_parser(
        "detect",
        help="perceive one image pair and draw the detections",
        description="Either --pair DIR (a data folder's pair) or --initial/--target images "
        "with their camera files.",
    )
    d.add_argument("--pair", metavar="DIR")
    d.add_argument("--initial", metavar="IMAGE")
    d.add_argument("--target", metavar="IMAGE")
    d.add_argument("--camera", metavar="FILE", help="camera file (both images)")
    d.add_argument("--camera-target", metavar="FILE", help="the target image's camera file")
    d.add_argument("--weights", metavar="FILE")
    d.add_argument("-o", "--output", metavar="PNG", help="draw the detections here")
    d.add_argument("--scene", metavar="FILE", help="write the perceived dbrp-scene/1 here")
    d.add_argument("--table-size", default="1.0x1.0", metavar="XxY", help="metres")
    d.add_argument("--json", action="store_true")
    d.add_argument("--catalogue", metavar="FILE")
    d.set_defaults(handler=detect_cmd)

    fits = {
        "fit-positions": (
            "weigh each class's two position readings on validation data (sidecar)",
            "On a data folder not used for training, find per class the weight of the "
            "centre-point reading against the full-box reading that minimises the position "
            "error, and write it into the weights' sidecar (position_fusion).",
            fit_positions_cmd,
        ),
        "fit-headings": (
            "fit which classes show their heading, on rendered data (sidecar)",
            "On a generated data folder not used for training (its labels give each "
            "instance's yaw), measure per class how an instance's crop compares with itself "
            "and with instances turned from it across the two images, and write the fit "
            "into the weights' sidecar (headings): the matching then uses the heading of "
            "the classes where it shows.",
            fit_headings_cmd,
        ),
    }
    for name, (short, long, handler) in fits.items():
        f = vsub.add_parser(name, help=short, description=long)
        f.add_argument("--data", required=True, metavar="DIR")
        # required: a default would write the fit into the installed package's own sidecar
        f.add_argument(
            "--weights", required=True, metavar="FILE", help="weights whose sidecar gets the fit"
        )
        f.add_argument("--limit", type=int)
        f.add_argument("--threads", type=int, default=2)
        f.set_defaults(handler=handler)

    x = vsub.add_parser("export-yolo", help="write a data folder in YOLO text format")
    x.add_argument("--data", required=True, metavar="DIR")
    x.add_argument("-o", "--output", required=True, metavar="DIR")
    x.add_argument("--limit", type=int)
    x.set_defaults(handler=export_cmd)


def _errors():
    from vision.calibrate import CalibrationError
    from vision.data import DatasetError
    from vision.weights import WeightsError

    return (DatasetError, WeightsError, CalibrationError, CameraFileError, CatalogueError)


def _samples(path: Path, names: list[str], limit: int | None):
    from vision.data import Dataset, DatasetError, check_classes, train_images
    from vision.yolo import import_yolo

    if not path.is_dir():
        raise DatasetError(f"{path}: no such data folder")
    if (path / "dataset.json").exists():
        ds = Dataset(path)
        check_classes(ds.info.classes, names, str(path / "dataset.json"))
        out = []
        for k in range(len(ds) if limit is None else min(limit, len(ds))):
            rec = ds.pair(k)
            out += [train_images(rec.initial), train_images(rec.target)]
        return out, {
            "path": str(path),
            "format": "dbrp-vision-data/1",
            "seed": ds.info.seed,
            "count": ds.info.count,
            "jitter": ds.info.jitter,
            "pairs_used": len(out) // 2,
        }
    samples = import_yolo(path, names)
    if limit is not None:
        samples = samples[:limit]
    return samples, {"path": str(path), "format": "yolo", "seed": None, "images": len(samples)}


def _train_option_problem(args) -> str | None:
    """What is wrong with train's numeric options and its output, or None: checked
    before any image is read, so a long run never ends in a refusal."""
    import math

    from vision.weights import MAX_INPUT_SIZE, MIN_INPUT_SIZE

    out = Path(args.output)
    if out.suffix != ".pt":
        return f"-o/--output {out}: must end in .pt (the sidecar {out.stem}.json goes beside it)"
    for name, value, low in (
        ("--steps", args.steps, 1),
        ("--relation-steps", args.relation_steps, 0),
        ("--batch", args.batch, 1),
        ("--threads", args.threads, 1),
        ("--limit", args.limit, 1),
    ):
        if value is not None and value < low:
            return f"{name}: must be at least {low}, got {value}"
    size = args.input_size
    if size is not None and not MIN_INPUT_SIZE <= size <= MAX_INPUT_SIZE:
        return f"--input-size: must be {MIN_INPUT_SIZE}..{MAX_INPUT_SIZE} px, got {size}"
    if args.lr is not None and not (math.isfinite(args.lr) and args.lr > 0):
        return f"--lr: must be a positive number, got {args.lr}"
    return (
        _crop_problem(args.crop)
        or output_problem(out, "-o/--output")
        or output_problem(out.with_suffix(".json"), "-o/--output (its sidecar)")
    )


def _crop_problem(crop: int) -> str | None:
    """``--crop`` is 0 (whole images) or a window the detector's grid divides; one as
    large as the input trains on whole images too."""
    from vision.preprocess import PAD_MULTIPLE
    from vision.weights import MAX_INPUT_SIZE, MIN_INPUT_SIZE

    if crop == 0 or (MIN_INPUT_SIZE <= crop <= MAX_INPUT_SIZE and crop % PAD_MULTIPLE == 0):
        return None
    return (
        f"--crop: must be 0 (whole images) or a multiple of {PAD_MULTIPLE} from "
        f"{MIN_INPUT_SIZE} to {MAX_INPUT_SIZE} px, got {crop}"
    )


def train_cmd(args) -> int:
    from vision.train import TrainConfig, train
    from vision.weights import load_weights, new_perception, save_weights

    problem = _train_option_problem(args)
    if problem:
        return fail(problem)
    try:
        cat = load_catalogue(args.catalogue)
        if args.init:
            p = load_weights(args.init, cat)
            if args.input_size is not None:
                p.input_size = args.input_size
                p.sidecar["input_size"] = args.input_size
        else:
            p = new_perception(cat, input_size=args.input_size or 320)
        samples, data_info = _samples(Path(args.data), p.classes, args.limit)
    except _errors() as exc:
        return fail(str(exc))
    cfg = TrainConfig(
        steps=args.steps,
        seed=args.seed,
        batch=args.batch,
        lr=args.lr if args.lr is not None else (5e-4 if args.init else 2e-3),
        relation_steps=args.relation_steps,
        threads=args.threads,
        crop=args.crop,
    )
    try:
        info = train(p, samples, cfg, cat, log=lambda s: print(s, flush=True))
    except ValueError as exc:
        return fail(str(exc))
    extra = {
        "data": data_info,
        "training": info
        | {
            "init": (p.sidecar.get("sha256") if args.init else None),
            "command": "dbrp " + " ".join(sys.argv[1:]),
        },
        "metrics": {},
        # where the init came from (its data and training, and its own init's): the
        # whole chain of commands behind fine-tuned weights stays in one sidecar
        "init_from": (
            {k: p.sidecar.get(k) for k in ("data", "training", "init_from")} if args.init else None
        ),
    }
    # the init's fits were measured on its networks' readings: they do not carry over
    dropped = [k for k in ("position_fusion", "headings") if p.sidecar.pop(k, None) is not None]
    try:
        out = save_weights(p, args.output, extra)
    except OSError as exc:
        return fail(f"{exc.filename or args.output}: cannot write ({exc.strerror or exc})")
    if dropped:
        print(
            f"not carried over from --init (fitted on its networks): {', '.join(dropped)}; "
            "run dbrp vision fit-positions and fit-headings on the new weights"
        )
    size = out.stat().st_size
    print(
        f"wrote {out} ({size / 1e6:.2f} MB) and {out.with_suffix('.json').name}; "
        f"{info['seconds']['total']:.0f} s"
    )
    return 0


def eval_cmd(args) -> int:
    from vision.data import Dataset, check_classes
    from vision.evaluate import evaluate, json_figures
    from vision.pipeline import Perceiver, Settings
    from vision.report import write_report

    problem = _eval_option_problem(args) or output_problem(args.out, "--out", folder=True)
    if problem:
        return fail(problem)
    try:
        cat = load_catalogue(args.catalogue)
        settings = Settings(flip=not args.no_flip)
        if args.keep is not None:
            settings = replace(settings, keep=args.keep)
        per = Perceiver.load(args.weights, cat, threads=args.threads, settings=settings)
        ds = Dataset(args.data)
        check_classes(ds.info.classes, per.p.classes, str(Path(args.data) / "dataset.json"))
    except _errors() as exc:
        return fail(str(exc))
    log = None if args.json else (lambda s: print(s, flush=True))
    try:
        result = evaluate(per, ds, args.limit, log)
    except ValueError as exc:  # the module errors, and a pair image that cannot be read
        return fail(str(exc))
    data_info = {"root": str(ds.root), "seed": ds.info.seed, "jitter": ds.info.jitter}
    commands = _commands(per.p.sidecar, ds.info, " ".join(sys.argv[1:]))
    try:
        report = write_report(
            result, args.out, args.title, data_info, per.p.sidecar, commands=commands
        )
        if args.record and per.p.path is not None:
            _record(per.p, ds, args.data, result)
    except OSError as exc:
        return fail(f"{exc.filename or args.out}: cannot write ({exc.strerror or exc})")
    if args.json:
        print(json.dumps(json_figures(result)))
    else:
        for k, v in json_figures(result).items():
            print(f"{k:26s} {v}")
        print(f"report: {report}")
    return 0


def _eval_option_problem(args) -> str | None:
    """What is wrong with eval's numeric options, or None."""
    if args.limit is not None and args.limit < 1:
        return f"--limit: must be at least 1 pair, got {args.limit}"
    if args.threads < 1:
        return f"--threads: must be at least 1, got {args.threads}"
    if args.keep is not None and not 0.0 < args.keep <= 1.0:
        return f"--keep: must be a score in (0, 1], got {args.keep}"
    return None


def _record(p, ds, data_arg: str, result: dict) -> None:
    """Write the figures into the weights' sidecar ``metrics``, under the data's name; a
    run on the first N pairs only gets its own entry, never replacing the whole run's."""
    from vision.evaluate import json_figures
    from vision.weights import write_sidecar

    side = dict(p.sidecar)
    metrics = dict(side.get("metrics") or {})
    key = f"{Path(data_arg).name} (seed {ds.info.seed}, jitter {ds.info.jitter})"
    if result["pairs"] < len(ds):
        key += f", first {result['pairs']} pairs"
    metrics[key] = json_figures(result)
    side["metrics"] = metrics
    write_sidecar(p.path, side)


def _generate_line(seed, count, jitter, root) -> str:
    j = f" --jitter {jitter}" if jitter and jitter != "none" else ""
    return f"dbrp vision generate --count {count} --seed {seed}{j} -o {root}"


def _training_lines(side: dict) -> list[str]:
    """The data and training commands of one sidecar (or its ``init_from``), the
    commands behind its own init first."""
    if not side:
        return []
    out = _training_lines(side.get("init_from") or {})
    data = side.get("data") or {}
    if data.get("seed") is not None and data.get("format") == "dbrp-vision-data/1":
        out.append("# training data")
        out.append(
            _generate_line(data["seed"], data.get("count"), data.get("jitter"), data.get("path"))
        )
    train = side.get("training") or {}
    if train.get("command"):
        out.append(f"{train['command']}   # {train.get('seconds', {}).get('total', '?')} s")
    return out


def training_seeds(side: dict) -> set[int]:
    """The data seeds behind a sidecar's networks: its own and its inits' (``init_from``)."""
    out: set[int] = set()
    while isinstance(side, dict) and side:
        data = side.get("data")
        if isinstance(data, dict) and isinstance(data.get("seed"), int):
            out.add(data["seed"])
        side = side.get("init_from") or {}
    return out


def _commands(side: dict, info, eval_args: str) -> list[str]:
    """The generate / train / eval commands behind a report, as far as the files say
    (for fine-tuned weights, the commands behind their init first)."""
    out = _training_lines(side)
    fusion = side.get("position_fusion") or {}
    if fusion.get("data"):
        fd = fusion["data"]
        out.append("# validation data (position weights per class)")
        out.append(_generate_line(fd.get("seed"), fd.get("pairs"), None, fd.get("path")))
        out.append(f"dbrp vision fit-positions --data {fd.get('path')} --weights WEIGHTS")
    heads_fit = side.get("headings")
    heads = heads_fit.get("data") if isinstance(heads_fit, dict) else None
    if isinstance(heads, dict) and heads:
        count, pairs = heads.get("count", heads.get("pairs")), heads.get("pairs")
        limit = f" --limit {pairs}" if pairs is not None and pairs != count else ""
        out.append("# heading data (which classes show the way they point)")
        out.append(_generate_line(heads.get("seed"), count, heads.get("jitter"), heads.get("path")))
        out.append(f"dbrp vision fit-headings --data {heads.get('path')}{limit} --weights WEIGHTS")
    out.append("# evaluation data")
    out.append(_generate_line(info.seed, info.count, info.jitter, info.root))
    out.append(f"dbrp {eval_args}")
    return out


def parse_table_size(text: str) -> tuple[float, float]:
    """``"XxY"`` in metres to ``(X, Y)``, both finite and positive; raises ValueError
    naming ``--table-size``."""
    import math

    parts = text.lower().split("x")
    try:
        sx, sy = (float(v) for v in parts)
    except ValueError:
        raise ValueError(
            f"--table-size: expected XxY in metres (e.g. 1.0x0.8), got {text!r}"
        ) from None
    if not all(math.isfinite(v) and v > 0 for v in (sx, sy)):
        raise ValueError(f"--table-size: both sides must be positive metres, got {text!r}")
    return sx, sy


def _detect_option_problem(args) -> str | None:
    """What is wrong with detect's sources and outputs, or None (checked before the
    networks run)."""
    import cv2

    loose = [o for o, v in _LOOSE_IMAGE_OPTIONS.items() if getattr(args, v)]
    if args.pair and loose:
        return f"--pair: give either --pair or {', '.join(loose)}, not both"
    if not args.pair and not (args.initial and args.target and args.camera):
        return "detect: give --pair DIR, or --initial, --target and --camera"
    if args.pair and not Path(args.pair).is_dir():
        return f"--pair {args.pair}: no such pair folder (one of DATA/pairs/NNNNNN)"
    if args.output:
        problem = output_problem(args.output, "-o/--output")
        if problem:
            return problem
        if not cv2.haveImageWriter(str(args.output)):
            return f"-o/--output {args.output}: not an image type OpenCV writes (use .png)"
    return output_problem(args.scene, "--scene") if args.scene else None


_LOOSE_IMAGE_OPTIONS = {
    "--initial": "initial",
    "--target": "target",
    "--camera": "camera",
    "--camera-target": "camera_target",
}


def check_image_size(image, camera, image_name: str, camera_file: str) -> None:
    """``ValueError`` with ``dbrp run``'s message for an image of another size than the
    camera file's (``dbrp_console.perception.size_fault``)."""
    from dbrp_console.perception import size_fault

    if (fault := size_fault(image, camera, image_name, camera_file)) is not None:
        raise ValueError(fault)


def _detect_inputs(args):
    """(image paths, their camera files) of ``--pair`` or the loose images."""
    if args.pair:
        pair = Path(args.pair)
        paths = [pair / "initial.png", pair / "target.png"]
        return paths, [pair / "initial.camera.json", pair / "target.camera.json"]
    paths = [Path(args.initial), Path(args.target)]
    return paths, [Path(args.camera), Path(args.camera_target or args.camera)]


def _write_detect_outputs(args, images, ps, size, cat) -> str | None:
    """Draw and write ``-o`` and ``--scene``; the failure's message, or None."""
    import cv2

    from planning.scene_io import scene_to_dict, write_json_atomic
    from vision.draw import draw_pair

    option = "-o/--output"
    try:
        if args.output:
            Path(args.output).parent.mkdir(parents=True, exist_ok=True)
            if not cv2.imwrite(str(args.output), draw_pair(images[0], images[1], ps)):
                return f"{option} {args.output}: OpenCV could not write the image"
        option = "--scene"
        if args.scene:
            write_json_atomic(Path(args.scene), scene_to_dict(ps.to_scene(size, catalogue=cat)))
    except (OSError, cv2.error) as exc:
        path = args.output if option == "-o/--output" else args.scene
        return f"{option} {path}: cannot write ({getattr(exc, 'strerror', None) or exc})"
    return None


def detect_cmd(args) -> int:
    from vision.pipeline import Perceiver
    from vision.preprocess import read_image

    problem = _detect_option_problem(args)
    if problem:
        return fail(problem)
    try:
        size = parse_table_size(args.table_size)
        cat = load_catalogue(args.catalogue)
        paths, cam_files = _detect_inputs(args)
        cams = [load_camera(f) for f in cam_files]
        images = [read_image(p) for p in paths]
        for img, cam, path, cam_file in zip(images, cams, paths, cam_files):
            check_image_size(img, cam, str(path), str(cam_file))
        per = Perceiver.load(args.weights, cat)
    except ValueError as exc:
        return fail(str(exc))
    t0 = time.perf_counter()
    ps = per.perceive(images[0], images[1], cams[0], cams[1])
    wall = time.perf_counter() - t0
    problem = _write_detect_outputs(args, images, ps, size, cat)
    if problem:
        return fail(problem)
    if args.json:
        print(json.dumps(ps.to_dict()))
        return 0
    for o in ps.objects:
        print(
            f"{o.id:14s} {max(o.class_scores.values()):.2f}  "
            f"initial ({o.initial.xy[0]:.3f}, {o.initial.xy[1]:.3f})"
            f"{' on ' + o.initial.on if o.initial.on else ''}  "
            f"target ({o.target.xy[0]:.3f}, {o.target.xy[1]:.3f})"
            f"{' on ' + o.target.on if o.target.on else ''}  match {o.match_confidence:.2f}"
        )
    for view, cls, score in ps.dropped:
        print(f"dropped: a {cls} ({score}) in the {view} image has no partner in the other")
    print(
        f"{len(ps.objects)} objects in {wall:.3f} s "
        + " ".join(f"{k} {v:.3f}" for k, v in ps.timings.items())
    )
    return 0


def _fit_into_sidecar(args, key: str, fit_fn, shortfall_fn) -> tuple[int, dict | None, Path | None]:
    """Run ``fit_fn(perceiver, dataset, limit)`` on ``--data`` (never data of a seed behind
    the networks) and write its result into the weights' sidecar under ``key``, unless
    ``shortfall_fn(fit, classes)`` says it is too thin (the recorded fit then stays).
    Returns the exit code, the fit and the sidecar written (None, None on a refusal)."""
    from vision.data import Dataset
    from vision.pipeline import Perceiver
    from vision.weights import write_sidecar

    try:
        if args.limit is not None and args.limit < 1:
            return fail(f"--limit: must be at least 1 pair, got {args.limit}"), None, None
        if args.threads < 1:
            return fail(f"--threads: must be at least 1, got {args.threads}"), None, None
        per = Perceiver.load(args.weights, threads=args.threads)
        ds = Dataset(args.data)
        if ds.info.seed in training_seeds(per.p.sidecar):
            msg = (
                f"{args.data}: seed {ds.info.seed} is the training data's; "
                "fit on data the networks have not seen"
            )
            return fail(msg), None, None
        fit = fit_fn(per, ds, args.limit)
    except _errors() as exc:
        return fail(str(exc)), None, None
    short = shortfall_fn(fit, per.p.classes)
    if short:
        kept = "the recorded fit is kept" if key in per.p.sidecar else "nothing written"
        return fail(f"{args.data}: {short}; {kept} (fit on more pairs)"), None, None
    side = dict(per.p.sidecar)
    side[key] = fit
    try:
        write_sidecar(per.p.path, side)
    except OSError as exc:
        return fail(f"{per.p.path}: cannot write the sidecar ({exc.strerror or exc})"), None, None
    return 0, fit, per.p.path.with_suffix(".json")


def fit_positions_cmd(args) -> int:
    from vision.fusion import fit_fusion, fit_shortfall

    rc, fit, written = _fit_into_sidecar(args, "position_fusion", fit_fusion, fit_shortfall)
    if fit is None:
        return rc
    for cls, w in fit["weights"].items():
        e = fit["errors"][cls]
        print(
            f"{cls:10s} point weight {w:.2f}  median cm: point {e['point_cm_median']}, "
            f"box {e['box_cm_median']}, fused {e['fused_cm_median']}  (n={e['n']})"
        )
    print(f"wrote position_fusion into {written}")
    return 0


def fit_headings_cmd(args) -> int:
    from vision.heading_fit import fit_headings, fit_shortfall

    rc, fit, written = _fit_into_sidecar(args, "headings", fit_headings, fit_shortfall)
    if fit is None:
        return rc
    for cls, row in fit["classes"].items():
        if "separation" not in row:
            print(
                f"{cls:10s} too few pairs to fit (same {row['pairs'][0]}, turned {row['pairs'][1]})"
            )
            continue
        print(
            f"{cls:10s} {'used' if row['used'] else 'not used':8s} separation "
            f"{row['separation']:5.2f}  gap same {row['same'][0]:+.3f} +- {row['same'][1]:.3f}, "
            f"turned {row['turned'][0]:+.3f} +- {row['turned'][1]:.3f}  "
            f"(pairs {row['pairs'][0]} / {row['pairs'][1]})"
        )
    print(f"wrote headings into {written}")
    return 0


def _export_problem(args) -> str | None:
    """What is wrong with export's ``--limit`` and ``-o``, or None: the output must not be
    the data folder or inside it (its files would mix into the data)."""
    if args.limit is not None and args.limit < 1:
        return f"--limit: must be at least 1 pair, got {args.limit}"
    out, data = Path(args.output).resolve(), Path(args.data).resolve()
    if out == data or data in out.parents:
        return f"-o/--output {args.output}: is inside --data {args.data}; write elsewhere"
    return output_problem(args.output, "-o/--output", folder=True)


def export_cmd(args) -> int:
    from vision.data import Dataset
    from vision.yolo import export_yolo

    problem = _export_problem(args)
    if problem:
        return fail(problem)
    try:
        n = export_yolo(Dataset(args.data), args.output, args.limit)
    except _errors() as exc:
        return fail(str(exc))
    except OSError as exc:
        return fail(f"{exc.filename or args.output}: cannot write ({exc.strerror or exc})")
    print(f"wrote {n} images with YOLO labels to {args.output}")
    return 0

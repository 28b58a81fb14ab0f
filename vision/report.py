"""The evaluation report: ``report.md`` with the figures beside the targets and the
paper's, the confusion matrix as a PNG (matplotlib, imported only here), and
``result.json``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from vision.evaluate import CAUSES, JSON_KEYS

TARGETS = {
    "object_f1": (">=", 0.995),
    "relation_accuracy": (">=", 0.995),
    "matching_accuracy": (">=", 0.99),
    "position_error_cm_median": ("<=", 0.5),
    "scene_accuracy": (">=", 0.98),
    "seconds_per_pair": ("<=", 0.25),
}
PAPER = {"scene_accuracy": "0.9826 (simulated), 0.9242 (real)"}


def confusion_figure(result: dict, path: Path) -> Path:
    """The confusion matrix as a PNG (matplotlib imported here, only when asked for)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    classes = list(result["confusion"]["classes"])
    rows = classes + ["background"]
    cols = classes + ["missed"]
    m = np.zeros((len(rows), len(cols)), int)
    for t, p, k in result["confusion"]["counts"]:
        m[rows.index(t), cols.index(p)] += k
    fig, ax = plt.subplots(figsize=(8, 7), dpi=110)
    shown = np.log1p(m)
    ax.imshow(shown, cmap="Blues")
    ax.set_xticks(range(len(cols)), cols, rotation=60, ha="right")
    ax.set_yticks(range(len(rows)), rows)
    ax.set_xlabel("perceived")
    ax.set_ylabel("true")
    for i in range(len(rows)):
        for j in range(len(cols)):
            if m[i, j]:
                ax.text(
                    j,
                    i,
                    str(m[i, j]),
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="white" if shown[i, j] > shown.max() / 2 else "black",
                )
    ax.set_title("Detections per image (true class vs perceived)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def _meets(key: str, value: float | None) -> str:
    if key not in TARGETS or value is None:
        return ""
    op, ref = TARGETS[key]
    ok = value >= ref if op == ">=" else value <= ref
    return "yes" if ok else "**no**"


def cause_table(causes: dict | None, failed: int) -> list[str]:
    """Markdown lines: each cause, the pairs it spoiled, and its count by class
    (``causes``: the ``failure_causes`` of :func:`vision.evaluate.summarise`)."""
    if not causes or not failed:
        return []
    by: dict[str, list[tuple[int, str]]] = {}
    for kind, cls, n in causes["objects"]:
        by.setdefault(kind, []).append((n, cls))
    lines = [
        f"## Why pairs were not perceived exactly (all {failed}; a pair can have several causes)",
        "",
        "| cause | pairs | by class |",
        "|---|---:|---|",
    ]
    for kind, pairs in causes["pairs"].items():
        objs = ", ".join(
            f"{cls} {n}" for n, cls in sorted(by.get(kind, []), key=lambda t: (-t[0], t[1]))
        )
        lines.append(f"| {kind}: {CAUSES.get(kind, kind)} | {pairs} | {objs} |")
    return lines + [""]


def write_report(
    result: dict,
    out: str | Path,
    title: str,
    data_info: dict,
    weights_info: dict,
    figure: bool = True,
    commands: list[str] | None = None,
) -> Path:
    """``report.md`` (+ ``confusion.png`` and ``result.json``) under ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    fig_line = ""
    if figure:
        try:
            confusion_figure(result, out / "confusion.png")
            fig_line = "\n![confusion matrix](confusion.png)\n"
        except ImportError:
            fig_line = "\n(matplotlib is not installed: no confusion figure)\n"
    d = result["details"]
    lines = [
        f"# {title}",
        "",
        f"Data: `{data_info.get('root')}` ({result['pairs']} pairs, seed {data_info.get('seed')}, "
        f"jitter {data_info.get('jitter')!r}). Weights: `{weights_info.get('file')}` "
        f"(sha256 {str(weights_info.get('sha256', ''))[:12]}..., trained on data seed "
        f"{weights_info.get('data', {}).get('seed')}).",
        "",
        "| figure | measured | target | met | paper |",
        "|---|---|---|---|---|",
    ]
    for key in JSON_KEYS[:-1]:
        tgt = TARGETS.get(key)
        tgt_s = f"{tgt[0]} {tgt[1]}" if tgt else ""
        lines.append(
            f"| {key} | {result[key]} | {tgt_s} | {_meets(key, result[key])} | "
            f"{PAPER.get(key, '')} |"
        )
    lines += [
        "",
        f"Detections: precision {d['precision']}, recall {d['recall']} "
        f"({d['true_positives']} right, {d['false_positives']} wrong, "
        f"{d['false_negatives']} missed); {d['hidden_objects']} true objects had no visible "
        "pixel (left out of F1, still needed for scene accuracy).",
        f"Stacking: {d['stack_edges_right']} of {d['stack_edges_true']} true 'on' relations "
        f"found, {d['stack_edges_perceived']} perceived; relation accuracy counts all "
        f"{d['relation_pairs']} object pairs.",
        f"Matching: {d['instances']} instances; {d['identical_looking_instances']} looked "
        "identical to another of the pair (same class, true colours closer than the camera "
        "resolves: vision.evaluate.LOOKALIKE), where either match counts"
        + (
            f"; strictly (either counts only for the {d['identical_colour_instances']} of "
            f"exactly the same colour) {d['matching_accuracy_strict']}."
            if "matching_accuracy_strict" in d
            else "."
        ),
        f"Time per pair (mean over pairs, {d.get('threads', '?')} CPU thread(s), image files "
        f"already read): {result['seconds_per_pair']} s, "
        f"95th percentile {d['seconds_per_pair_p95']} s; by stage "
        + ", ".join(f"{k} {v} s" for k, v in d["stage_seconds_mean"].items())
        + ".",
        fig_line,
    ]
    if commands:
        lines += ["## Commands behind these figures", "", "```"] + list(commands) + ["```", ""]
    lines += cause_table(d.get("failure_causes"), result["pairs"] - d["scenes_right"])
    if d["failures"]:
        lines += ["## Pairs not perceived exactly (first 40)", ""]
        lines += [f"- {f}" for f in d["failures"]]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    return out / "report.md"

"""Why a task failed: its first cause by stage (perception, planning, execution).

Perception is judged by comparing the perceived scene with the true one, object by
object, in the order count, class, match, relation, position: each arrangement's
perceived objects are matched to the true ones by where their stack stands, their
class and how high in the stack they are (Hungarian), and then

- count: a different number of objects;
- class: a matched object of another class;
- match: the object perceived in the target is not the one perceived in the initial
  image (two objects of one class and footprint are interchangeable: the goal is
  checked by class);
- relation: a different base in either arrangement;
- position: a table-level object in another cell, or a footprint turned the other way
  (the planner's grid is 1 cm; the goal check's tolerance is 1 cm, so any cell off is an
  error that the robot carries out faithfully).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from planning.scene import Scene, resolve_positions

PERCEPTION_KINDS = ("count", "class", "match", "relation", "position")
PLANNING_KINDS = ("none found", "refused")
EXECUTION_KINDS = ("grasp lost", "collision", "stack fallen", "goal missed")
STAGES = ("perception", "planning", "execution", "verify")


@dataclass(frozen=True)
class Fault:
    """One thing that went wrong: its stage, kind and what exactly."""

    stage: str
    kind: str
    message: str
    minor: bool = False  # a start position one cell off: the grip uses the finer estimate

    def __str__(self) -> str:
        return f"{self.stage}: {self.kind}: {self.message}"

    def to_dict(self) -> dict:
        out = {"stage": self.stage, "kind": self.kind, "message": self.message}
        if self.minor:
            out["minor"] = True
        return out

    @classmethod
    def from_dict(cls, d: dict) -> Fault:
        minor = d.get("minor")
        if minor is None:  # rows written before the flag: the same rule, from the message
            m = d.get("message", "")
            minor = (
                d.get("kind") == "position"
                and m.startswith("initial image:")
                and ("(1.0 cm off)" in m)
            )
        return cls(d["stage"], d["kind"], d["message"], bool(minor))


def _depth(scene: Scene, which: str, oid: str) -> int:
    d, cur = 0, getattr(scene.obj(oid), which).on
    while cur is not None and d <= len(scene.objects):
        d += 1
        cur = getattr(scene.obj(cur), which).on
    return d


def match_arrangement(perceived: Scene, truth: Scene, which: str) -> dict[str, str]:
    """Perceived id -> true id for one arrangement ("start" or "goal"): by where the
    stack stands (m), then class (1 m), then height in the stack (0.2 m)."""
    pc, tc = resolve_positions(perceived, which), resolve_positions(truth, which)
    p_ids, t_ids = perceived.ids, truth.ids
    if not p_ids or not t_ids:
        return {}
    cost = np.zeros((len(p_ids), len(t_ids)))
    for i, p in enumerate(p_ids):
        po = perceived.obj(p)
        for j, t in enumerate(t_ids):
            to = truth.obj(t)
            d = math.dist(perceived.cell_to_m(pc[p]), truth.cell_to_m(tc[t]))
            cost[i, j] = (
                d
                + (po.cls != to.cls) * 1.0
                + (_depth(perceived, which, p) != _depth(truth, which, t)) * 0.2
            )
    rows, cols = linear_sum_assignment(cost)
    return {p_ids[i]: t_ids[j] for i, j in zip(rows, cols)}


def _where(scene: Scene, which: str, oid: str) -> str:
    on = getattr(scene.obj(oid), which).on
    if on is not None:
        return f"on {on}"
    x, y = scene.cell_to_m(resolve_positions(scene, which)[oid])
    return f"at ({x:.2f}, {y:.2f})"


def perception_faults(perceived: Scene, truth: Scene) -> list[Fault]:
    """Every difference between the perceived and the true scene, in the order count,
    class, match, relation, position (see the module's docstring)."""
    out: list[Fault] = []
    ms = match_arrangement(perceived, truth, "start")
    mg = match_arrangement(perceived, truth, "goal")
    if len(perceived.objects) != len(truth.objects):
        missing = [t for t in truth.ids if t not in ms.values()]
        extra = [p for p in perceived.ids if p not in ms]
        parts = [f"perceived {len(perceived.objects)} objects, the table has {len(truth.objects)}"]
        if missing:
            parts.append(
                "missed " + ", ".join(f"{t} ({_where(truth, 'start', t)})" for t in missing)
            )
        if extra:
            parts.append(
                "extra " + ", ".join(f"{p} ({_where(perceived, 'start', p)})" for p in extra)
            )
        out.append(Fault("perception", "count", "; ".join(parts)))
    seen: set[str] = set()
    for which, m in (("start", ms), ("goal", mg)):
        for p, t in m.items():
            pc, tc = perceived.obj(p).cls, truth.obj(t).cls
            if pc != tc and p not in seen:
                seen.add(p)
                out.append(
                    Fault(
                        "perception",
                        "class",
                        f"{p} ({_where(perceived, which, p)}) is a {tc} ({t}), perceived as a {pc}",
                    )
                )
    for p in perceived.ids:
        a, b = ms.get(p), mg.get(p)
        if a is None or b is None or a == b:
            continue
        ta, tb = truth.obj(a), truth.obj(b)
        if ta.cls == tb.cls and tuple(ta.size) == tuple(tb.size):
            continue  # identical objects: either one reaches the goal
        out.append(
            Fault(
                "perception",
                "match",
                f"{p} is {a} in the initial image but {b} in the target image",
            )
        )
    for which, m in (("start", ms), ("goal", mg)):
        for p, t in m.items():
            pon = getattr(perceived.obj(p), which).on
            ton = getattr(truth.obj(t), which).on
            got = m.get(pon) if pon is not None else None
            if pon is not None and got is None:
                got = "?"
            if got != ton:
                img = "initial" if which == "start" else "target"
                want = f"on {ton}" if ton else "on the table"
                has = f"on {pon}" if pon else "on the table"
                out.append(
                    Fault(
                        "perception",
                        "relation",
                        f"{img} image: {p} ({t}) perceived {has}, truly {want}",
                    )
                )
    for which, m in (("start", ms), ("goal", mg)):
        img = "initial" if which == "start" else "target"
        for p, t in m.items():
            po, to = perceived.obj(p), truth.obj(t)
            if po.cls != to.cls:
                continue
            pp, tp = getattr(po, which), getattr(to, which)
            if pp.at is not None and tp.at is not None and tuple(pp.at) != tuple(tp.at):
                cells = math.dist(pp.at, tp.at)
                d = cells * truth.resolution * 100
                out.append(
                    Fault(
                        "perception",
                        "position",
                        f"{img} image: {p} ({t}) perceived at cell {tuple(pp.at)}, truly "
                        f"{tuple(tp.at)} ({d:.1f} cm off)",
                        minor=which == "start" and cells <= 1.0,
                    )
                )
            if which == "start" and tuple(po.size) != tuple(to.size):
                out.append(
                    Fault(
                        "perception",
                        "position",
                        f"{p} ({t}): footprint perceived {tuple(po.size)} cells, truly "
                        f"{tuple(to.size)} (turned the other way)",
                    )
                )
    order = {k: i for i, k in enumerate(PERCEPTION_KINDS)}
    return sorted(out, key=lambda f: order[f.kind])


def first_cause(
    perception: list[Fault], planning: Fault | None, execution: list[Fault], verify: Fault | None
) -> Fault | None:
    """The first fault by stage: perception, then planning, then execution; a closed
    loop's stop (``verify``) counts only when nothing earlier explains the failure. A
    minor perception fault (a start position one cell off: the robot grips at
    perception's finer estimate, which the rounding does not reach) is the cause only
    when nothing else is."""
    major = [f for f in perception if not f.minor]
    if major:
        return major[0]
    if planning is not None:
        return planning
    if execution:
        return execution[0]
    if verify is not None:
        return verify
    return perception[0] if perception else None

"""Plans as the rest of the product sees them: actions on object ids, the
``dbrp-plan/1`` file, and the result of a planner run."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planning.atomic import write_json_atomic
from planning.numbers import is_number
from planning.scene import Scene

PLAN_FORMAT = "dbrp-plan/1"


class PlanFileError(ValueError):
    """A plan file is malformed; the message names the file and the field."""


@dataclass(frozen=True)
class Action:
    """``move`` an object (and whatever stands on it) to a table cell, or ``stack`` it on a base."""

    kind: str
    object: str
    to: tuple[int, int] | None = None
    on: str | None = None

    def describe(self, scene: Scene | None = None) -> str:
        if self.kind == "stack":
            return f"stack {self.object} on {self.on}"
        if scene is not None and self.to is not None:
            x, y = scene.cell_to_m(self.to)
            return f"move {self.object} to ({x:.2f}, {y:.2f}) m"
        return f"move {self.object} to cell {self.to}"


@dataclass
class Plan:
    scene: str
    mode: str
    actions: list[Action]
    cost: float
    planner: str = ""
    seed: int | None = None
    time_limit: float | None = None
    seconds: float = 0.0
    stats: dict = field(default_factory=dict)


@dataclass
class PlanResult:
    """What ``planning.plan`` returns: the plan (or None) plus how the run went."""

    plan: Plan | None
    solved: bool
    seconds: float
    expansions: int = 0
    first_solution_seconds: float | None = None
    final_cost_seconds: float | None = None
    message: str = ""
    history: list[tuple[float, float]] = field(default_factory=list)  # (seconds, incumbent cost)


def plan_to_dict(plan: Plan, scene: Scene) -> dict:
    acts: list[dict[str, object]] = []
    for a in plan.actions:
        if a.kind == "stack":
            acts.append({"kind": "stack", "object": a.object, "on": a.on})
        else:
            assert a.to is not None  # a move always has its cell
            x, y = scene.cell_to_m(a.to)
            acts.append({"kind": "move", "object": a.object, "to": [x, y]})
    out: dict[str, object] = {
        "format": PLAN_FORMAT,
        "scene": plan.scene,
        "mode": plan.mode,
        "planner": plan.planner,
        "seed": plan.seed,
        "time_limit": plan.time_limit,
        "cost": round(plan.cost, 9),
        "seconds": round(plan.seconds, 3),
        "actions": acts,
    }
    if plan.stats:
        out["stats"] = plan.stats
    return out


def plan_from_dict(data: dict, scene: Scene, source: str = "<plan>") -> Plan:
    if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
        raise PlanFileError(
            f'{source}: not a {PLAN_FORMAT} file ("format" is '
            f"{data.get('format') if isinstance(data, dict) else None!r})"
        )
    raw = data.get("actions")
    if not isinstance(raw, list):
        raise PlanFileError(f'{source}: "actions" must be a list')
    actions = []
    for k, a in enumerate(raw):
        where = f"{source}: actions[{k}]"
        if not isinstance(a, dict):
            raise PlanFileError(f"{where}: expected an object")
        kind, obj = a.get("kind"), a.get("object")
        if kind not in ("move", "stack"):
            raise PlanFileError(f'{where}: "kind" must be move or stack, got {kind!r}')
        if not isinstance(obj, str):
            raise PlanFileError(f'{where}: "object" must be an object id')
        if kind == "stack":
            if not isinstance(a.get("on"), str):
                raise PlanFileError(f'{where}: a stack action needs "on": BASE_ID')
            actions.append(Action("stack", obj, on=a["on"]))
        else:
            to: Any = a.get("to")
            try:
                xy = (float(to[0]), float(to[1]))
                if not (math.isfinite(xy[0]) and math.isfinite(xy[1])):
                    raise ValueError
            except (TypeError, ValueError, IndexError):
                raise PlanFileError(
                    f'{where}: a move action needs "to": [x, y] in metres, got {to!r}'
                ) from None
            actions.append(Action("move", obj, to=scene.m_to_cell(xy)))
    return Plan(
        scene=str(data.get("scene", scene.name)),
        mode=str(data.get("mode", scene.mode)),
        actions=actions,
        cost=_number(data, "cost", source),
        planner=str(data.get("planner", "")),
        seed=data.get("seed"),
        time_limit=data.get("time_limit"),
        seconds=_number(data, "seconds", source),
    )


def _number(data: dict, name: str, source: str) -> float:
    """An optional finite number field of a plan file (absent or null: 0)."""
    v = data.get(name)
    if v is None:
        return 0.0
    if not is_number(v):
        raise PlanFileError(f'{source}: "{name}" must be a number, got {v!r}')
    return float(v)


def save_plan(plan: Plan, scene: Scene, path: str | os.PathLike) -> None:
    write_json_atomic(path, plan_to_dict(plan, scene))


def load_plan(path: str | os.PathLike, scene: Scene) -> Plan:
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except OSError as exc:
        raise PlanFileError(f"{p}: cannot read file: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise PlanFileError(f"{p}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    return plan_from_dict(data, scene, str(p))


@dataclass(frozen=True)
class Progress:
    """Reported by anytime planners while they run (``on_progress`` callback)."""

    elapsed: float
    expansions: int
    incumbent_cost: float | None
    best_open_f: float | None = None
    message: str = ""

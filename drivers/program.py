"""The motion program of one step: the same waypoints for the delta (as G-code), the
simulator (as physics) and the workspace check, so what is checked is what is run."""

from __future__ import annotations

from dataclasses import dataclass

from drivers.base import DriverError, Step
from drivers.profile import Motion

RELEASE_GAP = 0.003  # m: let go this far above the surface so the object settles onto it


@dataclass(frozen=True)
class Op:
    """``move`` to ``xyz`` (table m) at ``speed`` (m/s), ``wait`` for motion to finish,
    ``grip`` or ``release``."""

    kind: str
    label: str
    xyz: tuple[float, float, float] | None = None
    speed: float = 0.0

    @property
    def target(self) -> tuple[float, float, float]:
        """A move's target; a move built without one is named in a DriverError."""
        if self.xyz is None:
            raise DriverError(f"motion op {self.kind} {self.label!r} has no target point")
        return self.xyz


def step_program(step: Step, motion: Motion) -> list[Op]:
    travel = max(step.travel_z, motion.travel_z_min)
    fast = min(step.speed, motion.travel_speed)
    slow = min(step.approach_speed, motion.approach_speed)
    px, py = step.pick
    qx, qy = step.place
    grasp = step.pick_z
    put = step.place_z + step.grasp_offset + RELEASE_GAP
    ops = [Op("release", "open gripper"), Op("move", "over pick", (px, py, travel), fast)]
    if grasp + motion.approach_height < travel:
        ops.append(Op("move", "approach pick", (px, py, grasp + motion.approach_height), fast))
    ops += [
        Op("move", "grasp height", (px, py, grasp), slow),
        Op("wait", "settle at grasp"),
        Op("grip", f"grip {step.object}"),
        Op("move", "lift", (px, py, min(travel, grasp + motion.approach_height)), slow),
        Op("move", "raise to travel", (px, py, travel), fast),
        Op("move", "over place", (qx, qy, travel), fast),
    ]
    if put + motion.approach_height < travel:
        ops.append(Op("move", "approach place", (qx, qy, put + motion.approach_height), fast))
    ops += [
        Op("move", "place height", (qx, qy, put), slow),
        Op("wait", "settle at place"),
        Op("release", f"release {step.object}"),
        Op("move", "retreat", (qx, qy, travel), fast),
        Op("wait", "end of step"),
    ]
    return ops


def moves(ops: list[Op]) -> list[Op]:
    return [o for o in ops if o.kind == "move"]

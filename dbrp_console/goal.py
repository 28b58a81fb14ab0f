"""The session's goal check at the end of a run.

Two views of the table: the believed arrangement (every step reported done, replayed)
against the goal, and the driver's own look at the table where it can take one (the
stand-in reads its physics back) against the true task where the driver has one (the
stand-in's own scene): a perceived scene checked against itself would hide perception's
errors. See docs/architecture.md (the console's modules).
"""

from __future__ import annotations

from dbrp_console.capture import true_task
from dbrp_console.model import Segment
from drivers.base import Driver
from planning.plan import Action
from planning.scene import Scene
from planning.validate import PlanError, replay


def check_goal(
    seg: Segment, done: list[Action], driver: Driver | None, confirmed: Scene | None
) -> tuple[bool, str]:
    """``(reached, message)`` for segment ``seg`` after its ``done`` actions; ``confirmed``
    is the scene the operator confirmed (the check's fallback when the driver has no true
    task)."""
    try:
        replay(seg.scene, done, require_goal=True)
        ok, msg = True, "believed arrangement matches the target"
    except PlanError as exc:
        ok, msg = False, f"believed arrangement: {exc.reason}"
    truth = true_task(driver) or confirmed
    got = driver.check_goal(truth) if driver is not None and truth is not None else None
    if driver is not None and got is not None:
        ok = ok and got.ok
        against = "the true task" if truth is not confirmed else "the confirmed scene"
        msg = f"{msg}; {driver.name} table: {got.message} (checked against {against})"
    return ok, msg

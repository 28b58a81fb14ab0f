"""Drop the wasted actions of a valid plan: the last pass before a plan is returned.

A search that ends on its deadline, or a refinement that never reached part of a long
plan, can hand back an action the plan does not need: an object put back where it
stands, or a move whose place nothing uses before the object moves again. The
validator finds them (:func:`planning.validate.wasted_actions`, each one checked by a
replay of the plan without it, so removing it keeps the plan valid and costs no more);
this pass removes them one at a time, re-checking after each removal, until none is
left. See docs/architecture.md ("Planning").
"""

from __future__ import annotations

from planning.catalogue import Catalogue
from planning.plan import Action
from planning.scene import Scene
from planning.validate import replay


def prune_wasted(
    scene: Scene,
    actions: list[Action],
    stacking: str = "ds",
    catalogue: Catalogue | None = None,
    max_rounds: int | None = None,
) -> tuple[list[Action], int]:
    """``(actions without their wasted ones, how many were removed)``. ``actions`` must be
    a valid plan for ``scene`` (a :class:`~planning.validate.PlanError` otherwise). Each
    round replays the plan with the waste check and removes the first wasted action, so
    the result is valid, costs no more, and has no warning left (``max_rounds`` caps the
    rounds, e.g. for a caller on a deadline)."""
    removed = 0
    while max_rounds is None or removed < max_rounds:
        rep = replay(scene, actions, stacking, catalogue=catalogue, check_waste=True)
        if not rep.warnings:
            break
        k = rep.warnings[0].step
        actions = actions[:k] + actions[k + 1 :]
        removed += 1
    return actions, removed

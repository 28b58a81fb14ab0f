"""The planning library: dynamic-buffer rearrangement planning (see docs/architecture.md).

Public entry points: :func:`plan`, :func:`validate`, :func:`load_scene`.
"""

from planning.api import DEFAULT_PLANNER, PLANNERS, PlannerError, plan, stacking_of
from planning.catalogue import Catalogue, CatalogueError, default_catalogue, load_catalogue
from planning.plan import Action, Plan, PlanFileError, PlanResult, Progress, load_plan, save_plan
from planning.scene import Placement, Scene, SceneError, SceneObject, check_scene, validate_scene
from planning.scene_io import load_scene, save_scene
from planning.validate import PlanError, validate

__all__ = [
    "DEFAULT_PLANNER",
    "PLANNERS",
    "PlannerError",
    "plan",
    "stacking_of",
    "Catalogue",
    "CatalogueError",
    "default_catalogue",
    "load_catalogue",
    "Action",
    "Plan",
    "PlanFileError",
    "PlanResult",
    "Progress",
    "load_plan",
    "save_plan",
    "Placement",
    "Scene",
    "SceneError",
    "SceneObject",
    "check_scene",
    "validate_scene",
    "load_scene",
    "save_scene",
    "PlanError",
    "validate",
]

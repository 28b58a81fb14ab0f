"""The stand-in's fixed world: the table (a static box a margin larger than the scene's
table) and the gripper's visuals (an effector plate and two fingers), which carry no
collision shapes, so the gripper never shoves neighbours; the grasp itself is a
constraint (``drivers.sim_motion``).
"""

from __future__ import annotations

from collections.abc import Iterable

import pybullet as p

OPEN_GAP = 0.12  # m between the fingers when the gripper is open
PARKED = (0.0, 0.0, 50.0)  # where hidden visuals wait, far out of the camera's view


def build_table(client: int, table_size: tuple[float, float]) -> int:
    """A static table top (5 cm beyond the scene's table on every side), its top at z = 0."""
    sx, sy = table_size
    m = 0.05
    col = p.createCollisionShape(
        p.GEOM_BOX, halfExtents=(sx / 2 + m, sy / 2 + m, 0.02), physicsClientId=client
    )
    vis = p.createVisualShape(
        p.GEOM_BOX,
        halfExtents=(sx / 2 + m, sy / 2 + m, 0.02),
        rgbaColor=(0.62, 0.66, 0.6, 1),
        physicsClientId=client,
    )
    table = p.createMultiBody(
        0, col, vis, basePosition=(sx / 2, sy / 2, -0.02), physicsClientId=client
    )
    p.changeDynamics(table, -1, lateralFriction=1.0, restitution=0.0, physicsClientId=client)
    return table


class GripperVisual:
    """Effector plate and two fingers, visual only; ``gap`` is the fingers' opening (m)."""

    def __init__(self, client: int) -> None:
        self.client = client
        plate = p.createVisualShape(
            p.GEOM_CYLINDER,
            radius=0.04,
            length=0.015,
            rgbaColor=(0.2, 0.2, 0.22, 1),
            physicsClientId=client,
        )
        finger = p.createVisualShape(
            p.GEOM_BOX,
            halfExtents=(0.006, 0.012, 0.04),
            rgbaColor=(0.85, 0.85, 0.2, 1),
            physicsClientId=client,
        )
        self.plate: int = p.createMultiBody(
            0, -1, plate, basePosition=(0, 0, 1), physicsClientId=client
        )
        self.fingers: list[int] = [
            p.createMultiBody(0, -1, finger, basePosition=(0, 0, 1), physicsClientId=client)
            for _ in range(2)
        ]
        self.gap = OPEN_GAP

    def move(self, xyz: tuple[float, float, float]) -> None:
        """Draw the gripper with its effector point at ``xyz`` (table m)."""
        x, y, z = xyz
        c = self.client
        p.resetBasePositionAndOrientation(
            self.plate, (x, y, z + 0.055), (0, 0, 0, 1), physicsClientId=c
        )
        g = self.gap / 2 + 0.006
        for f, s in zip(self.fingers, (-1, 1), strict=True):
            p.resetBasePositionAndOrientation(
                f, (x + s * g, y, z + 0.01), (0, 0, 0, 1), physicsClientId=c
            )

    def hide(self) -> list[int]:
        """Park the visuals out of the camera's view (returns the bodies moved)."""
        moved = [self.plate, *self.fingers]
        for b in moved:
            p.resetBasePositionAndOrientation(b, PARKED, (0, 0, 0, 1), physicsClientId=self.client)
        return moved


REST_SPEED = 1e-3  # m/s, rad/s: a body slower than this (every component) is at rest
REST_CHECK_TICKS = 12  # physics ticks between two looks at whether the world is at rest


class RestWatch:
    """Whether every body of the world has come to rest, so that a tick with nothing held
    can skip the physics (it cannot change a world at rest). Looked at every
    :data:`REST_CHECK_TICKS` ticks; two quiet looks in a row mean at rest. Counted in
    ticks, not time, so a run is the same on any machine."""

    def __init__(self, client: int) -> None:
        self.client = client
        self.resting = False
        self._quiet_looks = 0
        self._since_look = 0

    def disturb(self) -> None:
        """Something changed (a grip, a release, a layout, a body moved from outside)."""
        self.resting = False
        self._quiet_looks = 0
        self._since_look = 0

    def ticked(self, bodies: Iterable[int]) -> None:
        """One physics tick ran with nothing held: look at the bodies when it is time."""
        self._since_look += 1
        if self._since_look < REST_CHECK_TICKS:
            return
        self._since_look = 0
        still = all(
            max(map(abs, (*lin, *ang))) < REST_SPEED
            for lin, ang in (p.getBaseVelocity(b, physicsClientId=self.client) for b in bodies)
        )
        self._quiet_looks = self._quiet_looks + 1 if still else 0
        self.resting = self._quiet_looks >= 2

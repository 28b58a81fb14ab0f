"""Reachability: every point and every straight segment of a plan checked against the
delta's kinematics and joint limits before anything is sent to the robot.

Segments are sampled every ``motion.segment_step`` (5 mm by default); with the bundled
geometry a joint moves well under a degree between samples, so a limit cannot be
crossed and recrossed unseen between two samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drivers.base import DriverError, Step
from drivers.kinematics import inverse
from drivers.profile import RobotProfile
from drivers.program import moves, step_program


class WorkspaceError(DriverError):
    """A point of a step is out of reach; names the step, the point and why."""

    def __init__(self, step: int | None, label: str, table_xyz, robot_xyz, reason: str) -> None:
        self.step = step
        self.label = label
        self.table_xyz = table_xyz
        self.robot_xyz = robot_xyz
        self.reason = reason
        where = f"step {step + 1}" if step is not None else "move"
        t = ", ".join(f"{v:.3f}" for v in table_xyz) if table_xyz is not None else "?"
        r = ", ".join(f"{v:.1f}" for v in robot_xyz)
        super().__init__(
            f"{where}: {label} at table ({t}) m = robot ({r}) mm is unreachable: {reason}"
        )


@dataclass(frozen=True)
class Reach:
    ok: bool
    reason: str = ""
    angles: tuple[float, float, float] | None = None


def explain(profile: RobotProfile, angles: np.ndarray, z: float) -> str:
    """Why joint angles (NaN = no solution) are not acceptable; empty when they are."""
    if z + profile.geometry.tool_offset >= 0:
        return "above the base plane"
    for k, a in enumerate(angles, start=1):
        if not math.isfinite(a):
            return f"outside the reachable workspace (arm {k} cannot reach)"
        if a < profile.joint_min - 1e-9:
            return (
                f"arm {k} would be at {a:.1f} deg, past the joint limit {profile.joint_min:.1f} deg"
            )
        if a > profile.joint_max + 1e-9:
            return (
                f"arm {k} would be at {a:.1f} deg, past the joint limit {profile.joint_max:.1f} deg"
            )
    return ""


def reach(profile: RobotProfile, robot_xyz) -> Reach:
    ang = inverse(profile.geometry, *robot_xyz)
    why = explain(profile, ang, robot_xyz[2])
    angles = None if why else (float(ang[0]), float(ang[1]), float(ang[2]))
    return Reach(ok=not why, reason=why, angles=angles)


def reachable_mask(profile: RobotProfile, pts: np.ndarray) -> np.ndarray:
    """Boolean mask over robot points (N, 3)."""
    ang = inverse(profile.geometry, pts[:, 0], pts[:, 1], pts[:, 2])
    ok = np.all(np.isfinite(ang), axis=-1)
    ok &= np.all((ang >= profile.joint_min - 1e-9) & (ang <= profile.joint_max + 1e-9), axis=-1)
    return ok & (pts[:, 2] + profile.geometry.tool_offset < 0)


def segment_samples(a, b, step_mm: float) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, int(math.ceil(np.linalg.norm(b - a) / step_mm)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return a + t * (b - a)


def first_unreachable(profile: RobotProfile, a, b) -> np.ndarray | None:
    """First unreachable robot point on the straight segment a -> b (mm), or None."""
    pts = segment_samples(a, b, profile.motion.segment_step * 1000.0)
    bad = ~reachable_mask(profile, pts)
    return pts[int(np.argmax(bad))] if bad.any() else None


def check_steps(
    steps: list[Step], profile: RobotProfile, start: tuple[float, float, float] | None = None
) -> None:
    """Raise :class:`WorkspaceError` at the first unreachable point or segment of the
    whole plan (from ``start``, robot mm, default the profile's home)."""
    cal = profile.calibration
    prev = (start[0], start[1], start[2]) if start is not None else profile.motion.home
    r = reach(profile, prev)
    if not r.ok:
        raise WorkspaceError(None, "start position", cal.to_table(*prev), prev, r.reason)
    for s in steps:
        for op in moves(step_program(s, profile.motion)):
            assert op.xyz is not None  # moves() yields only the ops that move
            p = cal.to_robot(*op.xyz)
            r = reach(profile, p)
            if not r.ok:
                raise WorkspaceError(s.index, f"point '{op.label}'", op.xyz, p, r.reason)
            bad = first_unreachable(profile, prev, p)
            if bad is not None:
                why = reach(profile, tuple(bad)).reason
                raise WorkspaceError(
                    s.index,
                    f"segment to '{op.label}' passes a point",
                    cal.to_table(*bad),
                    tuple(bad),
                    why,
                )
            prev = p

"""Closed-form kinematics of the classic rotary delta robot (three arms at 120 degrees).

Robot frame: millimetres, origin at the centre of the base triangle, ``z`` negative
downwards (docs/architecture.md "Units and frames"). Arm 1 lies along ``-y``; arms 2 and 3
follow at +/-120 degrees.
A joint angle of 0 means the upper arm is horizontal, positive angles point it down.
The equations are the well-known ones for this geometry (base and effector given as
equilateral triangle sides), written out here so that forward and inverse are exact
inverses of each other; both accept numpy arrays for fast workspace sampling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SQRT3 = math.sqrt(3.0)
TAN30 = 1.0 / SQRT3
SIN120 = SQRT3 / 2.0
COS120 = -0.5


@dataclass(frozen=True)
class DeltaGeometry:
    """Triangle sides and arm lengths in mm; ``tool_offset`` is how far the fingertip
    centre (the point we command) hangs below the effector plate's centre."""

    base_side: float
    effector_side: float
    upper_arm: float
    forearm: float
    tool_offset: float = 0.0

    def __post_init__(self) -> None:
        for name in ("base_side", "effector_side", "upper_arm", "forearm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"geometry.{name} must be positive, got {getattr(self, name)!r}")
        if self.tool_offset < 0:
            raise ValueError(f"geometry.tool_offset must not be negative, got {self.tool_offset!r}")


def _angle_yz(g: DeltaGeometry, x0, y0, z0):
    """Angle (degrees) of the arm in the YZ plane for the effector centre (x0, y0, z0);
    NaN where the point cannot be reached by this arm."""
    y1 = -0.5 * TAN30 * g.base_side
    y0 = y0 - 0.5 * TAN30 * g.effector_side
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (x0 * x0 + y0 * y0 + z0 * z0 + g.upper_arm**2 - g.forearm**2 - y1 * y1) / (2.0 * z0)
        b = (y1 - y0) / z0
        d = -((a + b * y1) ** 2) + g.upper_arm * (b * b * g.upper_arm + g.upper_arm)
        yj = (y1 - a * b - np.sqrt(np.where(d >= 0, d, np.nan))) / (b * b + 1.0)
        zj = a + b * yj
        theta = np.degrees(np.arctan2(-zj, y1 - yj))
    return theta


def inverse(g: DeltaGeometry, x, y, z):
    """Joint angles (deg) for the tool point ``(x, y, z)`` mm; entries are NaN where a
    point is out of reach. Scalars in, a length-3 array out; arrays in, shape (..., 3)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    z = np.asarray(z, dtype=float) + g.tool_offset
    t1 = _angle_yz(g, x, y, z)
    t2 = _angle_yz(g, x * COS120 + y * SIN120, y * COS120 - x * SIN120, z)
    t3 = _angle_yz(g, x * COS120 - y * SIN120, y * COS120 + x * SIN120, z)
    out = np.stack([t1, t2, t3], axis=-1)
    # Only solutions below the base plane are physical for this robot.
    out = np.where((z < 0)[..., None], out, np.nan)
    return out


def forward(g: DeltaGeometry, angles):
    """Tool point (mm) for joint angles (deg), shape (..., 3); NaN where the three
    forearm spheres do not meet."""
    th = np.radians(np.asarray(angles, dtype=float))
    t1, t2, t3 = th[..., 0], th[..., 1], th[..., 2]
    t = (g.base_side - g.effector_side) * TAN30 / 2.0
    rf, re = g.upper_arm, g.forearm
    y1 = -(t + rf * np.cos(t1))
    z1 = -rf * np.sin(t1)
    y2 = (t + rf * np.cos(t2)) * 0.5
    x2 = y2 * SQRT3
    z2 = -rf * np.sin(t2)
    y3 = (t + rf * np.cos(t3)) * 0.5
    x3 = -y3 * SQRT3
    z3 = -rf * np.sin(t3)
    dnm = (y2 - y1) * x3 - (y3 - y1) * x2
    w1 = y1 * y1 + z1 * z1
    w2 = x2 * x2 + y2 * y2 + z2 * z2
    w3 = x3 * x3 + y3 * y3 + z3 * z3
    a1 = (z2 - z1) * (y3 - y1) - (z3 - z1) * (y2 - y1)
    b1 = -((w2 - w1) * (y3 - y1) - (w3 - w1) * (y2 - y1)) / 2.0
    a2 = -(z2 - z1) * x3 + (z3 - z1) * x2
    b2 = ((w2 - w1) * x3 - (w3 - w1) * x2) / 2.0
    a = a1 * a1 + a2 * a2 + dnm * dnm
    b = 2.0 * (a1 * b1 + a2 * (b2 - y1 * dnm) - z1 * dnm * dnm)
    c = (b2 - y1 * dnm) ** 2 + b1 * b1 + dnm * dnm * (z1 * z1 - re * re)
    disc = b * b - 4.0 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        z0 = -0.5 * (b + np.sqrt(np.where(disc >= 0, disc, np.nan))) / a
        x0 = (a1 * z0 + b1) / dnm
        y0 = (a2 * z0 + b2) / dnm
    return np.stack([x0, y0, z0 - g.tool_offset], axis=-1)

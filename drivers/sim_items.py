"""The small graspable items' shapes: utensils (fork tines, a spoon's oval bowl, a knife's
pointed blade and dark handle), the banana's curve and round fruit with stem and leaf, so
that a camera straight above tells them apart (docs/architecture.md, "Vision data").
"""

from __future__ import annotations

import math

import pybullet as p

from drivers.sim_parts import LEAF, STEEL, STEM, Part


def utensil_parts(name: str, sx: float, sy: float, hz: float) -> list[Part]:
    """Flat utensils, long axis along ``y`` when ``sy >= sx``, head towards ``+``."""
    along_y = sy >= sx
    L, W = (sy, sx) if along_y else (sx, sy)
    t = min(hz, 0.006)
    z = -hz + t

    def box(c_long: float, half_long: float, half_short: float, c_short: float = 0.0, **kw):
        if along_y:
            return Part("box", (c_short, c_long, z), (half_short, half_long, t), **kw)
        return Part("box", (c_long, c_short, z), (half_long, half_short, t), **kw)

    def disc(c_long: float, r: float, **kw):
        pos = (0.0, c_long, z) if along_y else (c_long, 0.0, z)
        return Part("cylinder", pos, radius=r, length=2 * t, **kw)

    y0 = -L / 2
    if name == "fork":
        handle, neck, palm = 0.52 * L, 0.1 * L, 0.07 * L
        tine = L - handle - neck - palm
        parts = [
            box(y0 + handle / 2, handle / 2, 0.18 * W),
            box(y0 + handle + neck / 2, neck / 2, 0.28 * W),
            box(y0 + handle + neck + palm / 2, palm / 2, 0.5 * W),
        ]
        tw = W / 7
        for k in range(4):
            c = -W / 2 + tw / 2 + k * 2 * tw
            parts.append(box(L / 2 - tine / 2, tine / 2, tw / 2, c_short=c))
        return parts
    if name == "spoon":
        handle = 0.58 * L
        head = L - handle
        r = W / 2
        off = max(head / 2 - r, 0.0)
        hc = L / 2 - head / 2
        return [
            box(y0 + handle / 2, handle / 2, 0.16 * W),
            disc(hc - off, r),
            disc(hc + off, r),
            box(hc, off, r * 0.999),
            disc(hc, 0.7 * r, shade=0.72, collide=False),
        ]
    if name == "knife":
        handle = 0.38 * L
        blade = L - handle
        tip = 0.45 * W
        parts = [
            box(y0 + handle / 2, handle / 2, 0.3 * W, shade=1.0),
            box(y0 + handle + 0.01, 0.01, 0.36 * W, colour=STEEL),
            box(y0 + handle + (blade - tip) / 2, (blade - tip) / 2, 0.45 * W, colour=STEEL),
        ]
        # the point: a square turned 45 degrees, half inside the blade's end
        q = p.getQuaternionFromEuler((0, 0, math.pi / 4))
        c = L / 2 - tip
        half = 0.45 * W / math.sqrt(2) * 0.999
        pos = (0.0, c, z) if along_y else (c, 0.0, z)
        parts.append(Part("box", pos, (half, half, t), orn=q, colour=STEEL))
        return parts
    # unknown utensil-shaped class: handle and head
    head_len = 0.35 * L
    handle_len = L - head_len
    return [
        box(y0 + handle_len / 2, handle_len / 2, 0.35 * W / 2),
        box(L / 2 - head_len / 2, head_len / 2, W / 2),
    ]


def banana_parts(sx: float, sy: float, hz: float) -> list[Part]:
    """Upright capsules along an arc (a curved band from above), dark tips."""
    along_y = sy >= sx
    L, W = (sy, sx) if along_y else (sx, sy)
    r = min(0.3 * W, hz)
    sag = W - 2 * r
    n = 11
    half_chord = L / 2 - r
    R = (half_chord**2 + sag**2) / (2 * sag) if sag > 1e-4 else 1e6
    length = max(2 * hz - 2 * r, 0.001)
    parts = []
    for k in range(n):
        s = -half_chord + 2 * half_chord * k / (n - 1)
        across = R - math.sqrt(max(R * R - s * s, 0.0)) - sag / 2  # -sag/2 .. +sag/2
        rk = r * (0.7 if k in (0, n - 1) else 1.0)
        s_lim = L / 2 - rk
        s = max(-s_lim, min(s_lim, s))
        pos = (across, s, 0.0) if along_y else (s, across, 0.0)
        tipped = k in (0, n - 1)
        parts.append(
            Part(
                "capsule",
                (pos[0], pos[1], -hz + rk + length / 2),
                radius=rk,
                length=length,
                colour=STEM if tipped else None,
                shade=1.0 - 0.05 * abs(k - n // 2) / n,
            )
        )
    # the first part is the base link: put a middle segment first
    parts.insert(0, parts.pop(n // 2))
    return parts


def fruit_parts(name: str, hx: float, hy: float, hz: float) -> list[Part]:
    r = min(hx, hy)
    h = 2 * hz
    foot = Part("cylinder", (0, 0, -hz + 0.004), radius=0.45 * r, length=0.008, shade=0.7)
    if h > 2 * r + 1e-6:  # pear: a wide body and a smaller top leaning to one side
        r1, r2 = 0.85 * r, 0.58 * r
        x1, x2 = -(r - r1), r - r2 - 0.05 * r
        return [
            Part("sphere", (x1, 0, -hz + r1), radius=r1),
            Part("sphere", (x2, 0, hz - r2), radius=r2, shade=1.05),
            Part("sphere", ((x1 + x2) / 2, 0, (-hz + r1 + hz - r2) / 2), radius=0.75 * r),
            foot,
            Part(
                "cylinder",
                (x2 + 0.3 * r2, 0, hz - 0.004),
                radius=0.0035,
                length=0.012,
                colour=STEM,
                collide=False,
            ),
        ]
    rr = min(r, hz)
    return [
        Part("sphere", (0, 0, -hz + rr), radius=rr),
        foot,
        Part(
            "cylinder",
            (0.25 * rr, 0, hz - 0.004),
            radius=0.003,
            length=0.01,
            colour=STEM,
            collide=False,
        ),
        Part(
            "box",
            (0.25 * rr + 0.009, 0.004, hz - 0.004),
            (0.008, 0.004, 0.0015),
            orn=p.getQuaternionFromEuler((0, 0, 0.5)),
            colour=LEAF,
            collide=False,
        ),
    ]

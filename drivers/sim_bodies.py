"""PyBullet bodies for the catalogue's classes, built from primitives.

Every body's frame sits at the centre of its footprint, halfway up its height (the
centre of mass), so ``bottom = z - height / 2``; every part stays inside the footprint.
Containers (cups, bowls, trays, pots) get a floor of the class's ``rest`` thickness and
walls of :data:`drivers.heights.WALL`, so a child that fits lands on the floor at
``rest`` and one that does not lies on the rim at the full height, as
``drivers.heights`` predicts.

The shapes tell the classes apart from a camera straight above (docs/architecture.md,
"Vision data"): fork tines, a spoon's oval bowl, a knife's pointed blade and dark
handle; a pear's narrower, leaning top; a curved banana; a mug's handle; a paper cup's
lip; a bowl's sloping inside; a square woven basket with handle lugs, a round pot with
dark handles, a box with a lid edge. Parts marked ``collide=False`` are visual only
(handles and lids that would otherwise change how children rest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pybullet as p

from drivers.heights import WALL
from planning.catalogue import ObjectClass

MASS = {
    "utensil": 0.05,
    "sphere": 0.15,
    "capsule": 0.12,
    "cup": 0.12,
    "bowl": 0.25,
    "tray": 0.4,
    "box": 0.5,
}
FRICTION = 1.0
Rgba = tuple[float, float, float, float]
STEM = (0.35, 0.25, 0.1, 1.0)
LEAF = (0.25, 0.55, 0.2, 1.0)
STEEL = (0.78, 0.78, 0.82, 1.0)
POT_RADIUS = 1.0  # a pot's wall ring sits at the full footprint (children that fit must fit)


@dataclass
class Part:
    kind: str  # "box" | "sphere" | "cylinder" | "capsule"
    pos: tuple[float, float, float]
    half: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    length: float = 0.0
    orn: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    colour: Rgba | None = None  # a fixed colour; None: the body's colour times ``shade``
    shade: float = 1.0
    collide: bool = True


def hex_rgba(colour: str, alpha: float = 1.0) -> Rgba:
    c = colour.lstrip("#")
    if len(c) != 6:
        return (0.5, 0.5, 0.5, alpha)
    return (int(c[0:2], 16) / 255.0, int(c[2:4], 16) / 255.0, int(c[4:6], 16) / 255.0, alpha)


def _shade(rgba: Rgba, f: float) -> Rgba:
    return (min(1.0, rgba[0] * f), min(1.0, rgba[1] * f), min(1.0, rgba[2] * f), rgba[3])


def _ring(
    rx: float,
    ry: float,
    z0: float,
    z1: float,
    n: int = 12,
    shade: float = 1.0,
    collide: bool = True,
    wall: float = WALL,
    shades: tuple[float, ...] | None = None,
) -> list[Part]:
    """A round wall of ``n`` boxes (outer semi-axes ``rx``, ``ry``) between heights
    z0..z1 measured from the body's centre."""
    parts = []
    r_mid = min(rx, ry) - wall / 2
    seg = 2 * r_mid * math.tan(math.pi / n) * 1.08
    for k in range(n):
        a = 2 * math.pi * k / n
        x, y = (rx - wall / 2) * math.cos(a), (ry - wall / 2) * math.sin(a)
        orn = p.getQuaternionFromEuler((0, 0, a))
        s = shades[k % len(shades)] if shades else shade
        parts.append(
            Part(
                "box",
                (x, y, (z0 + z1) / 2),
                (wall / 2, seg / 2, (z1 - z0) / 2),
                orn=orn,
                shade=s,
                collide=collide,
            )
        )
    return parts


def _square_walls(
    hx: float, hy: float, z0: float, z1: float, segments: int = 1, shades=(1.0,)
) -> list[Part]:
    """Four straight walls; ``segments`` > 1 splits each into alternating shades (weave)."""
    zc, hz = (z0 + z1) / 2, (z1 - z0) / 2
    out = []
    for k in range(segments):
        s = shades[k % len(shades)]
        fy0, fy1 = -hy + 2 * hy * k / segments, -hy + 2 * hy * (k + 1) / segments
        fx0 = -hx + WALL + 2 * (hx - WALL) * k / segments
        fx1 = -hx + WALL + 2 * (hx - WALL) * (k + 1) / segments
        cy, hh = (fy0 + fy1) / 2, (fy1 - fy0) / 2
        cx, hw = (fx0 + fx1) / 2, (fx1 - fx0) / 2
        out += [
            Part("box", (hx - WALL / 2, cy, zc), (WALL / 2, hh, hz), shade=s),
            Part("box", (-hx + WALL / 2, cy, zc), (WALL / 2, hh, hz), shade=s),
            Part("box", (cx, hy - WALL / 2, zc), (hw, WALL / 2, hz), shade=s),
            Part("box", (cx, -hy + WALL / 2, zc), (hw, WALL / 2, hz), shade=s),
        ]
    return out


def inner_half(cls: ObjectClass, size: tuple[float, float]) -> tuple[str, float, float]:
    """The free room inside a container, for placing a child off-centre:
    ``("round", r, r)`` or ``("square", hx, hy)`` (half sizes, m)."""
    hx, hy = size[0] / 2, size[1] / 2
    if cls.name in ("pot", "bowl", "mug", "paper-cup") or cls.shape in ("bowl", "cup"):
        r = min(hx, hy) * _ring_factor(cls) - WALL
        return ("round", r, r)
    return ("square", hx - WALL, hy - WALL)


def _ring_factor(cls: ObjectClass) -> float:
    if cls.name == "mug":
        return 0.78
    if cls.name == "paper-cup":
        return 0.9
    if cls.shape == "cup":
        return 0.85
    return POT_RADIUS if cls.name == "pot" else 1.0


def _utensil(name: str, sx: float, sy: float, hz: float) -> list[Part]:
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


def _banana(sx: float, sy: float, hz: float) -> list[Part]:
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


def _fruit(name: str, hx: float, hy: float, hz: float) -> list[Part]:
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


def parts_for(cls: ObjectClass, size: tuple[float, float]) -> list[Part]:
    """Primitive parts for a class at a footprint ``size`` (m) and the catalogue height."""
    sx, sy = size
    hx, hy, h = sx / 2, sy / 2, cls.height
    hz = h / 2
    shape, name = cls.shape, cls.name
    if shape == "box":
        lid = 0.012
        zt = hz + 0.0006
        return [
            Part("box", (0, 0, 0), (hx, hy, hz)),
            # the lid's edge: a darker band just above the top (visual only, so a child
            # still rests on the box's top at the catalogue height)
            Part("box", (hx - lid / 2, 0, zt), (lid / 2, hy, 0.0006), shade=0.7, collide=False),
            Part("box", (-hx + lid / 2, 0, zt), (lid / 2, hy, 0.0006), shade=0.7, collide=False),
            Part(
                "box", (0, hy - lid / 2, zt), (hx - lid, lid / 2, 0.0006), shade=0.7, collide=False
            ),
            Part(
                "box", (0, -hy + lid / 2, zt), (hx - lid, lid / 2, 0.0006), shade=0.7, collide=False
            ),
        ]
    if shape == "tray" and name == "pot":
        floor = max(cls.rest, 0.004)
        r = min(hx, hy) * POT_RADIUS
        parts = [
            Part("cylinder", (0, 0, -hz + floor / 2), radius=r - WALL / 2, length=floor, shade=0.75)
        ]
        parts += _ring(r, r, -hz + floor, hz, n=16)
        parts += _ring(
            r, r, hz - 0.004, hz + 0.0005, n=16, shade=1.25, collide=False, wall=WALL + 0.001
        )
        for s in (-1, 1):  # dark handles on the rim, visual only
            parts.append(
                Part(
                    "box",
                    (s * (r - 0.011), 0, hz + 0.002),
                    (0.011, 0.028, 0.003),
                    colour=(0.08, 0.08, 0.08, 1),
                    collide=False,
                )
            )
        return parts
    if shape == "tray":
        floor = max(cls.rest, 0.004)
        slats = 5
        parts = [
            Part(
                "box",
                (-hx + hx / slats, 0, -hz + floor / 2),
                (hx / slats, hy, floor / 2),
                shade=0.8,
            )
        ]
        for k in range(1, slats):  # the floor in slats of alternating shade
            cx = -hx + (2 * k + 1) * hx / slats
            f = 0.8 if k % 2 == 0 else 0.66
            parts.append(
                Part("box", (cx, 0, -hz + floor / 2), (hx / slats, hy, floor / 2), shade=f)
            )
        parts += _square_walls(hx, hy, -hz + floor, hz, segments=6, shades=(1.0, 0.78))
        if name == "basket":
            for s in (-1, 1):  # handle lugs over two walls, visual only
                parts.append(
                    Part(
                        "box",
                        (0, s * (hy - 0.012), hz + 0.003),
                        (0.045, 0.012, 0.003),
                        shade=0.55,
                        collide=False,
                    )
                )
        return parts
    if shape in ("bowl", "cup"):
        floor = max(cls.rest, 0.004)
        f = _ring_factor(cls)
        rx, ry = hx * f, hy * f
        inner = max(min(rx, ry) - WALL, 0.005)
        parts = [
            Part(
                "cylinder",
                (0, 0, -hz + floor / 2),
                radius=inner + WALL / 2,
                length=floor,
                shade=0.8 if shape == "cup" else 0.9,
            )
        ]
        n = 16 if shape == "bowl" else 12
        parts += _ring(rx, ry, -hz + floor, hz, n=n)
        if shape == "bowl":  # the sloping inside: a lower, inner ring of a lighter shade
            parts += _ring(
                rx - WALL, ry - WALL, -hz + floor, -hz + 0.45 * h, n=n, shade=1.12, collide=False
            )
            parts += _ring(
                rx, ry, hz - 0.004, hz + 0.0005, n=n, shade=0.75, collide=False, wall=0.008
            )
        elif name == "paper-cup":  # a rolled lip, lighter
            parts += _ring(
                hx, hy, hz - 0.005, hz, n=n, shade=1.2, collide=False, wall=hx - rx + WALL
            )
        elif name == "mug":  # a handle on the +x side: two arms and a grip
            arm = hx - rx + 0.004
            parts += [
                Part("box", (rx + arm / 2 - 0.004, 0.013, 0.1 * h), (arm / 2, 0.004, 0.006)),
                Part("box", (rx + arm / 2 - 0.004, -0.013, 0.1 * h), (arm / 2, 0.004, 0.006)),
                Part("box", (hx - 0.004, 0, 0.1 * h), (0.004, 0.017, 0.2 * h)),
            ]
        return parts
    if shape == "sphere":
        return _fruit(name, hx, hy, hz)
    if shape == "capsule":
        return _banana(sx, sy, hz)
    if shape == "utensil":
        return _utensil(name, sx, sy, hz)
    return [Part("box", (0, 0, 0), (hx, hy, hz))]


def _volume(part: Part) -> float:
    if part.kind == "box":
        return 8 * part.half[0] * part.half[1] * part.half[2]
    if part.kind == "sphere":
        return 4 / 3 * math.pi * part.radius**3
    if part.kind == "cylinder":
        return math.pi * part.radius**2 * part.length
    return math.pi * part.radius**2 * (part.length + 4 / 3 * part.radius)


def _masses(parts: list[Part], total: float, balance: bool) -> list[float]:
    """Mass per part, by volume (visual-only parts weigh next to nothing). With
    ``balance`` the two halves along the long axis are weighted so that the centre of
    mass is the footprint centre: a utensil across a rim balances where the plan puts
    it (a real one is held at its balance point, too)."""
    solid = [q.collide or k == 0 for k, q in enumerate(parts)]
    vol = [_volume(q) if s else 0.0 for q, s in zip(parts, solid, strict=True)]
    out = [total * v / sum(vol) if s else 1e-4 for v, s in zip(vol, solid, strict=True)]
    if not balance:
        return out
    xs = [abs(q.pos[0]) for q in parts]
    axis = 0 if max(xs) > max(abs(q.pos[1]) for q in parts) else 1
    neg = [k for k, q in enumerate(parts) if solid[k] and q.pos[axis] < 0]
    pos = [k for k, q in enumerate(parts) if solid[k] and q.pos[axis] >= 0]
    mn, mp = sum(out[k] for k in neg), sum(out[k] for k in pos)
    if not neg or not pos or mn <= 0 or mp <= 0:
        return out
    cn = sum(out[k] * parts[k].pos[axis] for k in neg) / mn
    cp = sum(out[k] * parts[k].pos[axis] for k in pos) / mp
    if cp - cn <= 1e-9:
        return out
    alpha = cp / (cp - cn)  # share of the mass on the negative side
    for k in neg:
        out[k] *= alpha * total / mn
    for k in pos:
        out[k] *= (1 - alpha) * total / mp
    return out


def _shape_args(part: Part) -> dict:
    if part.kind == "box":
        return {"shapeType": p.GEOM_BOX, "halfExtents": part.half}
    if part.kind == "sphere":
        return {"shapeType": p.GEOM_SPHERE, "radius": part.radius}
    if part.kind == "cylinder":
        return {"shapeType": p.GEOM_CYLINDER, "radius": part.radius, "height": part.length}
    return {"shapeType": p.GEOM_CAPSULE, "radius": part.radius, "height": part.length}


def create_body(
    client: int,
    cls: ObjectClass,
    size: tuple[float, float],
    centre: tuple[float, float, float],
    mass: float | None = None,
    yaw: float = 0.0,
    colour: Rgba | None = None,
) -> int:
    """A dynamic compound body for ``cls`` with its frame at ``centre`` (table metres),
    turned by ``yaw`` (radians) about ``z``, in ``colour`` (default: the class colour).
    ``size`` is the footprint before the turn. The first part is the base link (offset
    inside its shape frame), the others are fixed links, so each part keeps its own
    colour."""
    parts = parts_for(cls, size)
    base = colour or hex_rgba(cls.colour)
    col_ids, vis_ids = [], []
    for k, part in enumerate(parts):
        args = _shape_args(part)
        vis = dict(args)
        if "height" in vis:
            vis["length"] = vis.pop("height")
        frame_c, frame_v = {}, {}
        if k == 0:
            frame_c = {"collisionFramePosition": part.pos, "collisionFrameOrientation": part.orn}
            frame_v = {"visualFramePosition": part.pos, "visualFrameOrientation": part.orn}
        if part.collide or k == 0:
            col_ids.append(p.createCollisionShape(**args, **frame_c, physicsClientId=client))
        else:
            col_ids.append(-1)
        rgba = part.colour or _shade(base, part.shade)
        vis_ids.append(
            p.createVisualShape(**vis, **frame_v, rgbaColor=rgba, physicsClientId=client)
        )
    m = MASS.get(cls.shape, 0.2) if mass is None else mass
    n = len(parts)
    masses = _masses(parts, m, balance=cls.shape == "utensil")
    body = p.createMultiBody(
        baseMass=masses[0],
        baseCollisionShapeIndex=col_ids[0],
        baseVisualShapeIndex=vis_ids[0],
        basePosition=centre,
        baseOrientation=p.getQuaternionFromEuler((0, 0, yaw)),
        baseInertialFramePosition=(0, 0, 0),
        linkMasses=masses[1:],
        linkCollisionShapeIndices=col_ids[1:],
        linkVisualShapeIndices=vis_ids[1:],
        linkPositions=[q.pos for q in parts[1:]],
        linkOrientations=[q.orn for q in parts[1:]],
        linkInertialFramePositions=[(0, 0, 0)] * (n - 1),
        linkInertialFrameOrientations=[(0, 0, 0, 1)] * (n - 1),
        linkParentIndices=[0] * (n - 1),
        linkJointTypes=[p.JOINT_FIXED] * (n - 1),
        linkJointAxis=[(0, 0, 0)] * (n - 1),
        physicsClientId=client,
    )
    for link in range(-1, n - 1):
        p.changeDynamics(
            body,
            link,
            lateralFriction=FRICTION,
            rollingFriction=0.002,
            spinningFriction=0.002,
            restitution=0.0,
            physicsClientId=client,
        )
    return body

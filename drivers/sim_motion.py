"""The stand-in's motion and grasp, apart from the physics loop: the delta's straight-line
moves with a trapezoidal speed profile, the choice of what the closing fingers meet at
the effector, and the constraint that pins a gripped body to the effector.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping

import pybullet as p

Xyz = tuple[float, float, float]

GRASP_FORCE = 300.0  # N, the constraint's strength
GRIP_MARGIN = 0.02  # m the fingers open beyond the step's grip width
GRIP_Z_TOLERANCE = 0.005  # m above an object's top / below its bottom that still grips it


def trapezoid(start: Xyz, target: Xyz, speed: float, acc: float, dt: float) -> Iterator[Xyz]:
    """Effector points, one per physics tick of ``dt`` s, along the straight line from
    ``start`` to ``target``: accelerate at ``acc``, cruise at ``speed``, brake (a
    triangle when the move is too short to reach ``speed``). Yields nothing for a move
    shorter than a micrometre."""
    dist = math.dist(start, target)
    if dist < 1e-6:
        return
    t_acc = speed / acc
    d_acc = 0.5 * acc * t_acc**2
    if 2 * d_acc > dist:
        t_acc = math.sqrt(dist / acc)
        d_acc, t_flat = dist / 2, 0.0
        speed = acc * t_acc
    else:
        t_flat = (dist - 2 * d_acc) / speed
    total = 2 * t_acc + t_flat
    n = max(1, int(math.ceil(total / dt)))
    for k in range(1, n + 1):
        t = min(total, k * dt)
        if t < t_acc:
            s = 0.5 * acc * t * t
        elif t < t_acc + t_flat:
            s = d_acc + speed * (t - t_acc)
        else:
            td = total - t
            s = dist - 0.5 * acc * td * td
        f = min(1.0, s / dist)
        x0, y0, z0 = start
        x1, y1, z1 = target
        yield (x0 + f * (x1 - x0), y0 + f * (y1 - y0), z0 + f * (z1 - z0))


def at_grip_point(
    effector: Xyz,
    poses: Mapping[str, Xyz],
    sizes: Mapping[str, tuple[float, float]],
    heights: Mapping[str, float],
    opening: float | None,
) -> list[str]:
    """Objects the closing fingers would meet at ``effector``: footprint around the point,
    side at its height, narrow enough for the ``opening`` (None: any width); widest first
    (the fingers close on the outermost one: a pot, not the apple in it). ``poses`` are
    footprint centres and bottom heights, ``sizes`` footprints, ``heights`` heights (m)."""
    ex, ey, ez = effector
    found = []
    for oid, (x, y, z) in poses.items():
        sx, sy = sizes[oid]
        if abs(ex - x) > sx / 2 or abs(ey - y) > sy / 2:
            continue
        if not (z - GRIP_Z_TOLERANCE <= ez <= z + heights[oid] + GRIP_Z_TOLERANCE):
            continue
        if opening is not None and min(sx, sy) > opening:
            continue  # wider than the open fingers: they are inside it
        found.append((sx * sy, z, oid))
    return [oid for _, _, oid in sorted(found, key=lambda t: (-t[0], -t[1], t[2]))]


def attach(client: int, body: int, effector: Xyz) -> int:
    """Pin ``body`` to the effector point where it is now (a fixed constraint of
    :data:`GRASP_FORCE`); returns the constraint's id."""
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
    inv_pos, inv_orn = p.invertTransform(pos, orn)
    local, _ = p.multiplyTransforms(inv_pos, inv_orn, effector, (0, 0, 0, 1))
    grasp: int = p.createConstraint(
        body,
        -1,
        -1,
        -1,
        p.JOINT_FIXED,
        (0, 0, 0),
        local,
        effector,
        childFrameOrientation=orn,
        physicsClientId=client,
    )
    p.changeConstraint(grasp, maxForce=GRASP_FORCE, physicsClientId=client)
    return grasp


def follow(client: int, grasp: int, effector: Xyz) -> None:
    """Move a grasp constraint's anchor to the effector (the held body follows)."""
    p.changeConstraint(
        grasp, jointChildPivot=effector, maxForce=GRASP_FORCE, physicsClientId=client
    )


def square_in_jaws(
    client: int,
    body: int,
    riders: list[int],
    effector: Xyz,
    size: tuple[float, float],
) -> None:
    """What parallel jaws do to an object standing on the table as they close on it (one
    inside a cup or a bowl is held as it is by the wall): they turn it square to
    themselves (its nearest quarter turn) and push it until it is centred between them
    along the closing axis (across the footprint's narrow side; x for a square one). The
    object and what stands on it (``riders``) move as one rigid stack.

    So a placed object keeps to its footprint (a turned one would stick out of it by up
    to ``size * sin(turn)`` and push a neighbour standing flush), and a pick point that
    perception put off the object's centre across the jaws costs nothing, as on a real
    gripper; along the jaws the offset stays and is carried to the place point."""
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
    yaw = p.getEulerFromQuaternion(orn)[2]
    turn = round(yaw / (math.pi / 2)) * (math.pi / 2) - yaw
    if size[0] <= size[1]:
        shift = (effector[0] - pos[0], 0.0)
    else:
        shift = (0.0, effector[1] - pos[1])
    c, s = math.cos(turn), math.sin(turn)
    for b in (body, *riders):
        bp, bo = p.getBasePositionAndOrientation(b, physicsClientId=client)
        dx, dy = bp[0] - pos[0], bp[1] - pos[1]
        x = pos[0] + c * dx - s * dy + shift[0]
        y = pos[1] + s * dx + c * dy + shift[1]
        roll, pitch, byaw = p.getEulerFromQuaternion(bo)
        q = p.getQuaternionFromEuler((roll, pitch, byaw + turn))
        p.resetBasePositionAndOrientation(b, (x, y, bp[2]), q, physicsClientId=client)
        p.resetBaseVelocity(b, (0, 0, 0), (0, 0, 0), physicsClientId=client)

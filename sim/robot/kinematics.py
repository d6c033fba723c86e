"""Forward and inverse kinematics of NAO's legs, and the whole-body COM.

Forward kinematics walks the joint chain of :data:`sim.robot.model.NAO` (the description the URDF
is generated from). The closed-form leg IK follows the idea of Kofinas, Orfanoudakis & Lagoudakis,
"Complete analytical inverse kinematics for NAO" (ICAR 2013): strip the fixed hip offset, undo the
45° tilt of the HipYawPitch axis, solve the knee from the hip–ankle distance, the ankle roll/pitch
from the hip position seen from the ankle, and the three hip angles as Y–X–Y Euler angles. Its
parameters (hip offset, thigh and tibia lengths, axis tilt) are read from the description, and the
description's shape is checked at import so that the closed form stays its exact inverse.

All poses are 4×4 homogeneous matrices in the torso frame [m]; angles in rad.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from sim.angles import wrap_angle
from sim.robot.errors import RobotError, UnreachablePose
from sim.robot.model import FOOT_LINKS, LEG_JOINTS, NAO, REST_POSTURE, SIDES, Joint
from sim.sides import Side

JOINT_NAMES: tuple[str, ...] = NAO.joint_names
JOINT_INDEX: dict[str, int] = {n: i for i, n in enumerate(JOINT_NAMES)}
LEG_INDEX: dict[str, np.ndarray] = {
    s: np.array([JOINT_INDEX[n] for n in LEG_JOINTS[s]]) for s in SIDES
}
_LIMIT_TOL = 1e-9


def axis_angle(axis: Sequence[float], q: float) -> np.ndarray:
    """Rotation matrix of angle ``q`` [rad] about unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = math.cos(q), math.sin(q)
    t = 1.0 - c
    return np.array(
        [
            [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
            [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
            [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
        ]
    )


def joint_transform(joint: Joint, q: float) -> np.ndarray:
    """Parent-link → child-link transform of ``joint`` at angle ``q``: Tr(xyz) · R_axis(q)."""
    t = np.eye(4)
    t[:3, :3] = axis_angle(joint.axis, q)
    t[:3, 3] = joint.xyz
    return t


def _side(side: str) -> Side:
    if side not in SIDES:
        raise RobotError(f"side must be 'left' or 'right', got {side!r}")
    return Side(side)


def leg_fk(side: str, q: Sequence[float]) -> np.ndarray:
    """Ankle-frame pose of the ``side`` foot in the torso frame for leg angles ``q`` (6,) [rad].

    ``q`` is ordered HipYawPitch, HipRoll, HipPitch, KneePitch, AnklePitch, AnkleRoll. The sole
    is ``FOOT_HEIGHT`` below the ankle frame's origin along its z axis.
    """
    _side(side)
    qa = np.asarray(q, dtype=float)
    if qa.shape != (6,) or not np.all(np.isfinite(qa)):
        raise RobotError(f"leg_fk needs 6 finite joint angles, got {q!r}")
    t = np.eye(4)
    for name, qi in zip(LEG_JOINTS[side], qa, strict=True):
        t = t @ joint_transform(NAO.joint(name), float(qi))
    return t


def _leg_parameters(side: str) -> tuple[np.ndarray, float, float, float]:
    """(hip offset (3,), tilt τ, thigh l1, tibia l2) read from the description, shape checked."""
    j = [NAO.joint(n) for n in LEG_JOINTS[side]]
    expect_axes = [
        None,
        (1.0, 0.0, 0.0),
        (0.0, 1.0, 0.0),
        (0.0, 1.0, 0.0),
        (0.0, 1.0, 0.0),
        (1.0, 0.0, 0.0),
    ]
    for jt, ax in zip(j[1:], expect_axes[1:], strict=True):
        if tuple(jt.axis) != ax:
            raise RuntimeError(f"closed-form IK assumes {jt.name} axis {ax}, got {jt.axis}")
    for k in (1, 2, 5):
        if any(v != 0.0 for v in j[k].xyz):
            raise RuntimeError(f"closed-form IK assumes {j[k].name} at its parent origin")
    for k in (3, 4):
        if j[k].xyz[0] != 0.0 or j[k].xyz[1] != 0.0 or j[k].xyz[2] >= 0.0:
            raise RuntimeError(f"closed-form IK assumes {j[k].name} straight below its parent")
    ux, uy, uz = j[0].axis
    if ux != 0.0 or abs(uy * uy + uz * uz - 1.0) > 1e-12:
        raise RuntimeError("closed-form IK assumes a HipYawPitch axis in the y-z plane")
    tau = math.atan2(uz, uy)  # u = Rx(τ) ŷ
    return np.array(j[0].xyz), tau, -j[3].xyz[2], -j[4].xyz[2]


_LEG_PARAMS = {s: _leg_parameters(s) for s in SIDES}


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def leg_ik(side: str, pose: np.ndarray) -> np.ndarray:
    """Leg angles (6,) [rad] placing the ``side`` ankle frame at ``pose`` (4×4, torso frame).

    Closed form (Kofinas et al. 2013, re-derived for this chain). With u = Rx(τ)ŷ the HipYawPitch
    axis, the chain is
    T = Tr(h)·Rx(τ)Ry(q1)Rx(−τ)·Rx(q2)Ry(q3)·Tr(−l1 ẑ)·Ry(q4)·Tr(−l2 ẑ)·Ry(q5)Rx(q6),
    so M = Rx(−τ)Tr(h)⁻¹T = Ry(q1)Rx(q2−τ)Ry(q3)·…: the knee q4 ≥ 0 follows from |p_M| (law of
    cosines), q6 and q5 from the hip seen in the ankle frame, and (q1, q2−τ, q3) are the Y–X–Y
    Euler angles of the remaining rotation, whose middle angle has a fixed sign inside the HipRoll
    limits, so the solution is unique. Raises :class:`UnreachablePose` when the distance is out of
    reach or any angle leaves its joint limits (no clamping).
    """
    _side(side)
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise RobotError(f"leg_ik needs a finite 4x4 pose, got shape {pose.shape}")
    rot = pose[:3, :3].ravel().tolist()
    return np.array(leg_ik_floats(side, rot, pose[:3, 3].tolist()))


#: Per side: (hip offset, cos/sin of −τ, l1, l2, per-joint (name, lower, upper)) for the float IK.
_IK_CONST = {
    s: (
        tuple(float(v) for v in _LEG_PARAMS[s][0]),
        math.cos(-_LEG_PARAMS[s][1]),
        math.sin(-_LEG_PARAMS[s][1]),
        *_LEG_PARAMS[s][1:],
        tuple((n, NAO.joint(n).lower, NAO.joint(n).upper) for n in LEG_JOINTS[s]),
    )
    for s in SIDES
}


def leg_ik_floats(
    side: str, rot: Sequence[float], pos: Sequence[float], slack: float = 0.0
) -> tuple[float, ...]:
    """:func:`leg_ik` on plain floats, unchecked input: ``rot`` the ankle rotation (9, row-major)
    and ``pos`` its position (3,) in the torso frame; the six angles [rad] as a tuple.

    ``slack`` [rad] ≥ 0: an angle at most this far beyond its joint limit is put on the limit
    (the ankle then misses ``rot``/``pos`` by that angle times its lever); further beyond, the
    pose is refused as without slack. 0, the default, clamps nothing.

    The posture solver's fast path (a gait sample runs the IK 4–8 times; 3×3 numpy products
    cost more than the arithmetic). Same equations as :func:`leg_ik`, written out element-wise.
    """
    (hx, hy, hz), ct, st, tau, l1, l2, limits = _IK_CONST[side]
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = rot
    # rot ← Rx(−τ)·rot, p ← Rx(−τ)·(pos − h)
    r00, r01, r02 = a00, a01, a02
    r10, r11, r12 = ct * a10 - st * a20, ct * a11 - st * a21, ct * a12 - st * a22
    r20, r21, r22 = st * a10 + ct * a20, st * a11 + ct * a21, st * a12 + ct * a22
    dy, dz = pos[1] - hy, pos[2] - hz
    px, py, pz = pos[0] - hx, ct * dy - st * dz, st * dy + ct * dz
    d2 = px * px + py * py + pz * pz
    c4 = (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if c4 > 1.0 + 1e-12 or c4 < -1.0:
        raise UnreachablePose(
            side,
            f"hip-ankle distance {math.sqrt(d2):.4f} m outside [{abs(l1 - l2):.4f}, "
            f"{l1 + l2:.4f}] m",
        )
    q4 = math.acos(min(1.0, c4))
    # hip position in the ankle frame −rotᵀp: Rx(−q6)·Ry(−q5)·v, v below
    ha0 = -(r00 * px + r10 * py + r20 * pz)
    ha1 = -(r01 * px + r11 * py + r21 * pz)
    ha2 = -(r02 * px + r12 * py + r22 * pz)
    vx, vz = -l1 * math.sin(q4), l2 + l1 * math.cos(q4)
    # Ry(−q5)·v = (w_x, 0, w_z) with w_z of either sign; keep the branch with q6 inside limits
    # (the two differ by π and the AnkleRoll range is narrower than π).
    _, lo6, hi6 = limits[5]
    wz = math.hypot(ha1, ha2)
    q6 = math.atan2(ha1, ha2)
    alt = math.atan2(-ha1, -ha2)
    inside = lo6 - _LIMIT_TOL <= q6 <= hi6 + _LIMIT_TOL
    alt_inside = lo6 - _LIMIT_TOL <= alt <= hi6 + _LIMIT_TOL
    # neither inside: keep the branch nearer zero, so the refusal names AnkleRoll (the other
    # branch turns the whole hip by π and would be refused as a HipYawPitch of ±π)
    if (not inside and alt_inside) or (not inside and not alt_inside and abs(alt) < abs(q6)):
        wz, q6 = -wz, alt
    q5 = wrap_angle(math.atan2(vx, vz) - math.atan2(ha0, wz))
    # n = rot·(Ry(q4 + q5)·Rx(q6))ᵀ, M = Ry(a)Rx(q6) = [[ca, sa s6, sa c6], [0, c6, −s6],
    # [−sa, ca s6, ca c6]]: n[i][j] = Σ_k rot[i][k]·M[j][k]
    ca, sa = math.cos(q4 + q5), math.sin(q4 + q5)
    c6, s6 = math.cos(q6), math.sin(q6)
    n01 = r01 * c6 - r02 * s6
    n11 = r11 * c6 - r12 * s6
    n21 = r21 * c6 - r22 * s6
    n10 = r10 * ca + r11 * sa * s6 + r12 * sa * c6
    n12 = -r10 * sa + r11 * ca * s6 + r12 * ca * c6
    # Y–X–Y Euler angles come in two branches, (q1, b, q3) and (q1 + π, −b, q3 + π). Keep the
    # one with cos q1 ≥ 0 (HipYawPitch lies inside ±π/2), i.e. sin b of the sign of n[2, 1]: a
    # pose out of HipRoll reach is then refused as a HipRoll angle beyond its limit, not as a
    # HipYawPitch of ±π. Inside the limits this is the branch where q2 − τ has the sign of −τ.
    sign = 1.0 if tau < 0.0 else -1.0  # sign of q2 − τ inside the HipRoll limits
    if abs(n21) > 1e-12:
        sign = math.copysign(1.0, n21)
    b = sign * math.acos(max(-1.0, min(1.0, n11)))
    sb = math.sin(b)
    if abs(sb) > 1e-12:
        q1 = math.atan2(n01 / sb, n21 / sb)
        q3 = math.atan2(n10 / sb, -n12 / sb)
    else:  # gimbal (b = 0 or π: HipRoll = τ or τ ± π, beyond both legs' HipRoll limits):
        # the Y–X–Y product is Ry(q1 ± q3)·Rx(b), only the sum or difference is defined; with
        # q1 = 0, q3 = atan2(n[0, 2], n[0, 0]) for both; the limit check below then refuses it
        n00 = r00 * ca + r01 * sa * s6 + r02 * sa * c6
        n02 = -r00 * sa + r01 * ca * s6 + r02 * ca * c6
        q1, q3 = 0.0, math.atan2(n02, n00)
    q = (q1, b + tau, q3, q4, q5, q6)
    clamped = False
    for (name, lo, hi), qi in zip(limits, q, strict=True):
        if not lo - _LIMIT_TOL <= qi <= hi + _LIMIT_TOL:
            if not lo - slack <= qi <= hi + slack:
                raise UnreachablePose(
                    side, f"{name} = {qi:+.4f} rad outside [{lo:+.4f}, {hi:+.4f}]"
                )
            clamped = True
    if clamped:
        return tuple(min(max(v, lo), hi) for (_, lo, hi), v in zip(limits, q, strict=True))
    return q


def joint_vector(q: Mapping[str, float] | np.ndarray) -> np.ndarray:
    """All joint angles (len(JOINT_NAMES),) from a name → angle map (missing = 0) or a vector."""
    if isinstance(q, np.ndarray):
        if q.shape != (len(JOINT_NAMES),):
            raise RobotError(f"joint vector must have shape ({len(JOINT_NAMES)},), got {q.shape}")
        return q.astype(float)
    out = np.zeros(len(JOINT_NAMES))
    for name, v in q.items():
        if name not in JOINT_INDEX:
            raise RobotError(f"unknown joint {name!r}")
        out[JOINT_INDEX[name]] = float(v)
    return out


def link_poses(q: Mapping[str, float] | np.ndarray) -> dict[str, np.ndarray]:
    """Pose (4×4, torso frame) of every link for joint angles ``q`` (see :func:`joint_vector`)."""
    qv = joint_vector(q)
    poses = {NAO.base: np.eye(4)}
    for i, jt in enumerate(NAO.joints):
        poses[jt.child] = poses[jt.parent] @ joint_transform(jt, float(qv[i]))
    return poses


_MASSES = np.array([lk.mass for lk in NAO.links])
_COMS = np.array([lk.com for lk in NAO.links])
_LINK_ORDER = tuple(lk.name for lk in NAO.links)


def com_position(q: Mapping[str, float] | np.ndarray) -> np.ndarray:
    """Whole-body COM (3,) [m] in the torso frame: Σ mᵢ (Rᵢ cᵢ + pᵢ) / Σ mᵢ over all links."""
    poses = link_poses(q)
    acc = np.zeros(3)
    for m, c, name in zip(_MASSES, _COMS, _LINK_ORDER, strict=True):
        t = poses[name]
        acc += m * (t[:3, :3] @ c + t[:3, 3])
    return acc / _MASSES.sum()


def foot_link(side: str) -> str:
    """Name of the ``side`` foot (ankle) link."""
    return FOOT_LINKS[_side(side)]


def _upper_body_moment(posture: Mapping[str, float]) -> tuple[np.ndarray, float]:
    """(Σ mᵢ cᵢ [kg m] in the torso frame, Σ mᵢ [kg]) of every non-leg link at ``posture``."""
    legs = {n for s in SIDES for n in LEG_JOINTS[s]}
    leg_links = {NAO.joint(n).child for n in legs}
    poses = link_poses({k: v for k, v in posture.items() if k not in legs})
    moment, mass = np.zeros(3), 0.0
    for lk in NAO.links:
        if lk.name not in leg_links:
            t = poses[lk.name]
            moment += lk.mass * (t[:3, :3] @ np.array(lk.com) + t[:3, 3])
            mass += lk.mass
    return moment, mass


_UPPER = _upper_body_moment(REST_POSTURE)
_LEG_CHAIN = {
    s: [(NAO.joint(n), NAO.link(NAO.joint(n).child)) for n in LEG_JOINTS[s]] for s in SIDES
}


def _axis_kind(axis: tuple[float, float, float]) -> str | tuple[float, float, float]:
    return {(1.0, 0.0, 0.0): "x", (0.0, 1.0, 0.0): "y"}.get(tuple(axis), tuple(axis))


#: Per side, per leg joint: (axis "x" / "y" / unit vector, xyz, link mass, link COM) as floats.
_LEG_TERMS = {
    s: tuple(
        (_axis_kind(jt.axis), tuple(map(float, jt.xyz)), float(lk.mass), tuple(map(float, lk.com)))
        for jt, lk in _LEG_CHAIN[s]
    )
    for s in SIDES
}
_UPPER_MOMENT = tuple(float(v) for v in _UPPER[0])
_TOTAL_MASS = _UPPER[1] + sum(m for s in SIDES for _, _, m, _ in _LEG_TERMS[s])


def legs_com(q_left: Sequence[float], q_right: Sequence[float]) -> np.ndarray:
    """Whole-body COM (3,) [m], torso frame, with arms and head at :data:`REST_POSTURE`.

    Same sum as :func:`com_position` with the constant upper-body moment precomputed: the fast
    path used by the posture solver every gait sample (:func:`legs_com_floats`).
    """
    return np.array(legs_com_floats(q_left, q_right))


def legs_com_floats(q_left: Sequence[float], q_right: Sequence[float]) -> tuple[float, ...]:
    """:func:`legs_com` on plain floats: the chain T ← T·Tr(xyz)·R_axis(q) written out
    element-wise (rotations about x and y touch two columns), Σ mᵢ (Rᵢ cᵢ + pᵢ) / Σ mᵢ."""
    mx, my, mz = _UPPER_MOMENT
    for side, q in zip(SIDES, (q_left, q_right), strict=True):
        a, b, c, d, e, f, g, h, i = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        px = py = pz = 0.0
        for (kind, (tx, ty, tz), m, (cx, cy, cz)), qi in zip(_LEG_TERMS[side], q, strict=True):
            px, py, pz = (
                px + a * tx + b * ty + c * tz,
                py + d * tx + e * ty + f * tz,
                pz + g * tx + h * ty + i * tz,
            )
            co, si = math.cos(qi), math.sin(qi)
            if kind == "x":  # R·Rx(q): columns 1, 2 turn
                b, c = co * b + si * c, co * c - si * b
                e, f = co * e + si * f, co * f - si * e
                h, i = co * h + si * i, co * i - si * h
            elif kind == "y":  # R·Ry(q): columns 0, 2 turn
                a, c = co * a - si * c, si * a + co * c
                d, f = co * d - si * f, si * d + co * f
                g, i = co * g - si * i, si * g + co * i
            else:
                ux, uy, uz = kind  # Rodrigues, as axis_angle
                t1 = 1.0 - co
                r0, r1, r2 = co + ux * ux * t1, ux * uy * t1 - uz * si, ux * uz * t1 + uy * si
                r3, r4, r5 = uy * ux * t1 + uz * si, co + uy * uy * t1, uy * uz * t1 - ux * si
                r6, r7, r8 = uz * ux * t1 - uy * si, uz * uy * t1 + ux * si, co + uz * uz * t1
                a, b, c, d, e, f, g, h, i = (
                    a * r0 + b * r3 + c * r6, a * r1 + b * r4 + c * r7, a * r2 + b * r5 + c * r8,
                    d * r0 + e * r3 + f * r6, d * r1 + e * r4 + f * r7, d * r2 + e * r5 + f * r8,
                    g * r0 + h * r3 + i * r6, g * r1 + h * r4 + i * r7, g * r2 + h * r5 + i * r8,
                )  # fmt: skip
            mx += m * (a * cx + b * cy + c * cz + px)
            my += m * (d * cx + e * cy + f * cz + py)
            mz += m * (g * cx + h * cy + i * cz + pz)
    return (mx / _TOTAL_MASS, my / _TOTAL_MASS, mz / _TOTAL_MASS)

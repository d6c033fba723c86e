"""Generate ``static/nao/nao.urdf`` from :data:`sim.robot.model.NAO`.

``python -m sim.robot.urdf_gen`` (re)writes the checked-in file; a test checks that the file equals
:func:`urdf_text`. Primitives only (box, cylinder, sphere) with coloured materials, so that both
PyBullet and viser's ``ViserUrdf`` (yourdfpy) read it. Inertias: see the model's docstring.
"""

from __future__ import annotations

import argparse
import math
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, replace
from xml.sax.saxutils import quoteattr

import numpy as np

from sim.robot.errors import RobotError
from sim.robot.kinematics import axis_angle
from sim.robot.model import MATERIALS, NAO, Geom, GeomKind, Link, RobotDescription, rpy_matrix

#: Where the URDF lives in the repository.
URDF_PATH = pathlib.Path(__file__).resolve().parents[2] / "static" / "nao" / "nao.urdf"


def _f(v: float) -> str:
    s = format(float(v), ".10g")
    return "0" if s in ("-0", "0") else s


def _v(vs: tuple[float, ...]) -> str:
    return " ".join(_f(v) for v in vs)


def _geometry(g: Geom) -> str:
    match g.kind:
        case GeomKind.BOX:
            return f'<box size="{_v(g.size)}"/>'
        case GeomKind.CYLINDER:
            return f'<cylinder radius="{_f(g.size[0])}" length="{_f(g.size[1])}"/>'
        case GeomKind.SPHERE:
            return f'<sphere radius="{_f(g.size[0])}"/>'
        case _:
            raise RobotError(f"unknown primitive kind {g.kind!r}")


def _link(lk: Link) -> list[str]:
    return _link_xml(
        lk.name, mass=lk.mass, com=lk.com, inertia=lk.inertia,
        visuals=lk.visuals, collisions=lk.collisions,
    )  # fmt: skip


def _link_xml(
    name: str,
    *,
    mass: float,
    com: tuple[float, ...],
    inertia: np.ndarray,
    visuals: tuple[Geom, ...],
    collisions: tuple[Geom, ...],
) -> list[str]:
    i = inertia
    out = [
        f"  <link name={quoteattr(name)}>",
        "    <inertial>",
        f'      <origin xyz="{_v(com)}" rpy="0 0 0"/>',
        f'      <mass value="{_f(mass)}"/>',
        f'      <inertia ixx="{i[0, 0]:.6e}" ixy="{i[0, 1]:.6e}" ixz="{i[0, 2]:.6e}" '
        f'iyy="{i[1, 1]:.6e}" iyz="{i[1, 2]:.6e}" izz="{i[2, 2]:.6e}"/>',
        "    </inertial>",
    ]
    for g in visuals:
        out += [
            "    <visual>",
            f'      <origin xyz="{_v(g.xyz)}" rpy="{_v(g.rpy)}"/>',
            f"      <geometry>{_geometry(g)}</geometry>",
            f'      <material name="{g.material}"><color rgba="{_v(MATERIALS[g.material])}"/>'
            "</material>",
            "    </visual>",
        ]
    for g in collisions:
        out += [
            "    <collision>",
            f'      <origin xyz="{_v(g.xyz)}" rpy="{_v(g.rpy)}"/>',
            f"      <geometry>{_geometry(g)}</geometry>",
            "    </collision>",
        ]
    out.append("  </link>")
    return out


def _matrix_rpy(r: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw [rad] of the rotation matrix ``r`` (R = Rz(y)·Ry(p)·Rx(r))."""
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    return math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])


def _axis_angle_rpy(axis: tuple[float, float, float], angle: float) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw [rad] of the rotation by ``angle`` about unit ``axis``."""
    return _matrix_rpy(axis_angle(axis, angle))


@dataclass(frozen=True)
class _Body:
    """A link of the written URDF: a model link with the links fixed to it folded in (their
    frames given in its own), see :func:`_merged_bodies`."""

    name: str
    mass: float
    com: tuple[float, float, float]
    inertia: np.ndarray
    visuals: tuple[Geom, ...]
    collisions: tuple[Geom, ...]


def _moved(g: Geom, rot: np.ndarray, pos: np.ndarray) -> Geom:
    """``g`` given in a frame at ``pos`` [m] rotated by ``rot``, expressed in the outer frame."""
    xyz = rot @ np.asarray(g.xyz) + pos
    rpy = _matrix_rpy(rot @ rpy_matrix(g.rpy))
    return replace(g, xyz=tuple(float(v) for v in xyz), rpy=rpy)


def _merged_bodies(
    robot: RobotDescription, fixed: Mapping[str, float]
) -> tuple[list[_Body], dict[str, tuple[str, np.ndarray, np.ndarray]]]:
    """Fold every link hanging on a ``fixed`` joint into the nearest moving ancestor.

    Returns the written links and, per model link, (the link it lives in, rotation, position
    [m] of its frame in that link's). The folded link's mass adds up, M = Σ mᵢ; its COM is
    c = Σ mᵢ (Rᵢ cᵢ + pᵢ) / M; its inertia about c is Σ Rᵢ Iᵢ Rᵢᵀ + mᵢ (|dᵢ|² E − dᵢ dᵢᵀ),
    dᵢ = Rᵢ cᵢ + pᵢ − c (parallel-axis theorem); shapes move with their frames. PyBullet
    simulates a fixed link exactly as rigid, so the folded model has the same dynamics with
    fewer links for Featherstone's recursion, the contact pairs and the sensors to visit.
    """
    where: dict[str, tuple[str, np.ndarray, np.ndarray]] = {
        robot.base: (robot.base, np.eye(3), np.zeros(3))
    }
    for j in robot.joints:
        if j.name in fixed:
            root, rot, pos = where[j.parent]
            where[j.child] = (
                root, rot @ axis_angle(j.axis, fixed[j.name]), rot @ np.asarray(j.xyz) + pos
            )  # fmt: skip
        else:
            where[j.child] = (j.child, np.eye(3), np.zeros(3))
    bodies = []
    for lk in robot.links:
        if where[lk.name][0] != lk.name:
            continue
        parts = [(m, *where[m.name][1:]) for m in robot.links if where[m.name][0] == lk.name]
        mass = sum(m.mass for m, _, _ in parts)
        coms = [rot @ np.asarray(m.com) + pos for m, rot, pos in parts]
        com = sum(m.mass * c for (m, _, _), c in zip(parts, coms, strict=True)) / mass
        inertia = np.zeros((3, 3))
        for (m, rot, _), c in zip(parts, coms, strict=True):
            d = c - com
            inertia += rot @ m.inertia @ rot.T + m.mass * (d @ d * np.eye(3) - np.outer(d, d))
        bodies.append(
            _Body(
                lk.name,
                mass=mass,
                com=tuple(float(v) for v in com),
                inertia=inertia,
                visuals=tuple(_moved(g, r, p) for m, r, p in parts for g in m.visuals),
                collisions=tuple(_moved(g, r, p) for m, r, p in parts for g in m.collisions),
            )  # fmt: skip
        )
    return bodies, where


def urdf_text(
    robot: RobotDescription = NAO,
    fixed: Mapping[str, float] | None = None,
    *,
    merge_fixed: bool = False,
) -> str:
    """The URDF document of ``robot`` as a string (deterministic, newline-terminated).

    ``fixed`` maps joint names to angles [rad] at which those joints are written as URDF
    ``fixed`` joints (the rotation baked into the joint origin): the same kinematics at that
    angle with fewer degrees of freedom (the physics world's rigid upper body). With
    ``merge_fixed`` those joints and their child links are not written at all: each such link
    is folded into the moving link it hangs from (:func:`_merged_bodies`), the same rigid body
    with one link instead of several. Unknown names raise :class:`RobotError`.
    """
    fixed = dict(fixed or {})
    unknown = set(fixed) - {j.name for j in robot.joints}
    if unknown:
        raise RobotError(f"fixed names unknown joints: {sorted(unknown)}")
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by `python -m sim.robot.urdf_gen` from sim/robot/model.py. "
        "Do not edit. -->",
        f"<robot name={quoteattr(robot.name)}>",
    ]
    for name, rgba in MATERIALS.items():
        lines.append(f'  <material name="{name}"><color rgba="{_v(rgba)}"/></material>')
    if merge_fixed:
        bodies, where = _merged_bodies(robot, fixed)
        for b in bodies:
            lines += _link_xml(
                b.name, mass=b.mass, com=b.com, inertia=b.inertia,
                visuals=b.visuals, collisions=b.collisions,
            )  # fmt: skip
    else:
        where = {}
        for lk in robot.links:
            lines += _link(lk)
    for j in robot.joints:
        if j.name in fixed:
            if merge_fixed:
                continue
            rpy = _v(_axis_angle_rpy(j.axis, fixed[j.name]))
            lines += [
                f'  <joint name={quoteattr(j.name)} type="fixed">',
                f"    <parent link={quoteattr(j.parent)}/>",
                f"    <child link={quoteattr(j.child)}/>",
                f'    <origin xyz="{_v(j.xyz)}" rpy="{rpy}"/>',
                "  </joint>",
            ]
            continue
        parent, rot, pos = where.get(j.parent, (j.parent, np.eye(3), np.zeros(3)))
        xyz = tuple(float(v) for v in rot @ np.asarray(j.xyz) + pos)
        lines += [
            f'  <joint name={quoteattr(j.name)} type="revolute">',
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(j.child)}/>",
            f'    <origin xyz="{_v(xyz)}" rpy="{_v(_matrix_rpy(rot))}"/>',
            f'    <axis xyz="{_v(j.axis)}"/>',
            f'    <limit lower="{_f(j.lower)}" upper="{_f(j.upper)}" effort="{_f(j.effort)}" '
            f'velocity="{_f(j.velocity)}"/>',
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def write_urdf(path: pathlib.Path = URDF_PATH) -> pathlib.Path:
    """Write :func:`urdf_text` to ``path`` (parent folders created); returns the path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(urdf_text(), encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> None:
    """CLI: ``python -m sim.robot.urdf_gen [--out PATH]``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=pathlib.Path, default=URDF_PATH)
    args = ap.parse_args(argv)
    print(write_urdf(args.out))


if __name__ == "__main__":
    main()

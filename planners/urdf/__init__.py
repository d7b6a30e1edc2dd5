"""A robot from its URDF: the six coxa–femur–tibia chains under the body link, parsed by
yourdfpy (no XML walked here), mapped onto hexapose's model (docs/conventions.md).

What is derived, per leg, from the joints' frames at the URDF's zero: the hip mount (the point
of the coxa axis at the femur axis' height), the link lengths l1, l2, l3 (between the axes, and
to the foot, in the leg's plane), each joint's vendor zero and sign (:mod:`planners.vendor`),
its limits in hexapose's convention, and per joint type the velocity and effort limits (the
smallest over the legs). Fixed joints are folded in. The body frame: up along the coxa axes,
forward from the rear hips to the front ones (REP 103's x forward, z up on a ROS robot), right
= forward × up; a frame within ``tol_rad`` of the URDF's own axes is snapped onto them.
Masses: every link's, lumped into the body at the URDF's zero (as the statics assume).

What a URDF does not hold is assumed and said in ``warnings``: the foot (a fixed child link of
the tibia, else ``foot``: a point in the tibia link's frame), the acceleration limit, the
standing pose (femur level, tibia vertical, coxa at its vendor zero). A chain that is not a 3R
leg of this kind (the coxa axis not vertical, femur and tibia axes not horizontal and parallel,
links of other lengths than the other legs') is refused naming the joint, within ``tol_rad``
(angles) and ``tol_m`` (lengths).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FieldError
from ..robot import JOINT_NAMES, LEG_NAMES, Robot
from .geometry import body_rotation, joint_limits, leg_geometry
from .tree import LEG_PATTERN, Chain, load, revolute_ancestor
from .tree import chains as find_chains

__all__ = ["LEG_PATTERN", "UrdfImport", "import_urdf", "load"]


@dataclass(frozen=True)
class UrdfImport:
    """The imported robot, what was found (per leg: its URDF joints and tibia link, the foot in
    that link's frame), the rotation ``R (3, 3)`` from the URDF body frame to hexapose's, and
    what was assumed."""

    robot: Robot
    body_link: str
    legs: dict[str, dict[str, Any]]
    body_rotation: np.ndarray
    warnings: list[str] = field(default_factory=list)


ACCEL_RAMP_S = 0.1  # no acceleration limit in a URDF: the velocity limit reached in 0.1 s


def import_urdf(
    source: str | Path,
    *,
    name: str | None = None,
    body_link: str | None = None,
    leg_names: Mapping[str, str] | None = None,
    foot: Any = None,
    acceleration_max: Any = None,
    standing: dict[str, Any] | None = None,
    tol_rad: float = 1e-3,
    tol_m: float = 1e-4,
) -> UrdfImport:
    """Import a hexapod from a URDF path or text (the module docstring says what is derived and
    what is assumed). ``leg_names``: the leg of each coxa joint (or its child link) by name,
    where the names do not say it (``rf``, ``lm``, … as a token); ``foot``: the foot point (m)
    in each tibia link's frame where the URDF has
    no foot link; ``acceleration_max``: rad/s² per joint type (coxa, femur, tibia) or one
    value; ``standing``: the robot description's ``standing`` instead of the assumed one."""
    urdf = load(source)
    urdf.update_cfg(np.zeros(len(urdf.actuated_joint_names)))
    body, chains, warnings = find_chains(urdf, body_link, leg_names, foot)
    T = {ln: urdf.get_transform(ln, body) for ln in urdf.link_map}
    R = body_rotation(T, chains, tol_rad)
    geo = {ch.leg: leg_geometry(ch, T, R, tol_rad, tol_m) for ch in chains}
    lengths = np.mean([g["lengths"] for g in geo.values()], axis=0)
    for leg, g in geo.items():
        off = np.abs(np.array(g["lengths"]) - lengths)
        if off.max() > tol_m:
            k = int(np.argmax(off))
            raise FieldError(
                ("urdf",),
                f"leg {leg}'s {JOINT_NAMES[k]} link is {g['lengths'][k]:.6f} m; the legs' mean "
                f"is {lengths[k]:.6f} m (hexapose's model has one length per link)",
            )
    legs, joint_names, joint_zero = [], {}, {}
    for ch in chains:
        g = geo[ch.leg]
        spec: dict[str, Any] = {"name": ch.leg, "hip_body": tuple(g["hip"])}
        spec["coxa_mount_yaw"] = g["zero"][0]
        for k, j in enumerate(ch.joints):
            full = f"{ch.leg}.{JOINT_NAMES[k]}"
            joint_names[full] = j.name
            joint_zero[full] = {"zero": g["zero"][k], "sign": int(g["sign"][k])}
            spec[JOINT_NAMES[k]] = joint_limits(j, g["zero"][k], g["sign"][k], warnings)
        legs.append(spec)
    mass, com, inertia = _mass(urdf, T, R)
    warnings.append("mass and inertia: every link's, lumped into the body at the URDF's zero")
    split = _link_masses(urdf, chains, warnings)
    data = {
        "name": _name(name or urdf.robot.name),
        "description": f"imported from the URDF of {urdf.robot.name!r}",
        "links": dict(zip(JOINT_NAMES, (float(v) for v in lengths), strict=True)),
        "legs": legs,
        "actuators": _actuators(chains, acceleration_max, warnings),
        "mass": mass,
        "com_body": tuple(com),
        "inertia_body": tuple(tuple(r) for r in inertia),
        "standing": standing or _standing(geo, lengths, warnings),
        "link_masses": split,
        "joint_names": joint_names,
        "joint_zero": joint_zero,
        "sources": {"urdf": f"{urdf.robot.name} (body link {body})"},
    }
    try:
        robot = Robot.model_validate(data)
    except ValueError as e:
        raise FieldError(("urdf",), f"the imported description is not valid: {e}") from e
    found = {
        ch.leg: {
            "joints": [j.name for j in ch.joints],
            "foot_link": ch.foot_link,
            "foot": ch.foot.tolist(),
        }
        for ch in chains
    }
    return UrdfImport(robot, body, found, R, warnings)


def _link_masses(urdf: Any, chains: list[Any], warnings: list[str]) -> dict[str, float] | None:
    """Per joint type the legs' mean mass of the links that joint moves first (each link's
    nearest revolute ancestor); None when no leg link has a mass."""
    by_child = {j.child: j for j in urdf.robot.joints}
    segment = {j.name: k for ch in chains for k, j in enumerate(ch.joints)}
    total = np.zeros(3)
    for name, link in urdf.link_map.items():
        inl = link.inertial
        j = revolute_ancestor(by_child, name)
        if inl is not None and inl.mass and inl.mass > 0 and j is not None and j.name in segment:
            total[segment[j.name]] += float(inl.mass)
    if not total.any():
        return None
    warnings.append(
        "link_masses: per joint type the legs' mean of the links each joint moves (for the "
        "physics replay; the statics lump them)"
    )
    return dict(zip(JOINT_NAMES, (float(v) for v in total / len(chains)), strict=True))


def _name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.\-]", "_", text)[:64] or "imported"


def _mass(
    urdf: Any, T: dict[str, np.ndarray], R: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray]:
    """Total mass, CoM (3,) and inertia about it (3, 3) in hexapose's body frame."""
    parts = []
    for ln, link in urdf.link_map.items():
        inl = link.inertial
        if inl is None or inl.mass is None or inl.mass <= 0:
            continue
        F = T[ln] @ (inl.origin if inl.origin is not None else np.eye(4))
        Rw = R @ F[:3, :3]
        parts.append((float(inl.mass), R @ F[:3, 3], Rw @ np.asarray(inl.inertia) @ Rw.T))
    if not parts:
        raise FieldError(("urdf",), "no link has a mass: give the robot's mass properties")
    mass = float(sum(p[0] for p in parts))
    com = np.sum([p[0] * p[1] for p in parts], axis=0) / mass
    inertia = np.sum(
        [
            inert + m * ((c - com) @ (c - com) * np.eye(3) - np.outer(c - com, c - com))
            for m, c, inert in parts
        ],
        axis=0,
    )
    return mass, com, (inertia + inertia.T) / 2


def _actuators(chains: list[Chain], acceleration: Any, warnings: list[str]) -> dict[str, Any]:
    """Per joint type the smallest velocity and effort limit over the legs."""
    out = {}
    acc = None if acceleration is None else np.broadcast_to(np.asarray(acceleration, float), (3,))
    for k, joint in enumerate(JOINT_NAMES):
        lims = [ch.joints[k].limit for ch in chains]
        for what in ("velocity", "effort"):
            bad = [
                ch.joints[k].name
                for ch, lim in zip(chains, lims, strict=True)
                if lim is None or not (getattr(lim, what) or 0) > 0
            ]
            if bad:
                raise FieldError(("urdf",), f"joint {bad[0]!r} has no {what} limit")
        v = min(float(lim.velocity) for lim in lims)
        tau = min(float(lim.effort) for lim in lims)
        a = v / ACCEL_RAMP_S if acc is None else float(acc[k])
        out[joint] = {"velocity_max": v, "acceleration_max": a, "torque_max": tau, "tau_stall": tau}
    if acc is None:
        warnings.append(
            f"acceleration limits: not in a URDF; assumed velocity limit / {ACCEL_RAMP_S} s"
        )
    warnings.append("torque: the URDF's effort limit, with no torque-speed line")
    return out


def _standing(geo: dict[str, dict], lengths: np.ndarray, warnings: list[str]) -> dict[str, Any]:
    """Femur level, tibia vertical, each coxa at its vendor zero."""
    l1, l2, l3 = lengths
    hips = {leg: g["hip"] for leg, g in geo.items()}
    feet = [tuple((hips[n][:2] + (l1 + l2) * geo[n]["u"][:2]).tolist()) for n in LEG_NAMES]
    warnings.append("standing: assumed femur level, tibia vertical, coxa at its vendor zero")
    return {"body_height": float(l3 - np.mean([h[2] for h in hips.values()])), "feet_body_xy": feet}

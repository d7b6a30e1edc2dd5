"""Each leg's mount, link lengths, vendor zeros and signs, and ranges from its frames."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import FieldError
from .tree import Chain


def body_rotation(T: dict[str, np.ndarray], chains: list[Chain], tol: float) -> np.ndarray:
    """Rows: hexapose's X (right), Y (forward), Z (up) in the URDF body frame; snapped onto the
    URDF's own axes where within ``tol`` rad."""
    axes = [T[ch.joints[0].child][:3, :3] @ ch.joints[0].axis for ch in chains]
    up = np.sum([a * np.sign(a @ axes[0]) for a in axes], axis=0)
    up = up / np.linalg.norm(up) * (1.0 if up[2] >= 0 else -1.0)  # REP 103: z up
    hips = {ch.leg: T[ch.joints[0].child][:3, 3] for ch in chains}
    fwd = sum(hips[n] for n in ("RF", "LF")) - sum(hips[n] for n in ("RR", "LR"))
    fwd = fwd - (fwd @ up) * up
    fwd /= np.linalg.norm(fwd)
    R = np.array([np.cross(fwd, up), fwd, up])
    snapped = np.round(R)
    if np.all(np.abs(R - snapped) < tol) and np.isclose(abs(np.linalg.det(snapped)), 1.0):
        return snapped
    return R


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def leg_geometry(
    ch: Chain, T: dict[str, np.ndarray], R: np.ndarray, tol: float, tol_m: float
) -> dict:
    """One leg's mount, lengths, vendor zeros and signs from its frames at the URDF's zero."""
    eta = 1.0 if ch.leg[0] == "R" else -1.0
    o = [R @ T[j.child][:3, 3] for j in ch.joints]
    a = [R @ T[j.child][:3, :3] @ np.asarray(j.axis, float) for j in ch.joints]
    Tf = T[ch.foot_link]
    foot = R @ (Tf[:3, :3] @ ch.foot + Tf[:3, 3])
    z = np.array([0.0, 0.0, 1.0])
    coxa, femur, tibia = (j.name for j in ch.joints)
    if abs(abs(a[0] @ z) - 1.0) > tol**2 / 2:
        tilt = math.degrees(math.acos(min(1.0, abs(a[0] @ z))))
        raise FieldError(("urdf",), f"coxa axis of {coxa!r} is {tilt:.3f}° off vertical")
    hip = o[0] + z * ((o[1] - o[0]) @ z)
    d = (o[1] - hip)[:2]
    l1 = float(np.hypot(*d))
    u = np.array([d[0], d[1], 0.0]) / l1
    w = np.cross(u, z)  # hexapose's positive femur and tibia axis
    signs = [1.0 if a[0] @ (eta * z) > 0 else -1.0]
    for j, name in ((1, femur), (2, tibia)):
        if np.linalg.norm(np.cross(a[j], w)) > tol:
            raise FieldError(("urdf",), f"axis of {name!r} is not horizontal across the leg")
        signs.append(1.0 if a[j] @ w > 0 else -1.0)
    plane = []
    for name, p in ((tibia, o[2]), ("foot", foot)):
        rel = p - hip
        if abs(rel @ w) > tol_m:
            raise FieldError(("urdf",), f"{name!r} is {rel @ w:.3g} m out of the leg's plane")
        plane.append(np.array([rel @ u - l1, rel @ z]))
    v12, v23 = plane[0], plane[1] - plane[0]
    th2 = math.atan2(v12[1], v12[0])
    zeros = [math.atan2(u[1], eta * u[0]), th2, _wrap(math.atan2(v23[1], v23[0]) - th2)]
    return {
        "hip": hip,
        "lengths": (l1, float(np.linalg.norm(v12)), float(np.linalg.norm(v23))),
        "zero": zeros,
        "sign": signs,
        "u": u,
    }


def joint_limits(j: Any, zero: float, sign: float, warnings: list[str]) -> dict[str, float]:
    """A joint's range in hexapose's convention, within [−π, π]."""
    lim = j.limit
    if j.type == "continuous" or lim is None or lim.lower is None or lim.upper is None:
        lo, hi = -math.pi, math.pi
    else:
        ends = sorted((zero + sign * lim.lower, zero + sign * lim.upper))
        lo, hi = max(ends[0], -math.pi), min(ends[1], math.pi)
        if (lo, hi) != tuple(ends):
            warnings.append(f"{j.name}: range clipped to [−π, π] in hexapose's convention")
    return {"min": lo, "max": hi}

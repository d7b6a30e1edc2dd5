"""Built-in robot presets from public sources (each number's source is in ``sources``).

Joint-limit mapping into the hexapose convention (docs/conventions.md; θ1 from the lateral
axis, positive forward on both sides; θ2 = 0 femur horizontal; θ3 = 0 tibia in line with the
femur, negative knee down). Where a source's zero or sign convention is not certain, the preset
takes the *intersection* of every plausible reading, so that it is safe whichever reading holds.
Each preset's ``sources`` field records this per number.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cache

from ..errors import UnknownNameError
from ..robot import Robot

deg = math.radians
# Mount yaw of the coxa's zero, hexapose convention (+ forward): front, middle, rear legs.
_MOUNT_YAW = {"F": deg(45.0), "M": 0.0, "R": deg(-45.0)}
_LEG_ORDER = ("RF", "RM", "RR", "LR", "LM", "LF")


def _box_inertia(mass: float, dx: float, dy: float, dz: float) -> list[list[float]]:
    return [
        [mass / 12 * (dy**2 + dz**2), 0.0, 0.0],
        [0.0, mass / 12 * (dx**2 + dz**2), 0.0],
        [0.0, 0.0, mass / 12 * (dx**2 + dy**2)],
    ]


def _legs(
    hips: dict[str, tuple[float, float]],
    coxa_half_range: float,
    femur: tuple[float, float],
    tibia: tuple[float, float],
) -> list[dict[str, object]]:
    """Leg specs from lateral/forward hip offsets per position letter (F, M, R)."""
    legs = []
    for name in _LEG_ORDER:
        side = 1.0 if name[0] == "R" else -1.0
        lateral, forward = hips[name[1]]
        yaw = _MOUNT_YAW[name[1]]
        legs.append(
            {
                "name": name,
                "hip_body": (side * lateral, forward, 0.0),
                "coxa": {"min": yaw - coxa_half_range, "max": yaw + coxa_half_range},
                "femur": {"min": femur[0], "max": femur[1]},
                "tibia": {"min": tibia[0], "max": tibia[1]},
                "coxa_mount_yaw": yaw,
            }
        )
    return legs


def _outline(hips: dict[str, tuple[float, float]]) -> list[tuple[float, float]]:
    """The body outline through the six hip mounts (body XY, m)."""
    return [
        ((1.0 if name[0] == "R" else -1.0) * hips[name[1]][0], hips[name[1]][1])
        for name in _LEG_ORDER
    ]


def _vendor_names(pattern: str) -> dict[str, str]:
    return {
        f"{leg}.{joint}": pattern.format(leg=leg, leg_lower=leg.lower(), joint=joint)
        for leg in _LEG_ORDER
        for joint in ("coxa", "femur", "tibia")
    }


def _standing_feet(hips: dict[str, tuple[float, float]], reach: float) -> list[tuple[float, float]]:
    """Feet at horizontal distance ``reach`` from each hip along the coxa's mount direction."""
    feet = []
    for name in _LEG_ORDER:
        side = 1.0 if name[0] == "R" else -1.0
        lateral, forward = hips[name[1]]
        yaw = _MOUNT_YAW[name[1]]
        feet.append((side * (lateral + reach * math.cos(yaw)), forward + reach * math.sin(yaw)))
    return feet


def phantomx() -> Robot:
    """Trossen PhantomX AX Mark III with DYNAMIXEL AX-18A servos."""
    hips = {"F": (0.060, 0.120), "M": (0.100, 0.0), "R": (0.060, -0.120)}
    no_load = 97.0 * 2 * math.pi / 60  # 97 rpm ≈ 10.16 rad/s
    servo = {
        "velocity_max": no_load,
        "acceleration_max": 20.0,
        "jerk_max": None,
        "torque_max": 1.8,
        "tau_stall": 1.8,
        "omega_no_load": no_load,
    }
    mass = 2.0
    return Robot.model_validate(
        {
            "name": "phantomx",
            "description": "Trossen PhantomX AX Mark III hexapod, DYNAMIXEL AX-18A servos",
            "links": {"coxa": 0.052, "femur": 0.065, "tibia": 0.133},
            "legs": _legs(hips, deg(75.0), (deg(-90.0), deg(90.0)), (deg(-145.0), deg(-23.0))),
            "actuators": {"coxa": servo, "femur": servo, "tibia": servo},
            "mass": mass,
            "com_body": (0.0, 0.0, 0.0),
            "inertia_body": _box_inertia(mass, 0.30, 0.34, 0.08),
            "standing": {"body_height": 0.09, "feet_body_xy": _standing_feet(hips, 0.12)},
            "body_outline": _outline(hips),
            "link_radius": 0.016,
            "joint_names": _vendor_names("{leg}_{joint}"),
            "sources": {
                "body_outline": "estimate: the convex hull of the hip mounts (the coxa servos sit "
                "at the plate's edge, KevinOchs/hexapod_ros geometry)",
                "link_radius": "estimate: half the 32 mm width of an AX-18A case (ROBOTIS "
                "e-manual dimensions), the widest part of a leg",
                "joint_names": "hexapod_ros style names, e.g. RF_coxa",
                "links": "KevinOchs/hexapod_ros phantomX.yaml: coxa 52, femur 65, tibia 133 mm "
                "(KurtE Hex_Cfg.h gives femur 66, marked guessed)",
                "hip_body": "KevinOchs/hexapod_ros: front/rear 120 mm fwd/back, 60 mm lateral; "
                "middle 100 mm lateral",
                "coxa": "KurtE Hex_Cfg.h ±75° about the mount yaw (±45° front/rear, 0° middle); "
                "narrower than hase111111's ±81°",
                "femur": "KurtE ±100°, hase111111 −105..+99°, both with a horizontal zero; "
                "intersection −100..+99° narrowed to ±90° because the zero is not verified",
                "tibia": "hase111111 −145..+25.5° read with an in-line zero, intersected with "
                "KurtE −102..+67° read with its zero at a right-angle knee (−90° here): −145..−23°",
                "actuators": "ROBOTIS AX-18A: stall 1.8 N·m at 12 V, no-load 97 rpm; "
                "velocity_max = no-load speed; acceleration_max 20 rad/s² is an estimate "
                "(no public figure); no jerk limit published. ROBOTIS advises loads ≤ 1/5 "
                "of stall for stable motion",
                "mass": "estimate: no public source for the Mark III's mass (Mark IV: 3.2 kg)",
                "inertia_body": "estimate: uniform box 0.30 × 0.34 × 0.08 m of the whole mass",
                "standing": "body height 0.09 m (hexapod_ros standing height); feet 0.12 m "
                "from the hip along the mount direction",
            },
        }
    )


def pxmark4() -> Robot:
    """Interbotix PhantomX Mark IV (DYNAMIXEL X-series), from ``pxmark4.urdf.xacro``."""
    # The URDF has x forward, y left; here X is right, Y forward: (lateral, forward) offsets.
    hips = {"F": (0.065, 0.125), "M": (0.100, 0.0), "R": (0.065, -0.125)}
    servo = {
        "velocity_max": math.pi,
        "acceleration_max": 20.0,
        "jerk_max": None,
        "torque_max": 3.0,
        "tau_stall": 3.0,
        "omega_no_load": None,
    }
    mass = 1.522 + 6 * (0.0247 + 0.0858 + 0.1718)
    return Robot.model_validate(
        {
            "name": "pxmark4",
            "description": "Interbotix PhantomX Mark IV hexapod, DYNAMIXEL X-series servos",
            "links": {"coxa": 0.0529, "femur": 0.0618, "tibia": 0.1309},
            "legs": _legs(hips, deg(55.0), (deg(-76.0), deg(76.0)), (deg(-135.0), deg(-45.0))),
            "actuators": {"coxa": servo, "femur": servo, "tibia": servo},
            "mass": mass,
            "com_body": (0.0, 0.0, 0.0),
            "inertia_body": _box_inertia(mass, 0.32, 0.36, 0.08),
            "standing": {"body_height": 0.09, "feet_body_xy": _standing_feet(hips, 0.12)},
            "body_outline": _outline(hips),
            "link_radius": 0.018,
            "joint_names": _vendor_names("{joint}_{leg_lower}"),
            "sources": {
                "body_outline": "estimate: the convex hull of the hip mounts of "
                "pxmark4.urdf.xacro (the coxa servos sit at the plate's edge)",
                "link_radius": "estimate: half the 36 mm width of a DYNAMIXEL XL430 case "
                "(ROBOTIS e-manual), the widest part of a leg",
                "joint_names": "pxmark4.urdf.xacro style names, e.g. coxa_rf",
                "links": "pxmark4.urdf.xacro: coxa 52.9 mm, femur 61.8 mm (its 14° offset angle "
                "is absorbed into the femur limits below), tibia to foot 130.9 mm",
                "hip_body": "pxmark4.urdf.xacro: front/rear (±0.125, ±0.065) m, middle (0, ±0.100)"
                " m in its x-forward, y-left frame",
                "coxa": "pxmark4.urdf.xacro ±55° about the mount yaw (±45°, 90°, ±135° there; "
                "+45°, 0°, −45° here)",
                "femur": "file −98..+90° with a 14° offset of unverified sign: the intersection of "
                "both sign readings with the offset, ±76°",
                "tibia": "file −45..+125° with a zero taken at a right-angle knee (−90° here), "
                "intersected over both sign readings: −135..−45°",
                "actuators": "pxmark4.urdf.xacro: velocity π rad/s, effort 3 N·m (flat torque "
                "limit; no torque-speed curve given); acceleration_max 20 rad/s² is an estimate",
                "mass": "pxmark4.urdf.xacro: base 1.522 kg + 6 × (0.0247 + 0.0858 + 0.1718) kg",
                "inertia_body": "estimate: uniform box 0.32 × 0.36 × 0.08 m of the whole mass",
                "standing": "estimate: body height 0.09 m, feet 0.12 m from the hip along the "
                "mount direction",
            },
        }
    )


PRESETS: dict[str, Callable[[], Robot]] = {"phantomx": phantomx, "pxmark4": pxmark4}
DEFAULT_ROBOT = "phantomx"


@cache
def get_preset(name: str) -> Robot:
    """A preset by name (cached; robots are immutable)."""
    try:
        factory = PRESETS[name]
    except KeyError:
        raise UnknownNameError(
            ("robot",), f"unknown robot preset {name!r}; presets are {sorted(PRESETS)}"
        ) from None
    return factory()

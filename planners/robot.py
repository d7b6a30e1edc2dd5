"""Robot description: legs, link lengths, joint limits, actuators, mass properties, standing pose.

Frames and names follow docs/conventions.md: body frame C with X right, Y forward, Z up; leg order
``RF, RM, RR, LR, LM, LF``; joints ``coxa, femur, tibia``; joint angles as in docs/mathematics.md
(θ1 measured from the hip's lateral axis, positive forward on both sides; θ2 = 0 femur
horizontal, positive up; θ3 = 0 tibia in line with the femur, negative knee down).

A :class:`Robot` is a validated, immutable pydantic model. Arrays for the numeric core are derived
once and cached (``hip_body``, ``q_min`` …); they are read-only views, never state to keep in sync.
"""

from __future__ import annotations

import json
import math
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

from .geometry import convex_hull_ccw, edge_lines, signed_margin
from .servo import Servo
from .vendor import JointZero

LEG_NAMES: tuple[str, ...] = ("RF", "RM", "RR", "LR", "LM", "LF")
JOINT_NAMES: tuple[str, ...] = ("coxa", "femur", "tibia")
TRIPODS: tuple[tuple[str, ...], tuple[str, ...]] = (("RF", "RR", "LM"), ("LF", "LR", "RM"))
JOINT_FULL_NAMES: tuple[str, ...] = tuple(f"{leg}.{j}" for leg in LEG_NAMES for j in JOINT_NAMES)
GRAVITY = 9.80665  # m/s²

if TYPE_CHECKING:
    from .clearance import BodyClearance


def _finite(v: float) -> float:
    if not math.isfinite(v):
        raise ValueError(f"must be a finite number, got {v!r}")
    return v


Finite = Annotated[float, AfterValidator(_finite)]
Positive = Annotated[float, Field(gt=0), AfterValidator(_finite)]
NonNegative = Annotated[float, Field(ge=0), AfterValidator(_finite)]
Vec3 = tuple[Finite, Finite, Finite]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class JointRange(_Frozen):
    """Position range of one joint, radians."""

    min: Finite
    max: Finite

    @model_validator(mode="after")
    def _ordered(self) -> JointRange:
        if not self.min < self.max:
            raise ValueError(f"min ({self.min!r}) must be smaller than max ({self.max!r})")
        return self


class LegSpec(_Frozen):
    """One leg: its name, hip mount in the body frame (m) and its joint position ranges (rad)."""

    name: Literal["RF", "RM", "RR", "LR", "LM", "LF"]
    hip_body: Vec3 = Field(description="hip mount C_P_Gi in the body frame, metres")
    coxa: JointRange
    femur: JointRange
    tibia: JointRange
    coxa_mount_yaw: Finite = Field(
        0.0,
        description="θ1 at the servo's zero, rad (for mapping to servo angles; not used in maths)",
    )


class ActuatorSpec(_Frozen):
    """Rate and torque limits of one joint type (the same servo on every leg).

    ``jerk_max`` None means no jerk limit. ``omega_no_load`` None means a flat torque limit with no
    torque-speed curve; otherwise ``|τ| ≤ tau_stall (1 − |q̇| / omega_no_load)`` applies too.
    """

    velocity_max: Positive = Field(description="rad/s")
    acceleration_max: Positive = Field(description="rad/s²")
    jerk_max: Positive | None = Field(None, description="rad/s³, None = unlimited")
    torque_max: Positive = Field(description="N·m, continuous bound on |τ|")
    tau_stall: Positive = Field(description="stall torque of the torque-speed line, N·m")
    omega_no_load: Positive | None = Field(None, description="no-load speed, rad/s")


class Actuators(_Frozen):
    coxa: ActuatorSpec
    femur: ActuatorSpec
    tibia: ActuatorSpec


class Links(_Frozen):
    """Link lengths l1 (coxa), l2 (femur), l3 (tibia), metres."""

    coxa: Positive
    femur: Positive
    tibia: Positive


class LinkMasses(_Frozen):
    """Each leg's link masses, kg (the same on every leg)."""

    coxa: NonNegative
    femur: NonNegative
    tibia: NonNegative


class Standing(_Frozen):
    """Nominal standing configuration: body height over flat ground and the default feet.

    ``feet_body_xy`` are the feet's (x, y) in the body frame, in leg order; the feet stand on z = 0
    of the world with the body level at ``(0, 0, body_height)``.
    """

    body_height: Positive
    feet_body_xy: tuple[tuple[Finite, Finite], ...] = Field(min_length=6, max_length=6)


class Robot(_Frozen):
    """A validated hexapod description (SI units; see the module docstring for conventions)."""

    name: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")]
    description: str = ""
    links: Links
    legs: tuple[LegSpec, ...] = Field(min_length=6, max_length=6)
    actuators: Actuators
    mass: Positive = Field(description="total mass in kg (legs lumped into the body)")
    com_body: Vec3 = Field((0.0, 0.0, 0.0), description="CoM in the body frame, m")
    inertia_body: tuple[Vec3, Vec3, Vec3] = Field(description="body inertia about the CoM, kg·m²")
    standing: Standing
    link_masses: LinkMasses | None = Field(
        None,
        description="each leg's link masses, kg, part of mass: the statics lump them into the "
        "body; the physics replay puts each at its link's middle. None: lumped everywhere",
    )
    friction: Annotated[float, Field(gt=0.0, le=5.0), AfterValidator(_finite)] = Field(
        0.5,
        description="Coulomb friction coefficient μ of the feet on the ground (the friction cone "
        "of planned foot forces); 0.5 is a cautious value for rubber feet on a lab floor",
    )
    body_outline: tuple[tuple[Finite, Finite], ...] | None = Field(
        None,
        min_length=3,
        description="convex outline of the body in its XY plane (m, any order); legs must keep "
        "clear of it. None: the convex hull of the hip mounts",
    )
    link_radius: Annotated[float, Field(ge=0.0, le=0.1), AfterValidator(_finite)] = Field(
        0.0, description="radius of the leg links for the body clearance check, m"
    )
    joint_names: dict[str, str] | None = Field(
        None,
        description="vendor joint names by hexapose name (e.g. 'RF.coxa': 'coxa_joint_RF'), for "
        "ROS output; None: the hexapose names",
    )
    joint_zero: dict[str, JointZero] | None = Field(
        None,
        description="vendor zero and direction by hexapose joint name (planners.vendor), for "
        "output in the vendor's joint space; None: the hexapose convention",
    )
    servos: dict[str, Servo] | None = Field(
        None,
        description="servo models (planners.servo) by joint type ('femur') or joint ('RF.femur', "
        "which wins): servo output and its range check; None: radians only",
    )
    sources: dict[str, str] = Field(default_factory=dict, description="where each number is from")

    @model_validator(mode="after")
    def _check(self) -> Robot:
        names = [leg.name for leg in self.legs]
        missing = [n for n in LEG_NAMES if n not in names]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes or missing:
            raise ValueError(f"legs: duplicate legs {dupes}, missing legs {missing}")
        if names != list(LEG_NAMES):
            # Canonical order is part of every array's meaning; store it that way.
            object.__setattr__(
                self, "legs", tuple(sorted(self.legs, key=lambda g: LEG_NAMES.index(g.name)))
            )
        for leg in self.legs:
            eta = 1.0 if leg.name[0] == "R" else -1.0
            if eta * leg.hip_body[0] <= 0:
                raise ValueError(
                    f"legs.{leg.name}.hip_body: x = {leg.hip_body[0]!r} must be "
                    f"{'> 0 (right side)' if eta > 0 else '< 0 (left side)'}"
                )
        inertia = np.asarray(self.inertia_body, dtype=float)
        if (
            not np.allclose(inertia, inertia.T, atol=1e-12)
            or np.linalg.eigvalsh(inertia).min() <= 0
        ):
            raise ValueError(
                f"inertia_body must be symmetric positive definite, got {inertia.tolist()}"
            )
        for j in JOINT_NAMES:
            act: ActuatorSpec = getattr(self.actuators, j)
            if act.torque_max > act.tau_stall:
                raise ValueError(
                    f"actuators.{j}.torque_max ({act.torque_max}) exceeds "
                    f"tau_stall ({act.tau_stall})"
                )
        legs_kg = 6 * sum(self.link_masses.model_dump().values()) if self.link_masses else 0.0
        if legs_kg >= self.mass:
            raise ValueError(
                f"link_masses: 6 legs weigh {legs_kg:.4g} kg ≥ mass {self.mass:.4g} kg"
            )
        self._check_outline()
        self._check_standing()
        return self

    def _check_outline(self) -> None:
        hull = self.outline_hull
        if len(hull) < 3:
            raise ValueError("body_outline: the points are collinear; no outline")
        if self.body_outline is not None and len(hull) != len(set(self.body_outline)):
            raise ValueError(
                f"body_outline must be convex: {len(set(self.body_outline)) - len(hull)} of its "
                "points lie inside the hull of the others"
            )
        inside = signed_margin(self.hip_body[:, :2], hull)
        for name, d in zip(LEG_NAMES, inside, strict=True):
            if d > 1e-6:
                raise ValueError(
                    f"body_outline: hip of leg {name} lies {d * 1000:.1f} mm inside the outline; "
                    "the outline must pass through or inside the hip mounts"
                )
        for field, known in (
            ("joint_names", JOINT_FULL_NAMES),
            ("joint_zero", JOINT_FULL_NAMES),
            ("servos", (*JOINT_NAMES, *JOINT_FULL_NAMES)),
        ):
            unknown = sorted(set(getattr(self, field) or ()) - set(known))
            if unknown:
                raise ValueError(
                    f"{field}: unknown joints {unknown}; joints are named like 'RF.coxa'"
                    + (" or by type ('coxa')" if field == "servos" else "")
                )

    def _check_standing(self) -> None:
        from .kinematics import IK_REASON_TEXT, IKReason, ik

        feet_hip = self.default_feet_world - self.default_body_position - self.hip_body
        sol = ik(feet_hip, self.link_lengths, self.eta, clearance=self.clearance(range(6)))
        for i, name in enumerate(LEG_NAMES):
            if not sol.reachable[i]:
                why = IK_REASON_TEXT[IKReason(int(sol.reason[i]))]
                raise ValueError(f"standing: foot of leg {name} is unreachable ({why})")
            for j, joint in enumerate(JOINT_NAMES):
                qv, lo, hi = sol.q[i, j], self.q_min[i, j], self.q_max[i, j]
                if not lo <= qv <= hi:
                    raise ValueError(
                        f"standing: {name}.{joint} = {qv:.4f} rad is outside [{lo:.4f}, {hi:.4f}]"
                    )

    def __eq__(self, other: object) -> bool:
        # Compare the description, not the cached arrays kept beside it.
        if not isinstance(other, Robot):
            return NotImplemented
        return self.model_dump() == other.model_dump()

    __hash__ = BaseModel.__hash__

    def model_copy(self, *, update: Any = None, deep: bool = False) -> Robot:
        """A validated copy (pydantic's own copy would keep stale cached arrays and skip
        validation of ``update``)."""
        data = self.model_dump()
        data.update(update or {})
        return type(self).model_validate(data)

    # ---- derived arrays (read-only) -------------------------------------------------------------
    @cached_property
    def eta(self) -> np.ndarray:
        """(6,) +1 for right legs, −1 for left legs."""
        return _ro(np.array([1.0 if n[0] == "R" else -1.0 for n in LEG_NAMES]))

    @cached_property
    def link_lengths(self) -> np.ndarray:
        """(3,) l1, l2, l3 in metres."""
        return _ro(np.array([self.links.coxa, self.links.femur, self.links.tibia]))

    @cached_property
    def hip_body(self) -> np.ndarray:
        """(6, 3) hip mounts C_P_Gi in the body frame, metres."""
        return _ro(np.array([leg.hip_body for leg in self.legs], dtype=float))

    @cached_property
    def q_min(self) -> np.ndarray:
        """(6, 3) lower joint position limits, rad."""
        return _ro(np.array([[getattr(leg, j).min for j in JOINT_NAMES] for leg in self.legs]))

    @cached_property
    def q_max(self) -> np.ndarray:
        """(6, 3) upper joint position limits, rad."""
        return _ro(np.array([[getattr(leg, j).max for j in JOINT_NAMES] for leg in self.legs]))

    def _actuator_array(self, field: str, none: float = math.inf) -> np.ndarray:
        row = [getattr(getattr(self.actuators, j), field) for j in JOINT_NAMES]
        return _ro(np.array([none if v is None else v for v in row], dtype=float))

    @cached_property
    def velocity_max(self) -> np.ndarray:
        """(3,) per joint type, rad/s."""
        return self._actuator_array("velocity_max")

    @cached_property
    def acceleration_max(self) -> np.ndarray:
        """(3,) per joint type, rad/s²."""
        return self._actuator_array("acceleration_max")

    @cached_property
    def jerk_max(self) -> np.ndarray:
        """(3,) per joint type, rad/s³ (inf where unlimited)."""
        return self._actuator_array("jerk_max")

    @cached_property
    def torque_max(self) -> np.ndarray:
        """(3,) per joint type, N·m."""
        return self._actuator_array("torque_max")

    @cached_property
    def tau_stall(self) -> np.ndarray:
        """(3,) per joint type, N·m."""
        return self._actuator_array("tau_stall")

    @cached_property
    def omega_no_load(self) -> np.ndarray:
        """(3,) per joint type, rad/s (inf where there is no torque-speed curve)."""
        return self._actuator_array("omega_no_load")

    @cached_property
    def com(self) -> np.ndarray:
        """(3,) CoM in the body frame, m."""
        return _ro(np.array(self.com_body, dtype=float))

    @cached_property
    def default_feet_world(self) -> np.ndarray:
        """(6, 3) feet of the nominal standing configuration in the world frame (ground z = 0)."""
        xy = np.array(self.standing.feet_body_xy, dtype=float)
        return _ro(np.column_stack([xy, np.zeros(6)]))

    @cached_property
    def default_body_position(self) -> np.ndarray:
        """(3,) body origin of the nominal standing configuration in the world frame."""
        return _ro(np.array([0.0, 0.0, self.standing.body_height]))

    @cached_property
    def outline_hull(self) -> np.ndarray:
        """(k, 2) the body outline as a counter-clockwise convex polygon, m."""
        pts = self.hip_body[:, :2] if self.body_outline is None else np.array(self.body_outline)
        return _ro(convex_hull_ccw(pts))

    def clearance(self, leg_index: Any) -> BodyClearance:
        """The body clearance test for the legs ``leg_index`` (canonical indices), made once."""
        from .clearance import BodyClearance
        from .memo import derived

        idx = [int(i) for i in leg_index]

        def make() -> BodyClearance:
            return BodyClearance(
                self.hip_body[idx, :2], edge_lines(self.outline_hull), self.link_radius
            )

        return derived(self, tuple(idx), make)

    # ---- files ----------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json")

    def save(self, path: str | Path) -> None:
        """Write the description to ``path``; ``.yaml``/``.yml`` gives YAML, anything else JSON."""
        p = Path(path)
        data = self.to_dict()
        if p.suffix.lower() in (".yaml", ".yml"):
            p.write_text(yaml.safe_dump(data, sort_keys=False))
        else:
            p.write_text(json.dumps(data, indent=2))

    @classmethod
    def load(cls, path: str | Path) -> Robot:
        """Read and validate a description from a YAML or JSON file (by suffix)."""
        p = Path(path)
        text = p.read_text()
        data = yaml.safe_load(text) if p.suffix.lower() in (".yaml", ".yml") else json.loads(text)
        return cls.model_validate(data)


def _ro(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a

"""The hexapose HTTP API's models: the one source of truth, used by the service and by clients.

Pure pydantic (no numpy). SI units and radians throughout; NaN and ±Inf are rejected everywhere
(``allow_inf_nan=False``). Legs are ``RF, RM, RR, LR, LM, LF``; joints ``coxa, femur, tibia``.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

LegName = Literal["RF", "RM", "RR", "LR", "LM", "LF"]
LEG_NAMES: tuple[str, ...] = ("RF", "RM", "RR", "LR", "LM", "LF")
Coord = Annotated[float, Field(ge=-1000.0, le=1000.0)]  # m, rad, m/s, …: physical sizes only
Vec3 = Annotated[list[Coord], Field(min_length=3, max_length=3, description="x, y, z")]
JointValue = Annotated[float, Field(ge=-1e6, le=1e6)]
PositiveSeconds = Annotated[float, Field(ge=1e-3, le=3600)]  # a transition of ≥ 1 ms


class _Model(BaseModel):
    # strict: a JSON true/false or "1.5" is not silently taken for a number
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class JointValues(_Model):
    """One value per joint of a leg (rad, rad/s, …)."""

    coxa: JointValue
    femur: JointValue
    tibia: JointValue


class Pose(_Model):
    """Body pose: origin in the world frame (m; default: the robot's standing position) and
    Euler angles E = (ψ, θ, φ), R = Rz(ψ) Ry(θ) Rx(φ) (rad). θ tilts sideways (Y is forward)."""

    position: Vec3 | None = None
    euler: Vec3 = Field(description="(ψ, θ, φ) in rad; required: a goal of {} is refused")


class StartState(Pose):
    """Start pose and its rates, world frame (m/s, m/s², rad/s, rad/s²); zeros = at rest.
    Default: standing level at rest."""

    euler: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])

    velocity: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    acceleration: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    omega: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    omega_dot: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])


class StanceSpec(_Model):
    """Support legs (at least 3; default all six) and their world foot positions (m; default:
    the robot's nominal standing feet)."""

    support: list[LegName] | None = Field(
        None, min_length=3, max_length=6, json_schema_extra={"uniqueItems": True}
    )
    feet_world: dict[LegName, Vec3] | None = None

    @field_validator("support")
    @classmethod
    def _unique(cls, v: list[str] | None) -> list[str] | None:
        if v is not None and len(set(v)) != len(v):
            raise ValueError(f"support legs must be distinct, got {v}")
        return v


class LimitsOverride(_Model):
    """Per-request limits replacing the robot's (joint-type values apply to every leg)."""

    velocity: JointValues | None = None
    acceleration: JointValues | None = None
    jerk: JointValues | None = None
    torque: JointValues | None = None
    q_min: dict[LegName, JointValues] | None = None
    q_max: dict[LegName, JointValues] | None = None
    min_stability_margin: float | None = Field(None, ge=-1, le=1)
    manipulability_floor: float | None = Field(None, ge=0, le=1)
    foot_drift_tol: float | None = Field(None, gt=0, le=1)
    friction: float | None = Field(
        None, gt=0, le=5, description="friction coefficient μ of the feet (default: the robot's)"
    )


class PlanOptionsBase(_Model):
    """The options every back-end shares."""

    path: Literal["euler", "geodesic"] = "euler"
    duration: PositiveSeconds | None = Field(None, description="fixed T (s); null = minimal")
    min_duration: float = Field(0.0, ge=0, le=3600)
    dt: float = Field(0.01, ge=1e-4, le=1.0, description="output sample period (s)")
    n_points: int | None = Field(
        None,
        ge=2,
        le=1_000_000,
        description="output samples instead of dt: uniform on [0, T], both ends included, "
        "strictly increasing, the last exactly at T",
    )
    on_infeasible: Literal["report", "closest"] = Field(
        "report",
        description="a goal out of reach along the path: report it infeasible, or plan to the "
        "closest feasible pose of the requested motion (details.reduced_goal)",
    )
    budget_s: float | None = Field(None, gt=0, description="compute budget; default from server")

    @model_validator(mode="after")
    def _dt_or_n_points(self) -> PlanOptionsBase:
        # n_points replaces dt; a dt other than its default beside it is a contradiction
        default = type(self).model_fields["dt"].default
        if self.n_points is not None and self.dt != default:
            raise ValueError("give options.dt or options.n_points, not both")
        return self


class PlanOptions(PlanOptionsBase):
    """Shared options and each built-in back-end's own (named after the back-end in their
    descriptions). The server derives this schema from the back-ends' declarations (a test keeps
    the two equal); options of a back-end registered on the server only are accepted here too
    and validated by the server."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False, strict=True)

    objective: Literal["min_jerk", "min_energy", "min_time"] = Field(
        "min_jerk",
        description="optimal: what to minimise (min_jerk and min_energy at the given duration or "
        "the quintic's minimal T; min_time chooses T)",
    )
    nodes: int = Field(40, ge=4, le=200, description="optimal: intervals of constant jerk")
    follow_path: bool = Field(
        False,
        description="optimal: keep the body on the straight Euler-linear path (only the time law "
        "is optimised); false: the pose is free between start and goal",
    )
    solver: Literal["auto", "ipopt", "ipopt_exact", "sqpmethod", "fatrop"] = Field(
        "auto",
        description="optimal: auto (min_jerk and min_energy by the active-set SQP first, "
        "min_time on the free pose without a jerk limit by an SQP in the jerks and T, Ipopt "
        "where they do not converge), ipopt (Ipopt alone), ipopt_exact (exact Hessian), "
        "sqpmethod (CasADi's SQP with qrqp; min_jerk only) or fatrop (structure-exploiting; "
        "min_jerk only)",
    )
    t_search: Literal["closed_form", "iterative"] = Field(
        "closed_form",
        description="quintic: how the minimal T is found: closed_form (time scaling, exact) or "
        "iterative (the paper: T += iterative_step until the check passes)",
    )
    iterative_step: float = Field(
        0.01, ge=1e-4, le=10, description="quintic: step of the iterative T search (s)"
    )
    gridpoints: int | None = Field(
        None, ge=10, le=5000, description="toppra: path stages (default 200, uniform in σ)"
    )


RobotRef = Annotated[
    str | dict[str, Any],
    Field(
        description="a preset name (GET /v1/robots) or a full description (as returned by "
        "GET /v1/robots/{name})"
    ),
]


class PlanRequest(_Model):
    robot: RobotRef = "phantomx"
    stance: StanceSpec = Field(default_factory=StanceSpec)
    start: StartState = Field(default_factory=StartState)
    goal: Pose
    backend: str = Field("quintic", min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")
    options: PlanOptions = Field(default_factory=PlanOptions)
    limits: LimitsOverride | None = None
    output: Literal["columns", "ros", "both", "servo", "none"] = Field(
        "columns",
        description="columns (SI, hexapose's convention), ros (a JointTrajectory in the "
        "robot's vendor joint space), both, servo (integer servo commands; the robot needs "
        "servos), none (the report alone)",
    )
    geometry: bool = Field(
        False,
        description="also return the robot's shape per output sample (world frame, m): each "
        "support leg's hip, knee, ankle and foot, the body outline, the CoM and the support "
        "polygon, for drawing",
    )


def _per_joint_type(value: Any, what: str) -> Any:
    """Three bounded values, per joint type (coxa, femur, tibia)."""
    return Annotated[
        list[value],
        Field(min_length=3, max_length=3, description=f"{what}, coxa, femur, tibia"),
    ]


Stiffness = _per_joint_type(Annotated[float, Field(gt=0.0, le=500.0)], "N·m/rad")
Damping = _per_joint_type(Annotated[float, Field(ge=0.0, le=20.0)], "N·m·s/rad")
Armature = _per_joint_type(
    Annotated[float, Field(ge=1e-6, le=1.0)], "reflected rotor inertia, kg·m²"
)


class ServoGains(_Model):
    """The simulated servos, per joint type (coxa, femur, tibia). The bounds keep MuJoCo's
    step stable at the allowed physics steps; a replay that goes unstable anyway is reported
    as such, not as numbers."""

    kp: Stiffness = Field(default_factory=lambda: [20.0, 20.0, 20.0])  # type: ignore[valid-type]
    kd: Damping = Field(default_factory=lambda: [0.3, 0.3, 0.3])  # type: ignore[valid-type]
    armature: Armature = Field(default_factory=lambda: [2e-3, 2e-3, 2e-3])  # type: ignore[valid-type]
    feedforward: bool = Field(False, description="add the plan's predicted torques")
    torque_speed: bool = Field(False, description="clamp to the torque-speed line too")


class SimulationSpec(_Model):
    """How a plan is replayed on the physics model (MuJoCo)."""

    servos: ServoGains = Field(default_factory=ServoGains)
    settle_s: float = Field(0.5, ge=0.0, le=2.0, description="standing in the start pose first")
    hold_s: float = Field(0.5, ge=0.0, le=2.0, description="holding the end pose after")
    friction: float | None = Field(
        None, gt=0, le=5, description="μ of the feet (default the robot's)"
    )
    dt: float = Field(0.002, ge=0.0005, le=0.005, description="physics step, s")
    series: bool = Field(
        False,
        description="also return the simulated body angles and torques: every physics step, "
        "or every k-th so that at most 5,000 records",
    )


class SimulationSeries(_Model):
    times: list[float] = Field(description="plan time of each record (negative: settling)")
    euler: list[list[float]] = Field(description="simulated body Euler angles, rad")
    planned_euler: list[list[float]] = Field(description="the plan's, held outside [0, T]")
    torque: list[list[float]] = Field(description="simulated joint torques, N·m, leg order")
    predicted_torque: list[list[float]] = Field(
        description="the plan's predicted joint torques (the verifier's minimum-norm foot "
        "forces), N·m, leg order; zero for legs in the air"
    )


class SimulationReport(_Model):
    """What the simulated body did (planners.sim.replay; docs/planning.md, "Physics replay")."""

    euler_rms: float
    euler_max: float
    position_rms: float
    position_max: float
    peak_angular_acceleration: float
    residual_oscillation: float
    slip: dict[str, float]
    lift_off: dict[str, float]
    foot_sink: float = Field(description="deepest a support foot went into the floor, m")
    peak_torque: dict[str, float]
    torque_limit: dict[str, float]
    saturated: float
    friction_use: float
    predicted_over_simulated: dict[str, float | None] = Field(
        description="per support joint: predicted peak torque (minimum-norm foot forces, the "
        "verifier's rule) over the simulated one during the motion"
    )
    stiffness_over_simulated: dict[str, float | None] = Field(
        description="the same with foot forces weighted by the servos' stiffness"
    )
    realtime_factor: float
    steps: int
    series: SimulationSeries | None = None


class SimulateRequest(PlanRequest):
    output: Literal["columns", "ros", "both", "servo", "none"] = "none"
    simulation: SimulationSpec = Field(default_factory=SimulationSpec)


class SimulatorInfo(_Model):
    available: bool
    engine: str | None = None
    version: str | None = None


class CompareRequest(PlanRequest):
    backends: list[str] = Field(
        default_factory=lambda: ["quintic", "toppra", "ruckig", "linear", "step"],
        min_length=1,
        max_length=8,
    )
    simulate: bool = Field(False, description="replay each plan on the physics model")
    simulation: SimulationSpec = Field(default_factory=SimulationSpec)


Row = list[float | None]  # None: undefined at that sample (an unreachable foot)


class BodyTrajectory(_Model):
    """Body state per sample, world frame: p (m), E (rad), ω (rad/s) and, for retargeting,
    ṗ, p̈ and ω̇."""

    position: list[Row]
    euler: list[Row]
    omega: list[Row]
    velocity: list[Row] | None = None
    acceleration: list[Row] | None = None
    omega_dot: list[Row] | None = None


class TrajectoryColumns(_Model):
    """Compact columns: row k of ``positions`` holds every joint at ``times[k]``, in the order
    of ``joint_names`` (e.g. ``RF.coxa``)."""

    joint_names: list[str]
    times: list[float]
    positions: list[Row]
    velocities: list[Row]
    accelerations: list[Row]
    body: BodyTrajectory


class Duration(_Model):
    sec: int
    nanosec: int


class JointTrajectoryPoint(_Model):
    positions: Row
    velocities: Row
    accelerations: Row
    effort: Row = Field(description="joint torques, N·m (quasi-static, the verifier's model)")
    time_from_start: Duration


class Header(_Model):
    """``std_msgs/Header``: the stamp is zero (the trajectory starts when it is sent)."""

    frame_id: str
    stamp: Duration


class JointTrajectory(_Model):
    """Shaped like ROS ``trajectory_msgs/JointTrajectory``; joint names are the robot's own
    (its ``joint_names``) where it gives them."""

    header: Header
    joint_names: list[str]
    points: list[JointTrajectoryPoint]


class ServoTrajectory(_Model):
    """Integer servo commands per sample: positions (ticks or µs, by `units`), and speed
    commands where every servo takes one (DYNAMIXEL moving speed: unsigned, rounded up)."""

    joint_names: list[str]
    units: list[str]
    times: list[float]
    positions: list[list[int]]
    speeds: list[list[int]] | None = None


class Geometry(_Model):
    """The robot's shape per sample of ``times``, world frame, metres, and what the viewer
    plots beside it. ``points[k][i]`` are leg ``legs[i]``'s hip (coxa joint), knee (femur
    joint), ankle (tibia joint) and foot."""

    times: list[float]
    legs: list[LegName]
    points: list[list[list[list[float | None]]]]
    body_outline: list[list[list[float]]]
    com: list[list[float]]
    support_polygon: list[list[float]] = Field(description="on the ground, counter-clockwise")
    stability_margin: list[float]
    joint_torques: list[Row] = Field(
        description="quasi-static joint torques per sample (N·m, hexapose's convention), in the "
        "order of the trajectory's joint_names"
    )


class WorstCase(_Model):
    """Where a check is closest to (or furthest past) its limit; ``None`` (or absent) for a
    value that is not finite (NaN from an unreachable foot, or an infinite rate)."""

    time: float
    sample: int
    value: float | None = None
    limit: float | None = None
    margin: float | None = None
    ratio: float | None = None
    leg: str | None = None
    joint: str | None = None


class Check(_Model):
    name: str
    status: Literal["passed", "failed", "skipped"]
    worst: WorstCase | None = None
    n_failed: int
    n_samples: int
    first_failure_time: float | None = None
    detail: str = ""


class Report(_Model):
    feasible: bool
    summary: str
    checks: list[Check]
    min_normal_force: float | None = None
    torque_model: Literal["min_norm", "foot_forces"] = Field(
        "min_norm",
        description="which foot forces gave the joint torques: the minimum-norm distribution of "
        "the body's Newton–Euler wrench, or the plan's own foot forces (checked for balance and "
        "friction)",
    )


Status = Literal["ok", "infeasible", "limits_too_tight", "budget_exceeded", "solver_failed"]


class Provenance(_Model):
    """How an answer was made: the same request on the same versions gives the same answer,
    byte for byte, apart from ``timings_s`` and ``compute_time_s``."""

    versions: dict[str, str] = Field(description="hexapose and its numeric libraries")
    robot_sha256: str = Field(description="SHA-256 of the robot description (canonical JSON)")
    request_sha256: str = Field(description="SHA-256 of the validated request (canonical JSON)")
    options: dict[str, Any] = Field(
        description="the options the back-end ran with: shared and its own, defaults filled in"
    )
    verified_on: dict[str, Any] | None = Field(
        None, description="the verifier's grid: dense (samples, period) or the output's samples"
    )
    timings_s: dict[str, float] = Field(
        description="seconds by stage: problem, backend, verification, output; serialisation "
        "follows the body, so it is in the Server-Timing header with every stage"
    )


class PlanResponse(_Model):
    backend: str
    status: Status
    message: str
    details: dict[str, Any]
    compute_time_s: float
    report: Report | None = None
    trajectory: TrajectoryColumns | None = None
    ros: JointTrajectory | None = None
    servo: ServoTrajectory | None = None
    geometry: Geometry | None = None
    provenance: Provenance | None = None

    def state_at(self, t: float) -> StartState:
        """The body's state at time ``t`` as a new request's ``start`` (retargeting): exact at
        the sample times of ``trajectory`` (ask with ``output`` "columns" or "both"), linear
        between them (error O(dt²)); past the end, the last sample at rest."""
        tr = self.trajectory
        if tr is None or tr.body.velocity is None:
            raise ValueError(
                "state_at needs the trajectory columns: plan with output 'columns' or 'both'"
            )
        times = tr.times
        if not times or not t >= 0:
            raise ValueError(f"t must be a time >= 0 s within the plan, got {t!r}")
        body = tr.body
        if t >= times[-1]:
            return StartState(
                position=_lerp_rows(body.position, len(times) - 1, 0.0),
                euler=_lerp_rows(body.euler, len(times) - 1, 0.0),
            )
        k = max(i for i, ti in enumerate(times) if ti <= t + 1e-9)
        span = times[k + 1] - times[k] if k + 1 < len(times) else 1.0
        w = 0.0 if abs(t - times[k]) <= 1e-9 else (t - times[k]) / span
        if body.velocity is None or body.acceleration is None or body.omega_dot is None:
            raise ValueError("this response's body trajectory has no rates to start from")
        return StartState(
            position=_lerp_rows(body.position, k, w),
            euler=_lerp_rows(body.euler, k, w),
            velocity=_lerp_rows(body.velocity, k, w),
            acceleration=_lerp_rows(body.acceleration, k, w),
            omega=_lerp_rows(body.omega, k, w),
            omega_dot=_lerp_rows(body.omega_dot, k, w),
        )


def _lerp_rows(rows: list[Row], k: int, w: float) -> list[float]:
    a, b = rows[k], rows[min(k + 1, len(rows) - 1)]
    if any(v is None for v in (*a, *b)):
        raise ValueError(f"the body state at sample {k} is undefined (unreachable feet)")
    return [float(x) + w * (float(y) - float(x)) for x, y in zip(a, b, strict=True)]  # type: ignore[arg-type]


class SimulateResponse(_Model):
    plan: PlanResponse
    simulation: SimulationReport | None = None
    message: str = ""


class CompareRow(_Model):
    backend: str
    status: Status
    duration_s: float | None
    peak_velocity_ratio: float | None = Field(description="max |q̇| / velocity limit")
    rms_jerk: float | None = Field(description="rad/s³, over joints and samples")
    energy_j: float | None = Field(description="Σ ∫ |τ q̇| dt, quasi-static torques, J")
    min_stability_margin_m: float | None
    compute_time_s: float
    message: str
    provenance: Provenance | None = None
    simulation: SimulationReport | None = None


class CompareResponse(_Model):
    rows: list[CompareRow]


class Axis(_Model):
    min: float = Field(ge=-3.2, le=3.2)
    max: float = Field(ge=-3.2, le=3.2)
    num: int = Field(1, ge=1, le=1001)


class TranslationAxis(_Model):
    min: float = Field(0.0, ge=-1, le=1)
    max: float = Field(0.0, ge=-1, le=1)
    num: int = Field(1, ge=1, le=101)


class GridSpec(_Model):
    yaw: Axis = Field(default_factory=lambda: Axis(min=0.0, max=0.0, num=1))
    pitch: Axis
    roll: Axis
    dx: TranslationAxis = Field(default_factory=TranslationAxis)
    dy: TranslationAxis = Field(default_factory=TranslationAxis)
    dz: TranslationAxis = Field(default_factory=TranslationAxis)


class WorkspaceRequest(_Model):
    robot: RobotRef = "phantomx"
    stance: StanceSpec = Field(default_factory=StanceSpec)
    limits: LimitsOverride | None = None
    grid: GridSpec
    base_position: Vec3 | None = None
    png: bool = False
    png_yaw_index: int | None = Field(None, ge=0)
    mask: bool = Field(False, description="also return the feasible cells as packed bits")
    budget_s: float | None = Field(None, gt=0)


class WorkspaceResponse(_Model):
    status: Literal["ok", "budget_exceeded"]
    shape: list[int]
    evaluated_fraction: float
    feasible_fraction: float
    failure_counts: dict[str, int]
    compute_time_s: float
    png_base64: str | None = None
    mask_bits_base64: str | None = Field(
        None,
        description="feasible cells (1 = feasible) in C order over `shape` (dx, dy, dz, yaw, "
        "pitch, roll), 8 cells a byte, most significant bit first (numpy.packbits), base64",
    )


class RangesRequest(_Model):
    """Each body axis's feasible interval around a pose with the other five held."""

    robot: RobotRef = "phantomx"
    stance: StanceSpec = Field(default_factory=StanceSpec)
    limits: LimitsOverride | None = None
    pose: Pose = Field(
        default_factory=lambda: Pose(euler=[0.0, 0.0, 0.0]),
        description="the body pose the intervals are around (default: standing level)",
    )
    angle_span: float = Field(
        3.141592653589793,
        ge=1e-6,
        le=3.141592653589793,
        description="how far ψ, θ and φ are searched each way (rad)",
    )
    shift_span: float | None = Field(
        None,
        ge=1e-6,
        le=2.0,
        description="how far x, y and z are searched each way (m; default twice the leg's "
        "reach, past which no foot can be reached)",
    )


class Binding(_Model):
    """What fails just past an end: the verifier's check, its leg and joint (null where the check
    is not per leg or joint) and every failure there (`LEG.what` or `stability`)."""

    check: str
    leg: LegName | None = None
    joint: str | None = None
    failures: list[str]


class AxisRange(_Model):
    """One axis's feasible interval `[min, max]` (absolute values, rad or m) around the pose's
    `value`; a binding of null: the interval meets the search span there."""

    value: float
    min: float
    max: float
    unit: Literal["rad", "m"]
    min_binding: Binding | None = None
    max_binding: Binding | None = None


class RangesResponse(_Model):
    status: Literal["ok", "infeasible"] = Field(
        description="infeasible: the pose itself fails (`failures`) and there are no intervals"
    )
    position: Vec3
    euler: Vec3
    ranges: dict[Literal["yaw", "pitch", "roll", "x", "y", "z"], AxisRange] | None = None
    failures: list[str] = Field(default_factory=list)
    binding: Binding | None = Field(None, description="the first failure, when infeasible")
    tolerance: float = Field(description="each end is within this of the boundary (rad or m)")
    compute_time_s: float


class RobotImportRequest(_Model):
    """A URDF to import (planners' URDF importer), with hints where the tree is ambiguous."""

    urdf: str = Field(min_length=1, max_length=2_000_000, description="the URDF's XML text")
    name: str | None = Field(None, min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")
    body_link: str | None = Field(None, min_length=1, max_length=200)
    leg_names: dict[Annotated[str, Field(max_length=200)], LegName] | None = Field(
        None,
        max_length=6,
        description="the leg of each coxa joint (or its child link) by name, where the names do "
        "not say it with a token like `rf` or `lm`",
    )
    foot: Vec3 | None = Field(
        None, description="the foot point in each tibia link's frame (m), if it has no foot link"
    )
    acceleration_max: float | None = Field(
        None, gt=0, le=1e6, description="rad/s², every joint (a URDF has none)"
    )


class ImportedLeg(_Model):
    joints: list[str]
    foot_link: str
    foot: list[float]


class RobotImportResponse(_Model):
    robot: dict[str, Any] = Field(description="the description: usable as `robot` in any request")
    body_link: str
    legs: dict[LegName, ImportedLeg]
    body_rotation: list[list[float]] = Field(
        description="rows: hexapose's X (right), Y (forward), Z (up) in the URDF's body frame"
    )
    warnings: list[str] = Field(description="what the URDF does not say and was assumed")


class FKRequest(_Model):
    robot: RobotRef = "phantomx"
    q: dict[LegName, JointValues] = Field(min_length=1)
    pose: Pose | None = Field(None, description="if given, feet are also returned in the world")


class FootOut(_Model):
    hip: list[float]
    body: list[float]
    world: list[float] | None = None


class FKResponse(_Model):
    feet: dict[str, FootOut]


class IKRequest(_Model):
    """Exactly one of ``feet_hip`` (foot points in hip frames) or ``pose`` (every support leg of
    ``stance`` at that body pose)."""

    model_config = ConfigDict(
        extra="forbid",
        allow_inf_nan=False,
        strict=True,
        json_schema_extra={  # one given, the other absent or null
            "oneOf": [
                {
                    "required": ["feet_hip"],
                    "properties": {"feet_hip": {"type": "object"}, "pose": {"type": "null"}},
                },
                {
                    "required": ["pose"],
                    "properties": {"pose": {"type": "object"}, "feet_hip": {"type": "null"}},
                },
            ]
        },
    )

    robot: RobotRef = "phantomx"
    feet_hip: dict[LegName, Vec3] | None = Field(
        None, min_length=1, description="foot points in hip frames"
    )
    pose: Pose | None = Field(None, description="with stance: solve the legs for this body pose")
    stance: StanceSpec | None = None

    @model_validator(mode="after")
    def _one_of(self) -> IKRequest:
        if (self.feet_hip is None) == (self.pose is None):
            raise ValueError("give exactly one of feet_hip or pose")
        return self


class LegIK(_Model):
    reachable: bool
    reason: str
    q: JointValues | None
    within_limits: bool
    violated_joints: list[str]


class IKResponse(_Model):
    legs: dict[str, LegIK]


class PoseEstimateRequest(_Model):
    robot: RobotRef = "phantomx"
    q: dict[LegName, JointValues] = Field(
        min_length=3, description="joint angles of the measured legs (≥ 3)"
    )
    feet_world: dict[LegName, Vec3] = Field(min_length=3)


class PoseEstimateResponse(_Model):
    position: list[float]
    euler: list[float]
    rms_residual_m: float


class RobotSummary(_Model):
    name: str
    description: str
    mass_kg: float


class OptionInfo(_Model):
    """One option a back-end declares (a field of ``options`` in a plan request)."""

    name: str
    kind: Literal["float", "int", "bool", "choice"]
    default: Any
    help: str
    ge: float | None = None
    le: float | None = None
    choices: list[str] = Field(default_factory=list)
    nullable: bool = False


class BackendInfo(_Model):
    name: str
    summary: str
    baseline: bool
    fixed_duration: bool
    minimal_duration: bool
    moving_start: bool
    paths: list[str]
    jerk_limits: bool = Field(description="honours a joint jerk limit (else such a request is 422)")
    options: list[OptionInfo] = Field(
        default_factory=list, description="the back-end's own options (fields of options)"
    )
    heavy: bool = Field(
        False, description="runs in the service's heavy lane (seconds rather than milliseconds)"
    )


class ErrorResponse(_Model):
    detail: Any


class LaneInfo(_Model):
    """One compute lane of the service: its workers, what is admitted, whether it is full."""

    workers: int
    capacity: int
    admitted: int
    waiting: int
    running: int
    full: bool
    typical_job_s: float


class Health(_Model):
    status: str
    version: str
    lanes: dict[str, LaneInfo] | None = None


# ---- batches (POST /v1/batch): the sweep specification of planners.sweep, copied for clients
# (the SDK imports nothing of the project; a test holds the two schemas equal)

SWEEP_PARAMETERS = ("coxa", "femur", "tibia", "hip_spacing", "body_height", "mass")


class _Spec(BaseModel):  # as planners.sweep.spec, strict as every API model
    model_config = ConfigDict(
        extra="forbid", allow_inf_nan=False, populate_by_name=True, strict=True
    )


class Range(_Spec):
    """``num`` values evenly spaced from ``min`` to ``max`` (both included)."""

    min: float
    max: float
    num: int = Field(ge=1, le=1000)


class RobotSpec(_Spec):
    """A preset or a robot file, optionally varied: link lengths ``coxa``, ``femur``, ``tibia``
    (m), ``hip_spacing`` (a factor on every hip's distance from the body centre; the feet move
    with their hips), ``body_height`` (m) and ``mass`` (kg; the inertia scales with it). Every
    combination of the values is one robot."""

    preset: str | None = "phantomx"
    file: str | None = None
    vary: dict[Literal[SWEEP_PARAMETERS], list[float] | Range] = Field(default_factory=dict)  # type: ignore[valid-type]


class GoalGrid(_Spec):
    yaw: Range = Field(default_factory=lambda: Range(min=0.0, max=0.0, num=1))
    pitch: Range = Field(default_factory=lambda: Range(min=0.0, max=0.0, num=1))
    roll: Range = Field(default_factory=lambda: Range(min=0.0, max=0.0, num=1))


class GoalRandom(_Spec):
    n: int = Field(ge=1, le=1_000_000)
    seed: int = 0
    max_angle: float = Field(0.1, gt=0, le=1.0, description="|ψ|, |θ|, |φ| ≤ this, rad")


class GoalSpec(_Spec):
    """Goal postures (ψ, θ, φ) in radians: a grid, random samples with a seed, a file (CSV rows
    or a JSON/YAML list of triples) or a list, or several of them together."""

    grid: GoalGrid | None = None
    random: GoalRandom | None = None
    file: str | None = None
    given: list[Annotated[list[float], Field(min_length=3, max_length=3)]] | None = Field(
        None, alias="list", description="(ψ, θ, φ) triples"
    )


class WorkspaceSpec(_Spec):
    """The θ–φ slice whose feasible area a ``workspace`` item measures (rad)."""

    range: float = Field(0.4, gt=0, le=1.5)
    num: int = Field(41, ge=3, le=401)


class RangesSpec(_Spec):
    """How far each body axis is searched from the standing pose, both ways."""

    angle: float = Field(0.6, gt=0, le=1.5, description="ψ, θ, φ, rad")
    shift: float = Field(0.1, gt=0, le=1.0, description="x, y, z, m")


class SweepSpec(_Spec):
    """What to sweep. Items: every robot variant × stance × goal × back-end for ``plan``, every
    robot variant × stance for ``workspace`` and for ``ranges``."""

    robots: list[RobotSpec] = Field(default_factory=lambda: [RobotSpec()], min_length=1)
    stances: list[list[LegName] | None] = Field([None], min_length=1)
    goals: GoalSpec = Field(default_factory=lambda: GoalSpec(given=[[0.0, 0.0, 0.0]]))
    backends: list[str] = Field(default_factory=lambda: ["quintic"], min_length=1)
    options: dict[str, Any] = Field(default_factory=dict, description="plan options by name")
    compute: list[Literal["plan", "workspace", "ranges"]] = Field(["plan"], min_length=1)
    workspace: WorkspaceSpec = Field(default_factory=WorkspaceSpec)
    ranges: RangesSpec = Field(default_factory=RangesSpec)
    batch_size: int = Field(64, ge=1, le=100_000, description="items per task")


class BatchResponse(_Model):
    status: Literal["ok", "budget_exceeded"]
    items: int = Field(description="items the specification makes")
    rows: list[dict[str, Any]] = Field(
        description="one per item, columns as planners.sweep.COLUMNS"
    )
    compute_time_s: float

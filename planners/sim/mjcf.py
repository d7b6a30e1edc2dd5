"""An MJCF model of a :class:`~planners.robot.Robot` for MuJoCo: the body on a free joint with
its mass and inertia, each leg's three hinges on hexapose's axes and zero positions (so that
``qpos`` of a leg is its (θ1, θ2, θ3)), links as light capsules, a sphere at each foot with the
robot's friction, and a floor whose surface is at z = 0 under the feet's lowest points.

Masses: the statics lump the legs into the body; so does this model by default: each link
weighs :data:`LINK_MASS` (1 g, at its joint) and the body the rest of the robot's mass, its CoM
and inertia as the description gives them. Where the description splits the mass per link
(``link_masses``), each link carries its share (at least :data:`LINK_MASS`) at its middle (a
slender rod's inertia) and the body the rest, its CoM and inertia still the description's.
Only the feet and the floor collide.
"""

from __future__ import annotations

from ..robot import JOINT_NAMES, LEG_NAMES, Robot

FOOT_RADIUS = 0.002  # m: the foot's sphere (small: a ball foot rolls r·Δθ); the floor sits
# one radius below the feet's points
LINK_MASS = 1e-3  # kg per link, taken from the body's mass
# stiff feet: MuJoCo's default soft contact (time constant 20 ms, impedance 0.9-0.95) lets a
# foot sink several times deeper into the floor (bench_simulate measures both); time constant
# 4 ms is two steps of the replay's 2 ms physics step, MuJoCo's floor for it
CONTACT = 'solref="0.004 1" solimp="0.99 0.999 0.001"'
LINK_RADIUS = 0.004  # m: the capsules drawn for the links (they do not collide)


def _v(x: object) -> str:
    return " ".join(repr(float(v)) for v in x)  # type: ignore[attr-defined]


def _inertial(mass: float, length: float, x: float) -> str:
    """A link's inertial: ``mass`` at its middle with a slender rod's inertia (``length`` 0: a
    point at the joint, with the capsule radius's)."""
    axial = mass * LINK_RADIUS**2 / 2
    across = mass * (length**2 / 12 + LINK_RADIUS**2 / 4) if length else axial
    return (
        f'<inertial pos="{x * length / 2!r} 0 0" mass="{mass!r}" '
        f'diaginertia="{axial!r} {across!r} {across!r}"/>'
    )


def robot_mjcf(robot: Robot, *, friction: float | None = None, timestep: float = 0.001) -> str:
    """The MJCF text of ``robot`` standing on a floor (body at the origin, level; position the
    free joint to place it). ``friction``: μ of the feet (default the robot's)."""
    mu = robot.friction if friction is None else friction
    l1, l2, l3 = (float(v) for v in robot.link_lengths)
    split = robot.link_masses
    per_link = (
        (LINK_MASS,) * 3
        if split is None
        else tuple(max(v, LINK_MASS) for v in (split.coxa, split.femur, split.tibia))
    )
    body_mass = robot.mass - 6 * sum(per_link)
    I = robot.inertia_body  # noqa: E741 - the inertia tensor's usual name
    full = [I[0][0], I[1][1], I[2][2], I[0][1], I[0][2], I[1][2]]
    legs = []
    for i, leg in enumerate(LEG_NAMES):
        eta = float(robot.eta[i])
        hip = robot.hip_body[i]
        x = eta  # at θ = 0 the leg points along eta·X; θ1 turns about eta·Z, θ2 and θ3 about −eta·Y
        inertial = [
            _inertial(mass, length if split is not None else 0.0, x)
            for mass, length in zip(per_link, (l1, l2, l3), strict=True)
        ]

        def link(length: float, name: str, x: float = x) -> str:
            return (
                f'<geom name="{name}" type="capsule" fromto="0 0 0 {x * length!r} 0 0" '
                f'size="{LINK_RADIUS!r}" contype="0" conaffinity="0" mass="0"/>'
            )

        j = [f"{leg}.{joint}" for joint in JOINT_NAMES]
        legs.append(
            f'<body name="{leg}_coxa" pos="{_v(hip)}">{inertial[0]}'
            f'<joint name="{j[0]}" type="hinge" axis="0 0 {eta!r}"/>{link(l1, f"{leg}_l1")}'
            f'<body name="{leg}_femur" pos="{x * l1!r} 0 0">{inertial[1]}'
            f'<joint name="{j[1]}" type="hinge" axis="0 {-eta!r} 0"/>{link(l2, f"{leg}_l2")}'
            f'<body name="{leg}_tibia" pos="{x * l2!r} 0 0">{inertial[2]}'
            f'<joint name="{j[2]}" type="hinge" axis="0 {-eta!r} 0"/>{link(l3, f"{leg}_l3")}'
            f'<site name="{leg}_foot" pos="{x * l3!r} 0 0"/>'
            f'<geom name="{leg}_foot" type="sphere" pos="{x * l3!r} 0 0" size="{FOOT_RADIUS!r}" '
            f'friction="{mu!r} 0.005 0.0001" condim="3" mass="0" {CONTACT}/>'
            "</body></body></body>"
        )
    motors = "".join(
        f'<motor name="{leg}.{joint}" joint="{leg}.{joint}" ctrllimited="false"/>'
        for leg in LEG_NAMES
        for joint in JOINT_NAMES
    )
    return (
        f'<mujoco model="{robot.name}">'
        f'<option timestep="{timestep!r}" integrator="implicitfast" noslip_iterations="10"/>'
        "<worldbody>"
        f'<geom name="floor" type="plane" size="5 5 0.1" pos="0 0 {-FOOT_RADIUS!r}" '
        f'friction="{mu!r} 0.005 0.0001"/>'
        '<body name="body" pos="0 0 0"><freejoint name="root"/>'
        f'<inertial pos="{_v(robot.com)}" mass="{body_mass!r}" fullinertia="{_v(full)}"/>'
        + "".join(legs)
        + "</body></worldbody>"
        f"<actuator>{motors}</actuator>"
        "</mujoco>"
    )

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from planners.rotations import (
    euler_accels_to_omega_dot,
    euler_motion,
    euler_rate_matrix,
    euler_rates_to_omega,
    euler_to_matrix,
    geodesic_angle,
    matrix_to_euler,
    skew,
)

euler = st.tuples(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1)).map(np.array)


@given(E=euler)
def test_matrix_matches_scipy_zyx_and_round_trips(E: np.ndarray) -> None:
    R = euler_to_matrix(E)
    np.testing.assert_allclose(R, Rotation.from_euler("ZYX", E).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(euler_to_matrix(matrix_to_euler(R)), R, atol=1e-12)


rates = st.tuples(*[st.floats(-50, 50)] * 3).map(np.array)


@given(E=euler, Ed=rates, Edd=rates, n=st.integers(1, 4))
def test_euler_motion_is_the_three_functions_to_the_bit(E, Ed, Edd, n) -> None:
    """One pass of trigonometry, the same numbers: R, ω and ω̇ exactly as euler_to_matrix,
    euler_rates_to_omega and euler_accels_to_omega_dot give them, for one pose or a batch (the
    numpy form; the compiled one is held to it below)."""
    Es, Eds, Edds = (np.stack([a * (1.0 - 0.1 * k) for k in range(n)]) for a in (E, Ed, Edd))
    for args in ((E, Ed, Edd), (Es, Eds, Edds)):
        R, omega, omega_dot = euler_motion(*args, engine="numpy")
        np.testing.assert_array_equal(R, euler_to_matrix(args[0], engine="numpy"))
        np.testing.assert_array_equal(omega, euler_rates_to_omega(args[0], args[1]))
        np.testing.assert_array_equal(omega_dot, euler_accels_to_omega_dot(*args))


def test_pitch_about_forward_axis_tilts_sideways() -> None:
    R = euler_to_matrix(np.array([0.0, 0.3, 0.0]))
    np.testing.assert_allclose(R @ [0, 1, 0], [0, 1, 0], atol=1e-15)  # Y (forward) fixed


@given(E=euler, Ed=st.tuples(*[st.floats(-2, 2)] * 3).map(np.array))
def test_omega_is_the_rate_of_R(E: np.ndarray, Ed: np.ndarray) -> None:
    h = 1e-6
    Rd = (euler_to_matrix(E + h * Ed) - euler_to_matrix(E - h * Ed)) / (2 * h)
    np.testing.assert_allclose(
        Rd @ euler_to_matrix(E).T, skew(euler_rates_to_omega(E, Ed)), atol=1e-8
    )
    # the matrix the kit uses is the same W
    np.testing.assert_allclose(euler_rate_matrix(E) @ Ed, euler_rates_to_omega(E, Ed), atol=1e-14)


def test_omega_dot_matches_finite_difference(rng) -> None:
    E, Ed, Edd = rng.normal(size=(3, 50, 3)) * np.array([0.5, 1.0, 1.0])[:, None, None]
    h = 1e-6

    def w(t: float) -> np.ndarray:
        return euler_rates_to_omega(E + t * Ed + 0.5 * t**2 * Edd, Ed + t * Edd)

    fd = (w(h) - w(-h)) / (2 * h)
    np.testing.assert_allclose(euler_accels_to_omega_dot(E, Ed, Edd), fd, atol=1e-7)


def test_geodesic_angle(rng) -> None:
    R0 = Rotation.random(20, random_state=1).as_matrix()
    ang = rng.uniform(0, 3, 20)
    axis = Rotation.random(20, random_state=2).apply([1.0, 0, 0])
    R1 = R0 @ Rotation.from_rotvec(axis * ang[:, None]).as_matrix()
    np.testing.assert_allclose(geodesic_angle(R0, R1), ang, atol=1e-7)


@settings(max_examples=60)
@given(
    E=st.tuples(*[st.floats(-7, 7)] * 3).map(np.array),
    Ed=rates,
    Edd=rates,
    n=st.integers(1, 40),
)
def test_the_compiled_euler_motion_is_the_numpy_form(E, Ed, Edd, n) -> None:
    """The compiled passes over a batch give R, ω and ω̇ as the numpy forms do, to rounding
    (the sine and cosine of two libraries): a swapped sign or term would be off by O(1)."""
    k = np.arange(n)[:, None]
    Es, Eds, Edds = E * (1.0 - 0.05 * k), Ed * (1.0 - 0.1 * k), Edd + 0.3 * k
    got = (*euler_motion(Es, Eds, Edds), euler_to_matrix(Es))
    want = (*euler_motion(Es, Eds, Edds, engine="numpy"), euler_to_matrix(Es, engine="numpy"))
    scale = 1.0 + np.abs(Eds).max() ** 2 + np.abs(Edds).max()
    for a, b in zip(got, want, strict=True):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-14 * scale)

"""Wheels: each row against the rigid-body velocity of the wheel centre (v_p = v_B + omega x p)."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wheeled_cases import finite, point_velocity, unit
from wmrdyn import CastorWheel, FixedWheel, SteerableWheel, SwedishWheel

coord = st.floats(-1.0, 1.0, **finite)
angle = st.floats(-np.pi, np.pi, **finite)
speed = st.floats(-3.0, 3.0, **finite)
xis = st.tuples(speed, speed, speed).map(np.array)
positions = st.tuples(coord, coord)
radii = st.floats(0.01, 0.5, **finite)


@settings(max_examples=60, deadline=None)
@given(p=positions, alpha=angle, beta=angle, R=radii, xi=xis)
def test_standard_wheel_rows_are_the_velocity_of_its_centre_along_e_and_n(p, alpha, beta, R, xi):
    vp = point_velocity(xi, p)
    theta = alpha + beta
    e, n = unit(theta), unit(theta + np.pi / 2)
    steer = SteerableWheel(p, alpha, R)
    fixed = FixedWheel(p, theta, R)
    # rolling: e . v_p = R phi_dot;  no slip: n . v_p = 0
    for rolling, no_slip in ((steer.rolling_row(beta), steer.no_slip_row(beta)), (fixed.rolling_row(), fixed.no_slip_row())):
        assert rolling @ xi == pytest.approx(e @ vp, abs=1e-12)
        assert no_slip @ xi == pytest.approx(n @ vp, abs=1e-12)
    assert steer.wheel_rate_row(beta) @ xi == pytest.approx(e @ vp / R, rel=1e-12, abs=1e-10)
    assert fixed.wheel_rate_row() @ xi == pytest.approx(e @ vp / R, rel=1e-12, abs=1e-10)


@settings(max_examples=40, deadline=None)
@given(p=positions, alpha=angle, beta=angle, R=radii)
def test_steering_derivatives_match_finite_differences(p, alpha, beta, R):
    w = SteerableWheel(p, alpha, R)
    h = 1e-6
    fd = lambda f: (f(beta + h) - f(beta - h)) / (2 * h)  # noqa: E731
    np.testing.assert_allclose(w.no_slip_row_derivative(beta), fd(w.no_slip_row), atol=1e-8)
    np.testing.assert_allclose(w.wheel_rate_row_derivative(beta), fd(w.wheel_rate_row), atol=1e-8 / R)


@settings(max_examples=60, deadline=None)
@given(p=positions, alpha=angle, gamma=st.floats(-1.4, 1.4, **finite), R=radii, xi=xis)
def test_swedish_wheel_contact_slides_only_along_its_free_direction(p, alpha, gamma, R, xi):
    w = SwedishWheel(p, alpha, R, gamma)
    phi_dot = w.wheel_rate_row() @ xi
    # The contact point of the rim moves with v_p - R phi_dot e; the roller lets it slide only
    # perpendicular to the roller axis rho, so its component along rho vanishes.
    slip = point_velocity(xi, p) - R * phi_dot * unit(alpha)
    assert slip @ unit(alpha + gamma) == pytest.approx(0.0, abs=1e-10 * (1 + np.abs(xi).sum()))
    assert not hasattr(w, "no_slip_row")


def test_omni_wheel_rolls_like_a_standard_wheel():
    omni = SwedishWheel((0.3, -0.1), 0.7, 0.05, 0.0)
    std = FixedWheel((0.3, -0.1), 0.7, 0.05)
    np.testing.assert_allclose(omni.wheel_rate_row(), std.wheel_rate_row(), rtol=1e-15)


@settings(max_examples=60, deadline=None)
@given(p=positions, alpha=angle, beta=angle, R=radii, d=st.floats(0.005, 0.2, **finite), xi=xis)
def test_castor_steering_rate_keeps_its_contact_from_slipping_sideways(p, alpha, beta, R, d, xi):
    w = CastorWheel(p, alpha, R, d)
    theta = alpha + beta
    e, n = unit(theta), unit(theta + np.pi / 2)
    beta_dot = w.steering_rate_row(beta) @ xi
    # contact c = p - d e turns with the body and the castor: omega_c = r + beta_dot
    vc = point_velocity(xi, p) + (xi[2] + beta_dot) * d * (-n)  # omega_c z x (-d e)
    assert n @ vc == pytest.approx(0.0, abs=1e-10 * (1 + np.abs(xi).sum()) / d)
    assert w.wheel_rate_row(beta) @ xi == pytest.approx(e @ vc / R, rel=1e-10, abs=1e-9)


def test_rows_batch_over_beta():
    w = SteerableWheel((0.2, 0.1), 0.3, 0.05)
    beta = np.linspace(-1, 1, 6).reshape(2, 3)
    rows = w.no_slip_row(beta)
    assert rows.shape == (2, 3, 3)
    np.testing.assert_allclose(rows[1, 2], w.no_slip_row(beta[1, 2]))


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: FixedWheel((0.0, 0.1), 0.0, -0.05), "radius"),
        (lambda: FixedWheel((0.0, 0.1), 0.0, 0.05, mass=-1.0), "mass"),
        (lambda: FixedWheel((0.0, 0.1), 0.0, 0.05, spin_inertia=float("nan")), "spin_inertia"),
        (lambda: SteerableWheel((0.0, 0.1), 0.0, 0.05, yaw_inertia=-1e-3), "yaw_inertia"),
        (lambda: FixedWheel((0.0, 0.1, 0.0), 0.0, 0.05), "position"),
        (lambda: FixedWheel((0.0, 0.1), "east", 0.05), "orientation"),
        (lambda: FixedWheel((0.0, 0.1), 0.0, 0.05, driven="yes"), "driven"),
        (lambda: SwedishWheel((0.0, 0.1), 0.0, 0.05, np.pi / 2), "roller_angle"),
        (lambda: CastorWheel((0.0, 0.1), 0.0, 0.05, 0.0), "offset"),
    ],
)
def test_bad_parameters_name_the_field(make, field):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        make()


def test_wheels_are_immutable():
    w = FixedWheel([0.1, 0.2], 0, 1)
    assert w.position == (0.1, 0.2) and isinstance(w.orientation, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        w.radius = 2.0

"""Steering linkages: Ackermann angles from the geometry of one centre of rotation, Jacobians by differences."""

import numpy as np
import pytest

from wmrdyn import AckermannSteering, IndependentSteering


def test_ackermann_angles_put_both_axles_through_one_centre_of_rotation():
    L, t = 0.6, 0.25
    link = AckermannSteering(L, t)
    delta = np.linspace(-1.2, 1.2, 25)
    beta = link.angles(delta[:, None])
    assert beta.shape == (25, 2)
    np.testing.assert_allclose(link.angles([[0.0]]), [[0.0, 0.0]])
    for d, (bl, br) in zip(delta, beta):
        if d == 0:
            continue
        rho = L / np.tan(d)  # centre of rotation at (0, rho)
        assert np.tan(bl) == pytest.approx(L / (rho - t), rel=1e-12)
        assert np.tan(br) == pytest.approx(L / (rho + t), rel=1e-12)
    # the inner wheel turns more than the outer one
    assert np.all(np.abs(beta[delta > 0, 0]) > np.abs(beta[delta > 0, 1]))


def test_jacobians_match_finite_differences():
    link = AckermannSteering(0.5, 0.2)
    s = np.array([[-0.7], [0.1], [0.9]])
    h = 1e-6
    fd = (link.angles(s + h) - link.angles(s - h)) / (2 * h)
    np.testing.assert_allclose(link.jacobian(s)[..., 0], fd, rtol=1e-8)
    ind = IndependentSteering(3)
    np.testing.assert_array_equal(ind.angles([0.1, 0.2, 0.3]), [0.1, 0.2, 0.3])
    assert ind.jacobian(np.zeros((4, 3))).shape == (4, 3, 3) and ind.size == 3


def test_bad_linkages():
    with pytest.raises(ValueError, match="^wheelbase: "):
        AckermannSteering(0.0, 0.2)
    with pytest.raises(ValueError, match="^half_track: "):
        AckermannSteering(0.5, -1.0)
    with pytest.raises(ValueError, match="^n_wheels: "):
        IndependentSteering(-1)

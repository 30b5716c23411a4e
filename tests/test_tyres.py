"""The tyre force laws (wmrdyn.wheeled.tyres) against facts that do not come from the code:

- the magic formula's peak (B = 10, C = 1.9, D = 1, E = 0.97 peaks at 0.1802 with value D, Pacejka),
  found again by a dense grid; its slope B C D at zero slip and its limit D sin(C pi / 2);
- the linear law's definition, its friction circle, and the magic formula's friction ellipse;
- the slip definitions' textbook limits (free rolling, a locked wheel) and the contact velocity against
  the wheels' rolling and no-slip rows;
- every law opposes the slip: the dissipated power is >= 0 at any slip, at rest and reversing included,
  and every force is finite there;
- the same numbers compiled by Numba as on NumPy arrays.
"""

from __future__ import annotations

import numpy as np
import pytest

import wmrdyn
from wmrdyn.engine.protocol import HAVE_NUMBA, numba
from wmrdyn.wheeled import tyres
from wmrdyn.wheeled.tyres import Coulomb, LinearTyre, MagicFormula
from wmrdyn.wheeled.wheels import _no_slip, _rolling

LAWS = {
    "linear": LinearTyre(12.0, 9.0),
    "linear-capped": LinearTyre(12.0, 9.0, friction=0.8),
    "magic-formula": MagicFormula(10.0, 1.9, 1.0, 0.97, lateral=(8.0, 1.3, 0.9, -0.5)),
    "coulomb": Coulomb(0.7, slip_speed=0.02),
    "coulomb-per-axis": Coulomb(0.7, slip_speed=0.02, combined=False),
}


# -- the magic formula -------------------------------------------------------------------------------


def test_magic_formula_peaks_at_the_published_slip_with_value_d():
    mf = MagicFormula(10.0, 1.9, 1.0, 0.97)
    assert abs(mf.peak_slip - 0.1802) < 1e-3
    assert mf(mf.peak_slip) == pytest.approx(1.0, abs=1e-12)
    s = np.linspace(0.0, 1.0, 1_000_001)  # an independent search: the grid's maximum
    y = mf(s)
    assert abs(s[np.argmax(y)] - mf.peak_slip) < 2e-6 and y.max() <= 1.0 + 1e-15


def test_magic_formula_shape_facts():
    B, C, D, E = 8.0, 1.6, 0.9, 0.4
    mf = MagicFormula(B, C, D, E)
    h = 1e-7
    assert (mf(h) - mf(-h)) / (2 * h) == pytest.approx(B * C * D, rel=1e-9)  # the slip stiffness BCD
    s = np.linspace(-3, 3, 601)
    np.testing.assert_allclose(mf(-s), -mf(s), atol=0)  # odd
    assert mf(1e9) == pytest.approx(D * np.sin(C * np.pi / 2), rel=1e-6)  # the sliding limit
    assert np.isinf(MagicFormula(10.0, 0.9, 1.0, 0.5).peak_slip)  # C <= 1: no peak
    batch = MagicFormula(np.array([10.0, 8.0, 12.0]), 1.9, 1.0, np.array([0.97, 0.5, -1.0]))
    for j in range(3):
        one = MagicFormula(batch.B[j], 1.9, 1.0, batch.E[j])
        assert batch.peak_slip[j] == pytest.approx(one.peak_slip, rel=1e-14)
        assert one(one.peak_slip) == pytest.approx(1.0, abs=1e-12)
    lat = MagicFormula(10.0, 1.9, 1.0, 0.97, lateral=(8.0, 1.3, 0.9, -0.5))
    assert lat.lateral_curve(lat.lateral_peak_slip) == pytest.approx(0.9, abs=1e-12)


def test_friction_ellipse_and_pure_slip():
    mf = LAWS["magic-formula"]
    Fz = 200.0
    k = np.linspace(-1, 1, 41)[:, None]
    a = np.linspace(-0.6, 0.6, 31)[None, :]
    Fx, Fy = mf.forces(k, a, Fz)
    ellipse = (Fx / (1.0 * Fz)) ** 2 + (Fy / (0.9 * Fz)) ** 2
    assert np.all(ellipse <= 1.0 + 1e-12)
    # pure slip is the magic formula itself
    Fx0, Fy0 = mf.forces(k[:, 0], 0.0, Fz)
    np.testing.assert_allclose(Fx0, Fz * mf(k[:, 0]), rtol=1e-14)
    np.testing.assert_allclose(Fy0, 0.0, atol=0)
    _, Fy1 = mf.forces(0.0, a[0], Fz)
    np.testing.assert_allclose(Fy1, -Fz * mf.lateral_curve(a[0]), rtol=1e-14)


# -- the linear law --------------------------------------------------------------------------------------


def test_linear_law_and_its_friction_circle():
    free, capped = LAWS["linear"], LAWS["linear-capped"]
    Fx, Fy = free.forces(0.01, -0.02, 150.0)
    assert Fx == pytest.approx(12.0 * 0.01 * 150.0, rel=1e-15)
    assert Fy == pytest.approx(-9.0 * -0.02 * 150.0, rel=1e-15)
    # within the circle the cap changes nothing; beyond it the force is mu F_z in the same direction
    np.testing.assert_allclose(capped.forces(0.01, -0.02, 150.0), (Fx, Fy), rtol=1e-15)
    big = free.forces(0.3, 0.2, 150.0)
    got = np.array(capped.forces(0.3, 0.2, 150.0))
    assert np.hypot(*got) == pytest.approx(0.8 * 150.0, rel=1e-14)
    np.testing.assert_allclose(got / np.hypot(*got), np.array(big) / np.hypot(*big), rtol=1e-14)


# -- slip kinematics -------------------------------------------------------------------------------------


def test_slip_textbook_limits_and_the_blend():
    v_min = 0.05
    k, a, v = tyres.slip(2.0, 0.0, 2.0, v_min)  # free rolling
    assert (k, a, v) == (0.0, 0.0, 2.0)
    k, _, _ = tyres.slip(2.0, 0.0, 0.0, v_min)  # a locked wheel
    assert k == -1.0
    k, a, _ = tyres.slip(3.0, 0.3, 3.3, v_min)  # small slip: (R w - v_x) / |v_x| ... over the larger speed
    assert k == pytest.approx(0.3 / 3.3) and a == pytest.approx(np.arctan(0.3 / 3.3))
    k, _, _ = tyres.slip(0.0, 0.0, 1.0, v_min)  # spinning at rest: kappa 1, not infinity
    assert k == 1.0
    k, a, v = tyres.slip(0.0, 0.0, 0.0, v_min)  # at rest
    assert (k, a, v) == (0.0, 0.0, v_min)
    # the slip velocities come back exactly, reversing included
    rng = np.random.default_rng(0)
    vx, vy, Rw = rng.normal(size=(3, 1000)) * np.array([[2.0], [0.5], [2.0]])
    k, a, v = tyres.slip(vx, vy, Rw, v_min)
    np.testing.assert_allclose(-v * k, vx - Rw, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(v * np.tan(a), vy, rtol=1e-13, atol=1e-15)
    assert np.all(np.abs(k) <= 2.0)
    # slip_tangent, what the rates take, against its definitions written out here: v_ref the largest of
    # |v_x|, |R omega| and v_min, kappa = (R omega - v_x) / v_ref, tan(alpha) = v_y / v_ref
    kt, t, vt = tyres.slip_tangent(vx, vy, Rw, v_min)
    ref = np.max(np.stack([np.abs(vx), np.abs(Rw), np.full_like(vx, v_min)]), axis=0)
    assert np.array_equal(vt, ref) and np.array_equal(kt, (Rw - vx) / ref) and np.array_equal(t, vy / ref)
    # Coulomb's forces from it, against the regularized law written out here, on the slip velocity
    # v_s = (v_x - R omega, v_y): combined -mu F_z v_s / sqrt(|v_s|^2 + v_eps^2), per axis each on its own
    sx, sy, Fz = vx - Rw, vy, rng.uniform(10.0, 50.0, 1000)
    for law, combined in ((Coulomb(0.6), True), (Coulomb(0.7, slip_speed=1e-3, combined=False), False)):
        mu, eps = float(law.friction), float(law.slip_speed)
        fx, fy = tyres.coulomb_forces(law.parameters(), 0, kt, t, Fz, vt)
        if combined:
            want = -mu * Fz * np.stack([sx, sy]) / np.sqrt(sx**2 + sy**2 + eps**2)
        else:
            want = -mu * Fz * np.stack([sx / np.sqrt(sx**2 + eps**2), sy / np.sqrt(sy**2 + eps**2)])
        np.testing.assert_allclose(np.stack([fx, fy]), want, rtol=1e-12, atol=1e-12)


def test_contact_velocity_is_the_wheels_rows_times_xi():
    rng = np.random.default_rng(1)
    x, y, theta = 0.3, -0.2, rng.uniform(-np.pi, np.pi, 50)
    xi = rng.normal(size=(50, 3))
    vx, vy = tyres.contact_velocity(x, y, np.cos(theta), np.sin(theta), *xi.T)
    np.testing.assert_allclose(vx, np.sum(_rolling(x, y, theta) * xi, axis=-1), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(vy, np.sum(_no_slip(x, y, theta) * xi, axis=-1), rtol=1e-13, atol=1e-15)


# -- every law opposes the slip ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", LAWS)
def test_forces_oppose_the_slip_and_stay_finite_at_rest(name):
    law = LAWS[name]
    rng = np.random.default_rng(2 + list(LAWS).index(name))
    n = 20_000
    scale = 10.0 ** rng.uniform(-6, 1, (3, n))  # slow and fast, through zero and reversing
    vx, vy, Rw = rng.normal(size=(3, n)) * scale
    vx[:100] = 0.0
    Rw[100:200] = 0.0
    vx[200:300] = Rw[200:300] = vy[200:300] = 0.0
    Fz = rng.uniform(0.0, 500.0, n)
    k, a, v = tyres.slip(vx, vy, Rw, 0.05)
    Fx, Fy = law.forces(k, a, Fz, v)
    assert np.all(np.isfinite(Fx)) and np.all(np.isfinite(Fy))
    P = tyres.dissipated_power(Fx, Fy, vx, vy, Rw)
    assert np.all(P >= -1e-12 * np.abs(Fx * (vx - Rw)) - 1e-300)
    assert np.all(P[vx - Rw != 0] > -1e-300)


def test_coulomb_is_mu_fz_when_sliding_and_viscous_below_its_slip_speed():
    law = LAWS["coulomb"]
    Fx, Fy = law.forces(-1.0, np.arctan(0.5), 100.0, speed=10.0)  # v_s = (10, 5) m/s
    assert np.hypot(Fx, Fy) == pytest.approx(0.7 * 100.0, rel=1e-5)
    assert Fy / Fx == pytest.approx(0.5, rel=1e-14) and Fx < 0
    Fx, _ = law.forces(-1e-6 / 0.05, 0.0, 100.0, speed=0.05)  # v_s = 1e-6 m/s << v_eps
    assert Fx == pytest.approx(-0.7 * 100.0 * 1e-6 / 0.02, rel=1e-8)


def test_per_axis_coulomb_saturates_each_axis_on_its_own():
    """combined=False: |F_x| and |F_y| each reach mu F_z (Kozlowski and Pazderski's lateral friction),
    where the isotropic law shares mu F_z between them; on a slip along one axis the two agree."""
    law, iso = LAWS["coulomb-per-axis"], LAWS["coulomb"]
    Fx, Fy = law.forces(-1.0, np.arctan(0.5), 100.0, speed=10.0)  # v_s = (10, 5) m/s
    assert Fx == pytest.approx(-70.0 * 10.0 / np.hypot(10.0, 0.02), rel=1e-14)
    assert Fy == pytest.approx(-70.0 * 5.0 / np.hypot(5.0, 0.02), rel=1e-14)
    for k, a in ((-1.0, 0.0), (0.0, 0.3)):
        np.testing.assert_allclose(law.forces(k, a, 100.0, 2.0), iso.forces(k, a, 100.0, 2.0), rtol=1e-15)
    mixed = Coulomb(0.7, 0.02, combined=np.array([True, False]))
    Fx, Fy = mixed.forces(-1.0, np.arctan(0.5), 100.0, speed=10.0)
    np.testing.assert_allclose(
        Fx, [iso.forces(-1.0, np.arctan(0.5), 100.0, 10.0)[0], law.forces(-1.0, np.arctan(0.5), 100.0, 10.0)[0]], rtol=1e-15
    )
    assert law.combined.shape == () and not law.combined and iso.combined


# -- batches, errors and Numba --------------------------------------------------------------------------


def test_batched_parameters_broadcast_like_the_inputs():
    law = LinearTyre(np.array([10.0, 20.0]), 5.0, friction=np.array([0.5, 1.0]))
    assert law.batch_shape == (2,)
    Fx, Fy = law.forces(np.array([0.01, 0.01]), 0.0, 100.0)
    np.testing.assert_allclose(Fx, [10.0, 20.0])
    with pytest.raises(ValueError, match="batch shapes"):
        LinearTyre(np.ones(2), np.ones(3))


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: MagicFormula(10, 2.0, 1, 0.9), "C"),
        (lambda: MagicFormula(10, 1.9, 1, 1.2), "E"),
        (lambda: MagicFormula(-1, 1.9, 1, 0.9), "B"),
        (lambda: MagicFormula(10, 1.9, 1, 0.9, lateral=(8, 1.3, 0.0, 0.0)), "lateral D"),
        (lambda: MagicFormula(10, 1.9, 1, 0.9, lateral=(8, 1.3)), "lateral"),
        (lambda: LinearTyre(float("nan"), 1.0), "longitudinal_stiffness"),
        (lambda: LinearTyre(1.0, 0.0), "cornering_stiffness"),
        (lambda: LinearTyre(1.0, 1.0, friction=-0.1), "friction"),
        (lambda: Coulomb(0.5, slip_speed=0.0), "slip_speed"),
        (lambda: Coulomb(0.5, combined="no"), "combined"),
        (lambda: Coulomb(0.5, combined=0), "combined"),
        (lambda: LAWS["linear"].forces(0.1, 0.0, -5.0), "normal_load"),
        (lambda: LAWS["linear"].forces(np.inf, 0.0, 5.0), "kappa"),
    ],
)
def test_bad_parameters_name_the_field(make, field):
    with pytest.raises(ValueError, match=f"^{field}"):
        make()


def test_the_top_level_names_are_the_laws():
    assert wmrdyn.LinearTyre is LinearTyre and wmrdyn.MagicFormula is MagicFormula and wmrdyn.Coulomb is Coulomb
    assert set(tyres.TYRE_LAWS) == {"linear", "magic-formula", "coulomb"}


@pytest.mark.skipif(not HAVE_NUMBA, reason="Numba is not installed")
@pytest.mark.parametrize("name", LAWS)
def test_compiled_forces_equal_numpy(name):
    law = LAWS[name]
    P = tuple(float(x) for x in law.parameters())
    kind = law.kind

    @numba.njit
    def run(kappa, alpha, Fz, v, out):
        for i in range(kappa.size):
            out[i, 0], out[i, 1] = tyres.tyre_forces(kind, P, 0, kappa[i], alpha[i], Fz[i], v[i], np.tan(alpha[i]))

    rng = np.random.default_rng(7)
    k, a = rng.uniform(-1.5, 1.5, 500), rng.uniform(-1.2, 1.2, 500)
    Fz, v = rng.uniform(0, 300, 500), rng.uniform(0.05, 5.0, 500)
    out = np.empty((500, 2))
    run(k, a, Fz, v, out)
    Fx, Fy = law.forces(k, a, Fz, v)
    np.testing.assert_allclose(out[:, 0], Fx, rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(out[:, 1], Fy, rtol=1e-14, atol=1e-12)

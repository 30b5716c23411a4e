"""wmrdyn.symbolic: the two derivations agree, match the reference sheet, and generate correct code.

References: the lecture's matrices as ``docs/equations.md`` writes them out, the power
principle, the hand-written numeric models RigidBody and SpatialRigidBody (the latter checked against
Pinocchio in test_spatial.py).
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import sympy as sp
from sympy.core.cache import clear_cache

from wmrdyn import RigidBody, SpatialRigidBody
from wmrdyn.symbolic import EquationsOfMotion, lagrange_euler, newton_euler, planar_symbols, spatial_symbols
from wmrdyn.symbolic._algebra import skew, trig_reduce
from wmrdyn.symbolic.symbols import centroidal_inertia

m, I_cz, x_bc, y_bc = planar_symbols().parameters
u, v, r = planar_symbols().velocity
u_dot, v_dot, r_dot = planar_symbols().acceleration


@pytest.fixture(scope="module")
def derived(record_timing):
    """All four derivations, each timed once (reported in the terminal summary)."""
    out = {}
    for spatial in (False, True):
        for method in (newton_euler, lagrange_euler):
            clear_cache()  # time a cold derivation, not one served from SymPy's cache
            eom = method(spatial=spatial)
            record_timing(f"derive {eom.title}", eom.seconds)
            out[eom.method, spatial] = eom
    return out


# -- the two methods, one result ------------------------------------------------------------------


@pytest.mark.parametrize("spatial", [False, True], ids=["planar", "spatial"])
def test_newton_euler_equals_lagrange_euler(derived, spatial):
    ne, le = derived["newton-euler", spatial], derived["lagrange-euler", spatial]
    dD, dn = ne.difference(le)
    assert dD.is_zero_matrix and dn.is_zero_matrix
    assert ne.equals(le) and le.equals(ne)


@pytest.mark.parametrize("spatial", [False, True], ids=["planar", "spatial"])
def test_equals_detects_any_changed_term(derived, spatial):
    # A proof of zero difference, not a spot check: a change of one coefficient is caught,
    # even one that vanishes at many sample points (x_bc y_bc r^2 is 0 whenever C is on an axis).
    ne = derived["newton-euler", spatial]
    x, y = ne.symbol("x_bc"), ne.symbol("y_bc")
    wrong_n = ne.n + sp.Matrix([x * y * ne.symbol("r") ** 2] + [0] * (len(ne.velocity) - 1))
    wrong_D = ne.D + sp.diag(*([0] * (len(ne.velocity) - 1) + [x * y]))
    assert not ne.equals(EquationsOfMotion(ne.D, wrong_n, ne.symbols, ne.method, ne.spatial))
    assert not ne.equals(EquationsOfMotion(wrong_D, ne.n, ne.symbols, ne.method, ne.spatial))
    assert not derived["newton-euler", False].equals(derived["newton-euler", True])


def test_simplify_keeps_the_equations(derived):
    for eom in derived.values():
        assert eom.simplify().equals(eom)


# -- the planar result is the reference sheet's, term by term ------------------------------------

SHEET_D = sp.Matrix([[m, 0, -m * y_bc], [0, m, m * x_bc], [-m * y_bc, m * x_bc, I_cz + m * (x_bc**2 + y_bc**2)]])
SHEET_N = sp.Matrix([-m * r * (v + x_bc * r), m * r * (u - y_bc * r), m * r * (x_bc * u + y_bc * v)])


@pytest.mark.parametrize("method", ["newton-euler", "lagrange-euler"])
def test_planar_matrices_match_the_reference_sheet(derived, method):
    eom = derived[method, False]
    assert eom.velocity == (u, v, r) and eom.parameters == (m, I_cz, x_bc, y_bc)
    for i in range(3):
        assert sp.expand(eom.n[i] - SHEET_N[i]) == 0, f"n[{i}]"
        for j in range(3):
            assert sp.expand(eom.D[i, j] - SHEET_D[i, j]) == 0, f"D[{i},{j}]"


def test_planar_equations_match_the_sheet_and_not_the_slide_typo(derived):
    F_x, F_y, M_z = derived["newton-euler", False].equations()
    a_cx = u_dot - v * r - x_bc * r**2 - y_bc * r_dot
    a_cy = v_dot + u * r - y_bc * r**2 + x_bc * r_dot
    assert sp.expand(F_x - m * a_cx) == 0
    assert sp.expand(F_y - m * a_cy) == 0
    assert sp.expand(M_z - (I_cz * r_dot + m * (x_bc * a_cy - y_bc * a_cx))) == 0
    common = m * (x_bc * (v_dot + u * r) - y_bc * (u_dot - v * r))
    corrected = I_cz * r_dot + common + m * r_dot * (x_bc**2 + y_bc**2)
    slide_typo = I_cz * r_dot + common + m * r * (x_bc**2 + y_bc**2)
    assert sp.expand(M_z - corrected) == 0
    assert sp.expand(M_z - slide_typo) != 0


def test_centroid_at_body_origin_gives_the_lectures_simplified_equations(derived):
    for method in ("newton-euler", "lagrange-euler"):
        eom = derived[method, False].centroid_at_body_origin()
        assert eom.parameters == (m, I_cz)
        F_x, F_y, M_z = eom.equations()
        assert sp.expand(F_x - m * (u_dot - v * r)) == 0
        assert sp.expand(F_y - m * (v_dot + u * r)) == 0
        assert sp.expand(M_z - I_cz * r_dot) == 0


def test_mass_matrix_is_symmetric_and_its_schur_complement_is_I_cz(derived):
    # D > 0 exactly when m > 0 and I_cz > 0: D_11 = m 1 and the Schur complement of it is I_cz.
    D = derived["newton-euler", False].D
    assert D.is_symmetric()
    schur = D[2, 2] - (D[2, :2] * D[:2, :2].inv() * D[:2, 2])[0, 0]
    assert sp.simplify(schur - I_cz) == 0
    Ds = derived["newton-euler", True].D
    assert Ds.is_symmetric()
    # The 6-DOF Schur complement is the centroidal tensor I_C (what SpatialRigidBody's solve inverts).
    S = Ds[3:, 3:] - Ds[3:, :3] * Ds[:3, :3].inv() * Ds[:3, 3:]
    assert (S - centroidal_inertia(spatial_symbols())).applyfunc(sp.simplify).is_zero_matrix


# -- the power principle --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "key",
    [("newton-euler", False), ("lagrange-euler", False), ("newton-euler", True), ("lagrange-euler", True)],
    ids=["NE-planar", "LE-planar", "NE-spatial", "LE-spatial"],
)
def test_n_does_no_work(derived, key):
    eom = derived[key]
    assert eom.power_of_n() == 0
    # The check can fail: the slide's typo (m r instead of m r_dot in M_z) would put work into n.
    typo = eom.n + sp.Matrix([0] * (len(eom.velocity) - 1) + [m * r * (x_bc**2 + y_bc**2)])
    assert EquationsOfMotion(eom.D, typo, eom.symbols, eom.method, eom.spatial).power_of_n() != 0


def test_kinetic_energy_of_lagrange_is_half_xi_D_xi(derived):
    for spatial in (False, True):
        le = derived["lagrange-euler", spatial]
        T_step = next(s for s in le.steps if s.name == "kinetic energy").rhs
        if not spatial:
            # T in inertial coordinates; with eta_dot = J(psi) xi it is 1/2 xi^T D xi.
            psi, x_dot, y_dot, psi_dot = (next(s for s in T_step.free_symbols if s.name == n) for n in ("psi", "x_dot", "y_dot", "psi_dot"))
            c, s = sp.cos(psi), sp.sin(psi)
            T_step = trig_reduce(T_step.subs({x_dot: c * u - s * v, y_dot: s * u + c * v, psi_dot: r}), [psi])
        assert sp.expand(T_step - le.kinetic_energy()) == 0


# -- the 6-DOF model restricts to the planar one --------------------------------------------------


@pytest.mark.parametrize("method", ["newton-euler", "lagrange-euler"])
def test_planar_restriction_of_the_spatial_model(derived, method):
    planar = derived[method, True].planar()
    assert planar.velocity == (u, v, r) and not planar.spatial
    assert planar.equals(derived["newton-euler", False])
    assert planar.equals(derived["lagrange-euler", False])


def test_spatial_special_case_centroid_at_origin(derived):
    eom = derived["newton-euler", True].centroid_at_body_origin()
    assert {"x_bc", "y_bc", "z_bc"}.isdisjoint(s.name for s in eom.parameters)
    # Newton's equation alone: F = m (a_B + omega x v_B); Euler's: I_C alpha + omega x I_C omega.
    Fx = eom.equations()[0]
    q, w = eom.symbol("q"), eom.symbol("w")
    assert sp.expand(Fx - m * (u_dot + q * w - r * v)) == 0
    # substitution and restriction commute
    planar = eom.planar()
    assert planar.parameters == (m, I_cz)
    assert planar.equals(derived["lagrange-euler", False].centroid_at_body_origin())


# -- the steps carry the lecture's names ----------------------------------------------------------

LECTURE_STEPS = [
    "position of C",
    "velocity of C",
    "velocity of C in B",
    "acceleration of C in B",
    "slip acceleration",
    "tangential acceleration",
    "Coriolis acceleration",
    "centripetal acceleration",
    "Newton's equation",
    "Euler's axiom",
    "equations of motion",
]


@pytest.mark.parametrize("spatial", [False, True], ids=["planar", "spatial"])
def test_newton_euler_steps_follow_the_lecture(derived, spatial):
    eom = derived["newton-euler", spatial]
    names = [s.name for s in eom.steps]
    positions = [names.index(n) for n in LECTURE_STEPS]
    assert positions == sorted(positions)
    step = {s.name: s.rhs for s in eom.steps}
    parts = sum((sp.Matrix(step[f"{k} acceleration"]) for k in ("slip", "tangential", "Coriolis", "centripetal")), sp.zeros(3, 1))
    assert (parts - sp.Matrix(step["acceleration of C in B"])).applyfunc(sp.expand).is_zero_matrix
    if not spatial:
        assert list(step["tangential acceleration"]) == [-r_dot * y_bc, r_dot * x_bc, 0]
        assert list(step["Coriolis acceleration"]) == [-r * v, r * u, 0]
        assert list(step["centripetal acceleration"]) == [-(r**2) * x_bc, -(r**2) * y_bc, 0]


def test_lagrange_steps(derived):
    for spatial in (False, True):
        names = [s.name for s in derived["lagrange-euler", spatial].steps]
        for n in ("kinetic energy", "generalized forces", "Lagrange's equations", "equations of motion"):
            assert n in names
    K = next(s for s in derived["lagrange-euler", True].steps if s.name.startswith("Lagrange's equations in body")).rhs
    nu = spatial_symbols().velocity
    v, w = nu[:3], nu[3:]
    kirchhoff = sp.Matrix(sp.BlockMatrix([[skew(w), sp.zeros(3)], [skew(v), skew(w)]]))
    assert sp.Matrix(K) == kirchhoff


def test_subs_rejects_non_parameters(derived):
    with pytest.raises(ValueError, match="u"):
        derived["newton-euler", False].subs({"u": 0})
    with pytest.raises(ValueError, match="no symbol"):
        derived["newton-euler", False].subs({"z_bc": 0})


# -- renderings -----------------------------------------------------------------------------------


def test_text_shows_the_lecture_form(derived):
    text = derived["newton-euler", False].simplify().text(steps=True)
    assert "n(xi) = [-m*r*(r*x_bc + v), m*r*(-r*y_bc + u), m*r*(u*x_bc + v*y_bc)]" in text
    assert "I_cz + m*(x_bc**2 + y_bc**2)" in text
    for name in LECTURE_STEPS:
        assert f". {name}:" in text


@pytest.mark.parametrize(
    "key",
    [("newton-euler", False), ("lagrange-euler", False), ("newton-euler", True), ("lagrange-euler", True)],
    ids=["NE-planar", "LE-planar", "NE-spatial", "LE-spatial"],
)
def test_latex_compiles(derived, key, assert_latex_compiles):
    eom = derived[key].simplify()
    tex = eom.latex(steps=True)
    assert r"\dot{u}" in tex or r"\dot{r}" in tex
    assert_latex_compiles(tex)


# -- code generation ------------------------------------------------------------------------------


def _random_planar(rng, shape):
    return (rng.uniform(0.5, 5, shape), rng.uniform(0.1, 2, shape), rng.normal(size=shape + (2,)), rng.normal(size=shape + (3,)))


@pytest.mark.parametrize("method", ["newton-euler", "lagrange-euler"])
def test_generated_planar_code_equals_RigidBody(derived, method):
    rng = np.random.default_rng(1)
    mass, inertia, centroid, xi = _random_planar(rng, (200,))
    f = derived[method, False].to_numpy()
    D, n = f(mass, inertia, centroid[:, 0], centroid[:, 1], xi[:, 0], xi[:, 1], xi[:, 2])
    body = RigidBody(mass, inertia, centroid)
    np.testing.assert_allclose(D, body.inertia_matrix(), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(n, body.nonlinear_forces(xi), rtol=1e-12, atol=1e-12)


def _random_inertia(rng, shape):
    # Physical tensors: I_C = tr(Sigma) 1 - Sigma for a random second-moment matrix Sigma > 0.
    B = rng.normal(size=shape + (3, 3))
    sigma = B @ np.swapaxes(B, -1, -2) + 0.05 * np.eye(3)
    return np.trace(sigma, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) - sigma


@pytest.mark.parametrize("method", ["newton-euler", "lagrange-euler"])
def test_generated_spatial_code_equals_SpatialRigidBody(derived, method):
    rng = np.random.default_rng(2)
    N = 200
    mass, I = rng.uniform(0.5, 5, N), _random_inertia(rng, (N,))
    P, nu = rng.normal(size=(N, 3)), rng.normal(size=(N, 6))
    f = derived[method, True].to_numpy()
    args = (mass, I[:, 0, 0], I[:, 1, 1], I[:, 2, 2], I[:, 0, 1], I[:, 0, 2], I[:, 1, 2], *P.T, *nu.T)
    assert f.parameters == ("m", "I_cx", "I_cy", "I_cz", "I_cxy", "I_cxz", "I_cyz", "x_bc", "y_bc", "z_bc")
    D, n = f(*args)
    body = SpatialRigidBody(mass, I, P)
    scale = np.max(np.abs(body.mass_matrix()))
    np.testing.assert_allclose(D, body.mass_matrix(), rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(n, body.nonlinear_forces(nu), rtol=1e-12, atol=1e-12 * np.max(np.abs(n)))


def test_generated_code_broadcasts_and_is_inspectable(derived):
    f = derived["newton-euler", False].to_numpy("eom")
    D, n = f(2.0, 0.5, 0.1, -0.2, np.zeros((4, 1)), np.ones((1, 5)), 0.3)
    assert D.shape == (4, 5, 3, 3) and n.shape == (4, 5, 3)
    D0, n0 = f(2.0, 0.5, 0.1, -0.2, 0.0, 1.0, 0.3)
    assert D0.shape == (3, 3) and np.array_equal(D[2, 3], D0) and np.array_equal(n[2, 3], n0)
    assert inspect.getsource(f) == f.source and f.source.startswith("def eom(m, I_cz, x_bc, y_bc, u, v, r):")
    with pytest.raises(ValueError, match="identifier"):
        derived["newton-euler", False].to_python("not valid")


def test_generated_code_of_a_special_case(derived):
    f = derived["lagrange-euler", False].centroid_at_body_origin().to_numpy()
    assert f.parameters == ("m", "I_cz")
    D, n = f(2.0, 0.5, 1.0, 2.0, 3.0)
    body = RigidBody(2.0, 0.5, (0.0, 0.0))
    np.testing.assert_array_equal(D, body.inertia_matrix())
    np.testing.assert_allclose(n, body.nonlinear_forces([1.0, 2.0, 3.0]), rtol=1e-15)


# -- tools ----------------------------------------------------------------------------------------


def test_trig_reduce_is_exact():
    a, b = sp.symbols("a b", real=True)
    assert trig_reduce(sp.cos(a) ** 4 - sp.sin(a) ** 4 - sp.cos(a) ** 2 + sp.sin(a) ** 2, [a]) == 0
    assert trig_reduce(sp.cos(a) ** 2 * sp.cos(b) + sp.sin(a) ** 2 * sp.cos(b), [a, b]) == sp.cos(b)
    assert trig_reduce(sp.sin(a) / sp.cos(a) * sp.cos(a) ** 3 + sp.sin(a) ** 3, [a]) == sp.sin(a)
    assert trig_reduce(sp.cos(a) - 1, [a]) != 0

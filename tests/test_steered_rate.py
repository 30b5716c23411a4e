"""The scalar rate of a steered / castored WheeledRobot (wmrdyn.wheeled.steered_dynamics) against the
library's batched NumPy KKT solve ``WheeledRobot._accelerations`` (its pseudo-inverse over all rows).

(a) NumPy mode: tuples of arrays over a batch of random admissible states;
(b) Numba mode: the same functions compiled with numba.njit, state by state;
(c) aux_rate: the steering states' rates are the steering inputs, the castors' are ``_castor_rates``.
"""

from __future__ import annotations

import numpy as np
import pytest

import wmrdyn
from wmrdyn import CastorWheel, FixedWheel, RigidBody, SteerableWheel, WheeledRobot
from wmrdyn.engine import protocol
from wmrdyn.wheeled import steered_dynamics as sd

TOL = 1e-12
N_STATES = 7
CHASSIS = RigidBody(mass=14.0, inertia=0.9, centroid=(0.12, -0.04))
W = dict(mass=0.8, spin_inertia=0.012, yaw_inertia=0.007)


def _robots() -> dict:
    body5 = RigidBody(
        mass=np.array([8.0, 12.0, 20.0, 30.0, 45.0]),
        inertia=np.array([0.4, 0.7, 1.5, 2.5, 4.0]),
        centroid=np.array([[0.3, 0.0], [0.25, 0.03], [0.4, -0.05], [0.1, 0.02], [0.55, 0.0]]),
    )
    car = dict(wheel_mass=1.5, wheel_spin_inertia=0.03, wheel_yaw_inertia=0.02)
    return {
        "car-like": wmrdyn.CarLike(CHASSIS, 0.15, 0.9, 0.35, **car),
        "tricycle": WheeledRobot(
            CHASSIS,
            [
                FixedWheel((0.0, 0.22), 0.0, 0.1, driven=False, **W),
                FixedWheel((0.0, -0.22), 0.0, 0.1, driven=False, **W),
                SteerableWheel((0.6, 0.0), 0.0, 0.12, **W),
            ],
        ),
        "two-steer": WheeledRobot(
            CHASSIS,
            [
                SteerableWheel((0.3, 0.05), 0.1, 0.08, **W),
                SteerableWheel((-0.3, -0.05), -0.2, 0.09, **W),
            ],
        ),
        "two-steer-castor": WheeledRobot(
            CHASSIS,
            [
                SteerableWheel((0.3, 0.05), 0.1, 0.08, **W),
                SteerableWheel((-0.3, -0.05), -0.2, 0.09, driven=False, **W),
                CastorWheel((0.0, 0.25), 0.0, 0.03, 0.03),
            ],
        ),
        "castor-drive": WheeledRobot(
            CHASSIS,
            [
                FixedWheel((0.02, 0.2), 0.0, 0.07, **W),
                FixedWheel((0.02, -0.2), 0.0, 0.07, **W),
                CastorWheel((-0.25, 0.01), 0.3, 0.03, 0.04),
            ],
        ),
        "car-like-batch": wmrdyn.CarLike(body5, 0.15, 0.9, 0.35, **car),
    }


ROBOTS = _robots()
NAMES = tuple(ROBOTS)


def _case(name: str, seed: int = 0):
    """A robot, its Z and P, and a batch of random admissible states with the reference results."""
    robot = ROBOTS[name]
    rng = np.random.default_rng(seed + 17 * NAMES.index(name))
    n = robot.body.mass.size if robot.body.mass.ndim else N_STATES
    k, nc, ni = robot.steering_size, robot.n_castors, robot.n_inputs
    s = rng.uniform(-0.9, 0.9, (n, k))
    S = robot.mobility_matrix(s if k else None)  # xi = Sigma(s) z: admissible
    xi = (S @ rng.normal(size=(n, S.shape[-1], 1)))[..., 0]
    xi = xi * rng.uniform(0.5, 3.0, (n, 1))
    eta = rng.normal(size=(n, 3)) * np.array([5.0, 5.0, 3.0])
    cast = rng.uniform(-np.pi, np.pi, (n, nc))
    w = rng.normal(size=(n, ni)) * 3.0
    tau = rng.normal(size=(n, 3)) * 4.0
    s_dot = rng.normal(size=(n, k)) * 1.5
    s_ddot = rng.normal(size=(n, k)) * 4.0
    xi_dot = robot._accelerations(xi, w, s, s_dot, tau, s_ddot)[0]
    castor_rates = robot._castor_rates(xi, cast)
    y = np.concatenate([eta, xi, s, cast], axis=1)
    u = np.concatenate([w, tau, s_dot], axis=1)
    du = np.concatenate([rng.normal(size=(n, ni + 3)), s_ddot], axis=1)  # only the steering part is read
    c, sn = np.cos(eta[:, 2]), np.sin(eta[:, 2])
    eta_dot = np.stack([c * xi[:, 0] - sn * xi[:, 1], sn * xi[:, 0] + c * xi[:, 1], xi[:, 2]], axis=-1)
    return dict(robot=robot, Z=sd.layout(robot), P=sd.parameters(robot), y=y, u=u, du=du,
                ref=np.concatenate([eta_dot, xi_dot], axis=1),
                aux=np.concatenate([s_dot, castor_rates], axis=1))  # fmt: skip


def _rel_err(got, ref):
    """max |got - ref| relative to the size of each state's reference (eta_dot and xi_dot apart)."""
    got, ref = np.atleast_2d(got), np.atleast_2d(ref)
    err = 0.0
    for part in (slice(0, 3), slice(3, 6)):
        scale = np.maximum(np.max(np.abs(ref[:, part]), axis=1, keepdims=True), 1e-300)
        err = max(err, float(np.max(np.abs(got[:, part] - ref[:, part]) / scale)))
    return err


# -- the layout ----------------------------------------------------------------------------------------


def test_layout_and_parameters():
    car = ROBOTS["car-like"]
    Z = sd.layout(car)
    assert Z[:8] == (2, 1, 0, 4, 2, 1, 2, 4)  # n_in, k, nc, n_h, rows kept, Ackermann, steerable wheels, rows of A
    assert all(type(z) is int for z in Z)
    # one rear row (the two are the same row) and one front row of the four
    assert sd.kept_rows(car) == (0, 2)
    assert sd.parameters(car).shape == (1, 4 + 2 + 2 + 8 * 4 + 4 * 4)
    assert sd.parameters(ROBOTS["car-like-batch"]).shape == (5, 56)
    assert sd.kept_rows(ROBOTS["tricycle"]) == (0, 2)
    assert sd.kept_rows(ROBOTS["two-steer"]) == (0, 1)
    assert sd.kept_rows(ROBOTS["castor-drive"]) == (0,)
    for name, robot in ROBOTS.items():  # the kept rows have the rank of A
        assert len(sd.kept_rows(robot)) == 3 - robot.degree_of_mobility, name


def test_other_linkage_is_not_implemented():
    class Twin:  # one state turning two wheels the same way, written in NumPy
        size, n_wheels = 1, 2

        def angles(self, s):
            return np.repeat(np.asarray(s, float)[..., :1], 2, axis=-1)

        def jacobian(self, s):
            return np.ones(np.shape(s)[:-1] + (2, 1))

    robot = WheeledRobot(CHASSIS, [SteerableWheel((0.4, 0.2), 0.0, 0.1), SteerableWheel((0.4, -0.2), 0.0, 0.1)], linkage=Twin())
    with pytest.raises(NotImplementedError, match="linkage"):
        sd.layout(robot)
    with pytest.raises(NotImplementedError, match="linkage"):
        sd.parameters(robot)


# -- (a) NumPy mode --------------------------------------------------------------------------------------


def _numpy_rate(case):
    Z, P = case["Z"], tuple(case["P"].T)
    y, u, du = tuple(case["y"].T), tuple(case["u"].T), tuple(case["du"].T)
    c, s = np.cos(y[2]), np.sin(y[2])
    core = np.stack(np.broadcast_arrays(*sd.rate(Z, P, y, u, du, c, s)), axis=-1)
    aux = [np.broadcast_to(sd.aux_rate(Z, P, y, u, du, c, s, i), y[0].shape) for i in range(6, len(y))]
    return core, np.stack(aux, axis=-1) if aux else np.zeros((y[0].size, 0))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_numpy_mode_equals_kkt(name, seed):
    case = _case(name, seed)
    core, aux = _numpy_rate(case)
    assert core.shape == case["ref"].shape
    assert _rel_err(core, case["ref"]) < TOL
    # (c) aux_rate: the steering inputs, then the castors' own rates
    assert aux.shape == case["aux"].shape
    assert np.allclose(aux, case["aux"], rtol=TOL, atol=TOL * max(1.0, np.max(np.abs(case["aux"]), initial=0.0)))


def test_steering_reaction_and_hdot_are_in_the_rate():
    """The car's rate moves with s_ddot and s_dot (the yaw reaction and the Ackermann Hessian)."""
    case = _case("car-like")
    base, _ = _numpy_rate(case)
    column = case["robot"].n_inputs + 3  # s_dot (in u) and s_ddot (in du) of the one steering state
    for key in ("u", "du"):
        if True:
            bumped = dict(case)
            bumped[key] = case[key].copy()
            bumped[key][:, column] += 1.0
            other, _ = _numpy_rate(bumped)
            assert np.max(np.abs(other[:, 3:] - base[:, 3:])) > 1e-6, key


# -- (b) Numba mode ----------------------------------------------------------------------------------------

_JITTED = {}


def _jitted(Z, n_p, n_y, n_u):
    """A numba.njit wrapper that builds the tuples of literal length from 1-D arrays, around the layout's
    specialized ``rate`` and ``aux_rate``: what the kernels compile (the generic :func:`sd.rate` runs on
    NumPy only, and ``test_the_rate_specialized_to_a_layout_gives_the_same_numbers`` holds the two to the
    bit there)."""
    key = (Z, n_p, n_y, n_u)
    if key not in _JITTED:
        numba = pytest.importorskip("numba")
        if not protocol.HAVE_NUMBA:
            pytest.skip("Numba is disabled (WMRDYN_DISABLE_NUMBA)")
        from numba.np.unsafe.ndarray import to_fixed_tuple

        module = sd.specialized(Z)
        rate, aux_rate = module.rate, module.aux_rate

        @numba.njit(cache=False)
        def call(p, yv, uv, duv):
            P = to_fixed_tuple(p, n_p)
            y = to_fixed_tuple(yv, n_y)
            u = to_fixed_tuple(uv, n_u)
            du = to_fixed_tuple(duv, n_u)
            c, s = np.cos(y[2]), np.sin(y[2])
            core = rate(Z, P, y, u, du, c, s)
            out = np.empty(n_y)
            for i in range(6):
                out[i] = core[i]
            for i in range(6, n_y):
                out[i] = aux_rate(Z, P, y, u, du, c, s, i)
            return out

        _JITTED[key] = call
    return _JITTED[key]


@pytest.mark.parametrize("name", NAMES)
def test_numba_mode_equals_kkt(name):
    case = _case(name, seed=5)
    P, y, u, du = case["P"], case["y"], case["u"], case["du"]
    call = _jitted(case["Z"], P.shape[1], y.shape[1], u.shape[1])
    numpy_core, numpy_aux = _numpy_rate(case)
    for j in range(y.shape[0]):
        out = call(np.ascontiguousarray(P[j if P.shape[0] > 1 else 0]), y[j].copy(), u[j].copy(), du[j].copy())
        assert _rel_err(out[:6], case["ref"][j]) < TOL
        assert _rel_err(out[:6], numpy_core[j]) < TOL
        aux_ref = case["aux"][j]
        assert np.allclose(out[6:], aux_ref, rtol=TOL, atol=TOL * max(1.0, np.max(np.abs(aux_ref), initial=0.0)))


def _rate_of(case, y):
    P = tuple(case["P"][:, j] for j in range(case["P"].shape[1]))
    out = sd.rate(case["Z"], P, tuple(y.T), tuple(case["u"].T), tuple(case["du"].T), np.cos(y[:, 2]), np.sin(y[:, 2]))
    return np.stack(np.broadcast_arrays(*out), axis=-1)


@pytest.mark.parametrize("name", ["car-like", "tricycle", "two-steer", "castor-drive"])
@pytest.mark.parametrize("drift", [1e-8, 1e-4])
def test_off_the_constraints_the_rate_is_still_the_pseudo_inverse(name, drift):
    """A state that breaks A xi = 0 (as the constraint drift of an integration does) gets the
    pseudo-inverse's least-norm answer, as the robot's own KKT solve gives it."""
    case = _case(name, seed=3)
    robot, y = case["robot"], case["y"].copy()
    rng = np.random.default_rng(5)
    y[:, 3:6] += drift * rng.normal(size=(y.shape[0], 3))
    k, ni = robot.steering_size, robot.n_inputs
    u, du = case["u"], case["du"]
    xi_dot = robot._accelerations(y[:, 3:6], u[:, :ni], y[:, 6 : 6 + k], u[:, ni + 3 :], u[:, ni : ni + 3], du[:, ni + 3 :])[0]
    assert _rel_err(_rate_of(case, y), np.concatenate([_rate_of(case, y)[:, :3], xi_dot], axis=1)) < 1e-11


@pytest.mark.parametrize("scale", [1e-300, 1e-150, 1e150])
def test_a_tiny_or_huge_robot_gets_finite_accelerations(scale):
    """D_w is inverted after scaling by 1 / D_00: a robot of 1e-300 kg still gets the KKT's answer."""
    body = RigidBody(14.0 * scale, 0.9 * scale, (0.12, -0.04))
    robot = wmrdyn.CarLike(body, 0.15, 0.9, 0.35, wheel_mass=1.5 * scale, wheel_spin_inertia=0.03 * scale, wheel_yaw_inertia=0.02 * scale)
    # the car-like case's states: the scaled robot has the same geometry, so they are admissible
    case = _case("car-like", seed=1) | dict(robot=robot, Z=sd.layout(robot), P=sd.parameters(robot))
    got = _rate_of(case, case["y"])
    assert np.all(np.isfinite(got))
    ni = robot.n_inputs
    y, du = case["y"], case["du"]
    u = case["u"].copy()
    u[:, : ni + 3] *= scale  # the forces scale with the robot, the steering rates do not
    case["u"] = u
    got = _rate_of(case, y)
    ref = robot._accelerations(y[:, 3:6], u[:, :ni], y[:, 6:7], u[:, ni + 3 :], u[:, ni : ni + 3], du[:, ni + 3 :])[0]
    assert np.all(np.isfinite(got)) and _rel_err(got, np.concatenate([got[:, :3], ref], axis=1)) < 1e-11


@pytest.mark.parametrize("name", NAMES)
def test_the_rate_specialized_to_a_layout_gives_the_same_numbers(name):
    """``specialized(Z).rate``, the generic rate written out for one layout (what the kernels run), does the
    same operations in the same order: the same numbers to the bit, on and off the constraints."""
    case = _case(name, seed=2)
    fast = sd.specialized(case["Z"]).rate
    P = tuple(case["P"][:, j] for j in range(case["P"].shape[1]))
    y = case["y"] + np.concatenate(
        [
            np.zeros((case["y"].shape[0], 3)),
            1e-3 * np.ones((case["y"].shape[0], 3)),
            np.zeros((case["y"].shape[0], case["y"].shape[1] - 6)),
        ],
        axis=1,
    )
    args = (tuple(y.T), tuple(case["u"].T), tuple(case["du"].T), np.cos(y[:, 2]), np.sin(y[:, 2]))
    for a, b in zip(sd.rate(case["Z"], P, *args), fast(case["Z"], P, *args)):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", NAMES)
def test_the_records_of_a_layout_match_the_numpy_kkt_solve(name):
    """``specialized(Z).records`` (what a steered robot's samples record, from the rate's own solve)
    against the robot's batched NumPy solve: B w + tau, the kinetic energy (``_energy``, steered
    wheels' yaw included), the least-norm multipliers of every row (``_accelerations``' pseudo-inverse),
    the steering torques I_yaw (r_dot + beta_ddot) and the wheel rates (``_rates``) but the castors';
    on the constraints and 1e-3 off them."""
    case = _case(name, seed=3)
    robot, Z = case["robot"], case["Z"]
    k, ni = robot.steering_size, robot.n_inputs
    P = tuple(case["P"][:, j] for j in range(case["P"].shape[1]))
    for off in (0.0, 1e-3):
        y = case["y"].copy()
        y[:, 3:6] += off
        u, du = case["u"], case["du"]
        xi, s, w, tau, s_dot, s_ddot = y[:, 3:6], y[:, 6 : 6 + k], u[:, :ni], u[:, ni : ni + 3], u[:, ni + 3 :], du[:, ni + 3 :]
        got = sd.specialized(Z).records(Z, P, tuple(y.T), tuple(u.T), tuple(du.T))
        got = np.stack(np.broadcast_arrays(*got), axis=-1)
        T = robot._terms(s)
        applied = np.einsum("...ki,...k->...i", T.H[..., robot._driven_rows, :], w) + tau
        energy = robot._energy(xi, s if k else None, s_dot if k else None)
        xi_dot, lam = robot._accelerations(xi, w, s, s_dot, tau, s_ddot)
        torques = robot._steering_torques(xi_dot, s, s_dot, s_ddot) if k else np.zeros((len(y), 0))
        cast = y[:, 6 + k :]
        rates = robot._rates(xi, s if k else None, cast if cast.shape[1] else None)[:, list(robot._inertial)]
        ref = np.concatenate([applied, energy[:, None], lam if len(sd.kept_rows(robot)) else lam[:, :0], torques, rates], axis=1)
        assert got.shape == ref.shape
        scale = np.maximum(np.abs(ref), np.max(np.abs(ref), axis=1, keepdims=True) * 1e-3)
        assert np.max(np.abs(got - ref) / scale) < 1e-10, (name, off)

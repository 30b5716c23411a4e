"""``wmrdyn derive``: prints D and n, the steps, LaTeX that compiles, Python that runs; ``both`` proves agreement."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from wmrdyn import RigidBody
from wmrdyn.io.cli import main


def run(capsys, *argv):
    code = main(["derive", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_default_prints_the_planar_newton_euler_matrices(capsys):
    code, out, err = run(capsys)
    assert code == 0 and err == ""
    assert out.startswith("Newton-Euler, planar: D xi_dot + n(xi) = tau")
    assert "D = [[m, 0, -m*y_bc], [0, m, m*x_bc], [-m*y_bc, m*x_bc, I_cz + m*(x_bc**2 + y_bc**2)]]" in out
    assert "n(xi) = [-m*r*(r*x_bc + v), m*r*(-r*y_bc + u), m*r*(u*x_bc + v*y_bc)]" in out


@pytest.mark.parametrize("spatial", [[], ["--spatial"]], ids=["planar", "spatial"])
def test_both_reports_agreement(capsys, spatial):
    code, out, _ = run(capsys, "--method", "both", *spatial)
    assert code == 0
    assert "Newton-Euler" in out and "Lagrange-Euler" in out
    assert out.rstrip().endswith("Newton-Euler and Lagrange-Euler agree: D and n are identical (their difference expands to zero)")


def test_both_exits_1_when_the_derivations_disagree(capsys, monkeypatch):
    import wmrdyn.symbolic as symbolic

    real = symbolic.lagrange_euler

    def broken(spatial=False):
        eom = real(spatial=spatial)
        return replace(eom, n=eom.n + eom.n.applyfunc(lambda e: e * 0 + eom.symbol("r") ** 2))

    monkeypatch.setattr(symbolic, "lagrange_euler", broken)
    code, out, _ = run(capsys, "--method", "both")
    assert code == 1
    assert "DISAGREE" in out and "n_NE - n_LE" in out


def test_steps_are_printed_with_the_lecture_names(capsys):
    code, out, _ = run(capsys, "--steps")
    assert code == 0
    names = [
        "position of C",
        "velocity of C in B",
        "acceleration of C in B",
        "slip acceleration",
        "tangential acceleration",
        "Coriolis acceleration",
        "centripetal acceleration",
        "Newton's equation",
        "Euler's axiom",
    ]
    positions = [out.index(f". {n}:") for n in names]
    assert positions == sorted(positions)
    code, out, _ = run(capsys, "--method", "lagrange-euler", "--steps")
    assert "kinetic energy: T =" in out and "generalized forces: Q =" in out


@pytest.mark.parametrize("argv", [["--method", "both", "--steps"], ["--spatial", "--method", "both"]], ids=["planar-steps", "spatial"])
def test_latex_output_compiles(capsys, argv, assert_latex_compiles):
    code, out, _ = run(capsys, "--format", "latex", *argv)
    assert code == 0
    assert out.count(r"\begin{align*}") == 2
    assert out.rstrip().endswith("% Newton-Euler and Lagrange-Euler agree: D and n are identical (their difference expands to zero)")
    assert_latex_compiles(out)


def test_python_output_is_a_module_whose_functions_equal_RigidBody(capsys):
    code, out, _ = run(capsys, "--format", "python", "--method", "both", "--steps")
    assert code == 0
    namespace = {}
    exec(compile(out, "<derive>", "exec"), namespace)
    rng = np.random.default_rng(0)
    m, I, P, xi = rng.uniform(1, 3, 10), rng.uniform(0.1, 1, 10), rng.normal(size=(10, 2)), rng.normal(size=(10, 3))
    body = RigidBody(m, I, P)
    for name in ("newton_euler_planar", "lagrange_euler_planar"):
        D, n = namespace[name](m, I, P[:, 0], P[:, 1], *xi.T)
        np.testing.assert_allclose(D, body.inertia_matrix(), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(n, body.nonlinear_forces(xi), rtol=1e-12, atol=1e-12)


def test_bad_option_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["derive", "--method", "hamilton"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_as_a_subprocess_and_import_wmrdyn_stays_free_of_sympy():
    res = subprocess.run(
        [sys.executable, "-m", "wmrdyn", "derive", "--spatial", "--method", "both"], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    assert "agree" in res.stdout.splitlines()[-1]
    probe = "import sys, wmrdyn, wmrdyn.io.cli; print('sympy' in sys.modules)"
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert res.stdout.strip() == "False", res.stderr

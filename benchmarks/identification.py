"""A robot's parameters recovered from noisy logs: the numbers and figures of docs/identification.md.

    python benchmarks/identification.py              # 1000 noisy logs: prints the tables, writes the figures
    python benchmarks/identification.py --logs 100   # fewer (the test's size)

The log: a RigidBody(m = 12 kg, I_cz = 0.4 kg m^2, centroid (0.08, -0.03) m) for 20 s under a multisine
on F_x, F_y, M_z (amplitudes 10 N, 10 N, 0.6 N m, F_x offset 3 N; wmrdyn.identification.multisine),
RK4 at 1 ms, sampled at 100 Hz. One clean trajectory; each noisy log adds white noise of 1e-3 (m/s,
m/s, rad/s) to every velocity sample, and only the noise differs. For each log, identify() with its
default window (0.25 s, order 5), and the alternatives the docs compare: the naive covariance
sigma^2 (Y^T Y)^-1, Newey-West with a Bartlett kernel (lag 2 windows) and with a truncated kernel (lag
window - 1), and least squares without the errors-in-variables correction. Then the same for other
windows, and for larger noise and shorter windows. Writes docs/figures/identification_fit.png (the fit of one log, as ``wmrdyn identify --plot``
draws it) and docs/figures/identification_coverage.png (the estimates of the centroid with their 95 %
ellipses, and the standardized errors against a unit normal).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
import warnings
from pathlib import Path

import numpy as np

import wmrdyn
from wmrdyn.identification import IdentificationWarning, identify, inertial_parameters, multisine, regressor

ROOT = Path(__file__).resolve().parents[1]
BODY = wmrdyn.RigidBody(12.0, 0.4, (0.08, -0.03))
SIGMA = 1e-3
NAMES = ("mass", "x_bc", "y_bc", "inertia", "inertia_about_body")
WORDS = {"mass": "m", "x_bc": "x_bc", "y_bc": "y_bc", "inertia": "I_cz", "inertia_about_body": "I_bz"}
THETA = ("m", "m x_bc", "m y_bc", "I_B")
WINDOWS = (0.07, 0.11, 0.15, 0.25, 0.31, 0.41, 0.51)
STRESS = (
    (3e-3, None, 5),
    (1e-2, None, 5),
    (3e-2, None, 5),
    (1e-2, 0.51, 5),
    (1e-1, 0.51, 5),
    (1e-2, 0.07, 5),
    (1e-2, 0.07, 3),
    (3e-2, 0.07, 3),
)  # (velocity noise, window [s] or the default, order)


def clean_log() -> wmrdyn.Trajectory:
    tau = multisine(20.0, [10.0, 10.0, 0.6], offset=[3.0, 0.0, 0.0])
    return wmrdyn.simulate(BODY, duration=20.0, dt=1e-3, save_every=10, tau=tau, velocity=(0.5, 0.0, 0.2),
                           backend="numpy", progress=False)  # fmt: skip


def truth() -> dict[str, float]:
    return {"mass": 12.0, "x_bc": 0.08, "y_bc": -0.03, "inertia": 0.4, "inertia_about_body": float(BODY.inertia_about_body)}


def hac(fit, lag: int, bartlett: bool) -> np.ndarray:
    """Newey-West: (Y^T Y)^-1 (sum_|j|<=lag w_j Gamma_j) (Y^T Y)^-1 with the scores s_k = Y_k^T r_k."""
    Y = regressor(fit.xi, fit.xi_dot)
    s = np.einsum("kra,kr->ka", Y, fit.residuals)
    A = Y.reshape(-1, 4)
    Hi = np.linalg.inv(A.T @ A)
    omega = s.T @ s
    for j in range(1, lag + 1):
        g = s[j:].T @ s[:-j]
        omega += (1 - j / (lag + 1) if bartlett else 1.0) * (g + g.T)
    return Hi @ omega @ Hi


def naive(fit) -> np.ndarray:
    A = regressor(fit.xi, fit.xi_dot).reshape(-1, 4)
    r = fit.residuals.reshape(-1)
    return r @ r / (r.size - 4) * np.linalg.inv(A.T @ A)


def run(clean, n_logs: int, window=None, alternatives=False, seed=2024, polyorder=5, sigma=SIGMA):
    rng = np.random.default_rng(seed)
    fits, alt = [], {"naive": [], "Newey-West, Bartlett": [], "Newey-West, truncated": []}
    warned = 0
    for _ in range(n_logs):
        log = dataclasses.replace(clean, velocity=clean.velocity + sigma * rng.standard_normal(clean.velocity.shape))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IdentificationWarning)
            fit = identify(log, window=window, polyorder=polyorder)
        warned += any(issubclass(w.category, IdentificationWarning) for w in caught)
        fits.append(fit)
        if alternatives:
            w = fit.window_samples
            alt["naive"].append(np.sqrt(np.diag(naive(fit))))
            alt["Newey-West, Bartlett"].append(np.sqrt(np.diag(hac(fit, 2 * w, True))))
            alt["Newey-West, truncated"].append(np.sqrt(np.abs(np.diag(hac(fit, w - 1, False)))))
    return fits, {k: np.array(v) for k, v in alt.items()}, warned


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=int, default=1000, help="noisy logs per window (default 1000)")
    parser.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures", help="where the figures go")
    args = parser.parse_args(argv)
    n = args.logs
    start = time.perf_counter()
    clean = clean_log()
    true = truth()
    theta_true = inertial_parameters(BODY)
    fits, alt, warned = run(clean, n, alternatives=True)
    seconds = time.perf_counter() - start

    est = {k: np.array([f.parameters[k] for f in fits]) for k in NAMES}
    se = {k: np.array([f.stderr[k] for f in fits]) for k in NAMES}
    err = {k: est[k] - true[k] for k in NAMES}
    print(f"## {n} noisy logs (sigma = {SIGMA:g} on u, v, r), window {fits[0].window:g} s = {fits[0].window_samples} samples, "
          f"order {fits[0].polyorder}; condition number {fits[0].condition_number:.3g}; noise share of the regressor "
          f"{np.mean([f.regressor_noise for f in fits]):.2g}; residuals over the noise model's (mean square, worst row) "
          f"{np.mean([f.misfit for f in fits]):.3f} on average; {warned} warned\n")  # fmt: skip
    centroid = np.hypot(err["x_bc"], err["y_bc"])
    print("| quantity | largest error over the logs | rms error | mean reported stderr |")
    print("| --- | --- | --- | --- |")
    print(
        f"| m | {np.max(np.abs(err['mass'])) / 12 * 100:.3f} % | {np.sqrt(np.mean(err['mass'] ** 2)) / 12 * 100:.3f} % | {se['mass'].mean() / 12 * 100:.3f} % |"
    )
    print(f"| centroid (distance) | {centroid.max() * 1e3:.3f} mm | {np.sqrt(np.mean(centroid**2)) * 1e3:.3f} mm | "
          f"x {se['x_bc'].mean() * 1e3:.3f} mm, y {se['y_bc'].mean() * 1e3:.3f} mm |")  # fmt: skip
    for k in ("inertia", "inertia_about_body"):
        print(f"| {WORDS[k]} | {np.max(np.abs(err[k])) / true[k] * 100:.3f} % | {np.sqrt(np.mean(err[k] ** 2)) / true[k] * 100:.3f} % | "
              f"{se[k].mean() / true[k] * 100:.3f} % |")  # fmt: skip
    print("\n| parameter | 95 % intervals covering the truth | mean of z = error / stderr | sd of z | bias / spread |")
    print("| --- | --- | --- | --- | --- |")
    for k in NAMES:
        z = err[k] / se[k]
        print(f"| {WORDS[k]} | {np.mean(np.abs(z) <= 1.96) * 100:.1f} % | {z.mean():+.3f} | {z.std(ddof=1):.3f} | "
              f"{err[k].mean() / est[k].std(ddof=1):+.3f} |")  # fmt: skip

    theta = np.array([f.theta for f in fits])
    spread = theta.std(axis=0, ddof=1)
    mine = np.array([np.sqrt(np.diag(f.covariance)) for f in fits])
    print("\n| covariance of theta | " + " | ".join(f"stderr / spread, {t}" for t in THETA)
          + " | scatter of the stderr from log to log (worst) | coverage (worst) |")  # fmt: skip
    print("| --- |" + " --- |" * (len(THETA) + 2))
    rows = {"identify (errors in variables, followed through the filters)": mine, **alt}
    for name, s in rows.items():
        cover = np.mean(np.abs(theta - theta_true) <= 1.96 * s, axis=0)
        scatter = np.max(s.std(axis=0) / s.mean(axis=0))
        print(
            f"| {name} | "
            + " | ".join(f"{x:.2f}" for x in s.mean(axis=0) / spread)
            + f" | {scatter * 100:.0f} % | {cover.min() * 100:.1f} % |"
        )
    plain = theta - np.array([f.bias_correction for f in fits])
    print("| least squares without the correction: bias / spread | "
          + " | ".join(f"{x:+.2f}" for x in (plain.mean(axis=0) - theta_true) / spread) + " | | "
          f"{np.min(np.mean(np.abs(plain - theta_true) <= 1.96 * mine, axis=0)) * 100:.1f} % |")  # fmt: skip

    print(f"\n## Other windows ({max(n // 4, 1)} logs each)\n")
    print("| window | samples | noise share of the regressor | second-order share of the variance | logs warned "
          "| noise-free error / spread (worst) | bias / spread (worst) | stderr / spread (m, m x_bc, m y_bc, I_B) | coverage (worst) |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for window in WINDOWS:
        fw, _, warned_w = run(clean, max(n // 4, 1), window=window, seed=7)
        th = np.array([f.theta for f in fw])
        sw = np.array([np.sqrt(np.diag(f.covariance)) for f in fw])
        sp = th.std(axis=0, ddof=1) if len(fw) > 1 else sw[0]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentificationWarning)  # noise-free: the filters' own error
            zero = identify(clean, window=window).theta
        cover = np.mean(np.abs(th - theta_true) <= 1.96 * sw, axis=0)
        print(f"| {window:g} s | {fw[0].window_samples} | {np.mean([f.regressor_noise for f in fw]):.2g} | "
              f"{max(f.second_order for f in fw):.2f} | {warned_w} | "
              f"{np.max(np.abs(zero - theta_true) / sp):.2f} | {np.max(np.abs(th.mean(axis=0) - theta_true) / sp):.2f} | "
              f"{' / '.join(f'{x:.2f}' for x in sw.mean(axis=0) / sp)} | {cover.min() * 100:.0f} % |")  # fmt: skip
    print(f"\n## Harder cases ({max(n // 5, 2)} logs each)\n")
    print("| velocity noise | window | order | noise share of the regressor | logs warned | stderr / spread (m, m x_bc, m y_bc, I_B) "
          "| bias / spread (worst) | coverage (worst) | stderr / value (worst) |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for sigma, window, order in STRESS:
        fw, _, warned_w = run(clean, max(n // 5, 2), window=window, polyorder=order, sigma=sigma, seed=11)
        th = np.array([f.theta for f in fw])
        sw = np.array([np.sqrt(np.diag(f.covariance)) for f in fw])
        sp = th.std(axis=0, ddof=1)
        cover = np.mean(np.abs(th - theta_true) <= 1.96 * sw, axis=0)
        print(f"| {sigma:g} | {fw[0].window:g} s | {order} | {np.mean([f.regressor_noise for f in fw]):.2g} | {warned_w} | "
              f"{' / '.join(f'{x:.2f}' for x in sw.mean(axis=0) / sp)} | {np.max(np.abs(th.mean(axis=0) - theta_true) / sp):.2f} | "
              f"{cover.min() * 100:.0f} % | {np.max(sw.mean(axis=0) / np.abs(theta_true)):.2g} |")  # fmt: skip
    print(f"\n{n} logs identified in {seconds:.1f} s ({seconds / n * 1e3:.1f} ms a log, the alternatives included)")

    args.figures.mkdir(parents=True, exist_ok=True)
    from wmrdyn.io.plots import save_identification_plot

    fit_path = save_identification_plot(fits[0], args.figures / "identification_fit.png")
    cov_path = coverage_figure(fits, est, se, true, args.figures / "identification_coverage.png")
    print(f"wrote {fit_path}\nwrote {cov_path}")
    return 0


def coverage_figure(fits, est, se, true, path: Path) -> Path:
    from matplotlib.figure import Figure

    from wmrdyn._files import atomic_path

    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax, hx = fig.subplots(1, 2)
    ax.plot((est["x_bc"] - true["x_bc"]) * 1e3, (est["y_bc"] - true["y_bc"]) * 1e3, ".", ms=3, alpha=0.5, label="estimates")
    covered = 0
    angle = np.linspace(0, 2 * np.pi, 100)
    for i, f in enumerate(fits):  # the reported 95 % ellipse of (x_bc, y_bc), by the delta method
        m, mx, my = f.theta[:3]
        G = np.array([[-mx / m**2, 1 / m, 0, 0], [-my / m**2, 0, 1 / m, 0]])
        C = G @ f.covariance @ G.T
        d = np.array([true["x_bc"] - f.parameters["x_bc"], true["y_bc"] - f.parameters["y_bc"]])
        covered += d @ np.linalg.solve(C, d) <= 5.991464547107979  # chi-square(2) 95 %
        if i < 20:
            L = np.linalg.cholesky(C) * math.sqrt(5.991464547107979)
            e = (L @ np.array([np.cos(angle), np.sin(angle)])).T + [
                f.parameters["x_bc"] - true["x_bc"],
                f.parameters["y_bc"] - true["y_bc"],
            ]
            ax.plot(
                e[:, 0] * 1e3, e[:, 1] * 1e3, lw=0.4, color="C1", alpha=0.6, label="reported 95 % ellipses (20 logs)" if i == 0 else None
            )
    ax.plot(0, 0, "k+", ms=12, mew=2, label="truth")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x_bc error [mm]", ylabel="y_bc error [mm]",
           title=f"Centroid from {len(fits)} noisy logs: {covered / len(fits):.1%} of the ellipses hold the truth")  # fmt: skip
    ax.title.set_fontsize("medium")
    ax.legend(fontsize="small", loc="upper right")
    ax.grid(True, lw=0.4, alpha=0.5)
    z = np.concatenate([(est[k] - true[k]) / se[k] for k in NAMES])
    hx.hist(z, bins=40, range=(-4, 4), density=True, color="C0", alpha=0.6, label="z = error / stderr, all parameters")
    x = np.linspace(-4, 4, 200)
    hx.plot(x, np.exp(-0.5 * x**2) / math.sqrt(2 * math.pi), "k--", lw=1.2, label="unit normal")
    hx.set(xlabel="z", ylabel="density", title=f"Standardized errors: mean {z.mean():+.3f}, sd {z.std():.3f}")
    hx.title.set_fontsize("medium")
    hx.legend(fontsize="small")
    hx.grid(True, lw=0.4, alpha=0.5)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    return path


if __name__ == "__main__":
    raise SystemExit(main())

"""The ``wmrdyn`` command line: ``wmrdyn simulate``, ``wmrdyn scenario``, ``wmrdyn derive``.

Exit status: 0 on success, 2 on bad input (one line on stderr, no traceback, no files written),
1 when the computation itself fails (e.g. a diverging simulation).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


from . import __version__

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """Bad input from the user: reported as one line, exit status 2."""


# -- wmrdyn simulate ---------------------------------------------------------------------------------


def _add_simulate(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="simulate a scenario and write trajectory.csv and trajectory.png",
        description="Simulate a scenario file (or the built-in default) and write DIR/trajectory.csv "
        "and DIR/trajectory.png; print a summary.",
    )
    p.add_argument("scenario", nargs="?", type=Path, help="scenario file (TOML); the built-in default if omitted")
    p.add_argument("--out", type=Path, default=Path("."), metavar="DIR", help="output folder (default: current folder)")
    p.add_argument("--no-plot", action="store_true", help="write the CSV only")
    p.add_argument("-q", "--quiet", action="store_true", help="print no summary")
    p.set_defaults(run=_run_simulate)


def _run_simulate(args) -> int:
    from ._files import atomic_path
    from .scenario import ScenarioError, default_scenario, load_scenario
    from .simulate import simulate

    try:
        scenario = load_scenario(args.scenario) if args.scenario is not None else default_scenario()
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out}: not a folder")

    traj = simulate(scenario.robot, **scenario.simulation_options())

    args.out.mkdir(parents=True, exist_ok=True)
    csv_path, png_path = args.out / "trajectory.csv", args.out / "trajectory.png"
    # Both files appear together or neither does: each is written to a temporary file first.
    with atomic_path(csv_path) as csv_tmp:
        traj.to_csv(csv_tmp)
        if not args.no_plot:
            from .plots import save_trajectory_plot

            save_trajectory_plot(traj, png_path, draw_robot=getattr(scenario.robot, "draw_footprint", None))
    if not args.quiet:
        _print_summary(scenario, traj, [csv_path] + ([] if args.no_plot else [png_path]))
    return EXIT_OK


def _print_summary(scenario, traj, written) -> None:
    x, y, psi = traj.pose[-1]
    dT = traj.kinetic_energy[-1] - traj.kinetic_energy[0]
    work = traj.work[-1]
    print(f"scenario:     {scenario.source}")
    print(f"robot:        {scenario.robot!r}")
    print(f"simulated:    {traj.t[-1]:g} s in {len(traj) - 1} steps of {scenario.dt:g} s ({scenario.method})")
    print(f"final pose:   x = {x:.6f} m, y = {y:.6f} m, psi = {psi:.6f} rad")
    print(f"final xi:     u = {traj.velocity[-1, 0]:.6f} m/s, v = {traj.velocity[-1, 1]:.6f} m/s, r = {traj.velocity[-1, 2]:.6f} rad/s")
    print(f"energy:       T(end) - T(0) = {dT:.9g} J, work of tau = {work:.9g} J (difference {dT - work:.3g} J)")
    for path in written:
        print(f"wrote:        {path}")


# -- wmrdyn scenario ---------------------------------------------------------------------------------


def _add_scenario(sub) -> None:
    p = sub.add_parser(
        "scenario",
        help="print the default scenario as a commented TOML template",
        description="Print the built-in default scenario, a commented TOML template to start from: "
        "wmrdyn scenario > my.toml",
    )
    p.set_defaults(run=_run_scenario)


def _run_scenario(args) -> int:
    from .scenario import DEFAULT_SCENARIO_TOML

    sys.stdout.write(DEFAULT_SCENARIO_TOML)
    return EXIT_OK


# -- wmrdyn derive ------------------------------------------------------------------------------------


def _add_derive(sub) -> None:
    p = sub.add_parser(
        "derive",
        help="derive D and n(xi) symbolically (Newton-Euler, Lagrange-Euler)",
        description="Derive the equations of motion D xi_dot + n(xi) = tau with SymPy, the lecture's way, "
        "and print D and n. With --method both, also prove that the two derivations agree "
        "(exit status 1 if they do not).",
    )
    p.add_argument(
        "--method",
        choices=["newton-euler", "lagrange-euler", "both"],
        default="newton-euler",
        help="which derivation (default: newton-euler); both also compares them",
    )
    p.add_argument("--spatial", action="store_true", help="the 6-DOF rigid body in nu = (u, v, w, p, q, r)")
    p.add_argument("--steps", action="store_true", help="print every intermediate step with its lecture name")
    p.add_argument(
        "--format",
        choices=["text", "latex", "python"],
        default="text",
        help="plain text (default), a LaTeX align* block (amsmath), or a NumPy module for D and n",
    )
    p.set_defaults(run=_run_derive)


def _run_derive(args) -> int:
    from . import symbolic  # SymPy is loaded only for this command

    methods = {"newton-euler": symbolic.newton_euler, "lagrange-euler": symbolic.lagrange_euler}
    names = list(methods) if args.method == "both" else [args.method]
    results = [methods[name](spatial=args.spatial).simplify() for name in names]
    comment = {"text": "", "latex": "% ", "python": "# "}[args.format]

    chunks = []
    if args.format == "python":
        chunks.append('"""D and n generated by `wmrdyn derive`; batched over leading dims."""\n\nimport numpy\n')
    for eom in results:
        if args.format == "text":
            chunks.append(eom.text(steps=args.steps))
        elif args.format == "latex":
            chunks.append(f"% {eom.title}\n" + eom.latex(steps=args.steps))
        else:
            notes = "".join(f"# {line}\n" for line in eom.text(steps=True).splitlines()) if args.steps else ""
            chunks.append(notes + "\n" + eom.to_python())
    sys.stdout.write("\n".join(chunks))
    if len(results) < 2:
        return EXIT_OK
    agree = results[0].equals(results[1])
    verdict = "agree: D and n are identical (their difference expands to zero)" if agree else "DISAGREE"
    print(f"\n{comment}Newton-Euler and Lagrange-Euler {verdict}")
    if not agree:
        dD, dn = results[0].difference(results[1])
        print(f"{comment}D_NE - D_LE = {dD.tolist()}\n{comment}n_NE - n_LE = {list(dn)}")
        return EXIT_FAILURE
    return EXIT_OK


# -- entry point -------------------------------------------------------------------------------------

COMMANDS = [_add_simulate, _add_scenario, _add_derive]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wmrdyn",
        description="Dynamics of wheeled mobile robots: D xi_dot + n(xi) = tau, eta_dot = J(psi) xi.",
    )
    parser.add_argument("--version", action="version", version=f"wmrdyn {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "run", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return args.run(args)
    except UsageError as exc:
        print(f"wmrdyn {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (ValueError, TypeError) as exc:
        print(f"wmrdyn {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (FloatingPointError, RuntimeError) as exc:
        print(f"wmrdyn {args.command}: failed: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as exc:
        print(f"wmrdyn {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"wmrdyn {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

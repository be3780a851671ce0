"""The ``floatover`` command line: a thin layer over the Python API.

Every user error (:class:`floatover_fmu.errors.FloatoverError`) ends in one
line on stderr and exit status 1; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import sys

from floatover_fmu.errors import FloatoverError


def _hydro_fit(args) -> int:
    from floatover_fmu.hydro import fit_radiation, load_database
    from floatover_fmu.hydro.report import fit_summary, plot_fit

    db = load_database(args.database)
    fit = fit_radiation(
        db,
        order=args.order,
        cutoff=args.cutoff,
        max_order=args.max_order,
        added_mass_inf=args.added_mass_inf,
    )
    summary = fit_summary(fit)
    if args.plot:
        summary["plot"] = str(plot_fit(fit, args.plot))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        rep = fit.report
        print(
            f"{db.name} ({db.source}): order {rep.order}, cut-off {rep.cutoff:g} rad/s, "
            f"tail w^-{rep.tail_exponent:.2f}, A(inf) = {rep.A_inf:.5g} kg ({rep.A_inf_source})"
        )
        print(f"{'order':>5} {'IRF R2':>9} {'B err':>8} {'A err':>8} {'stable':>6} {'passive':>7}")
        for r in fit.table:
            mark = " *" if r.order == rep.order else ""
            print(
                f"{r.order:5d} {r.irf_r2:9.6f} {r.B_max_rel_err:8.4f} {r.A_max_rel_err:8.4f} "
                f"{str(r.stable):>6} {str(r.passive):>7}{' (enforced)' if r.passivity_enforced else ''}{mark}"
            )
        for note in rep.notes:
            print(f"note: {note}")
        if args.plot:
            print(f"wrote {summary['plot']}")
    return 0


def _positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text}")
    return value


def _positive_float(text):
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="floatover", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    commands = parser.add_subparsers(dest="command", required=True)
    hydro = commands.add_parser("hydro", help="hydrodynamic databases")
    hydro_commands = hydro.add_subparsers(dest="hydro_command", required=True)
    fit = hydro_commands.add_parser(
        "fit", help="identify the radiation state-space model of a database"
    )
    fit.add_argument("database", help="shipped name (hemisphere, barge), capytaine .nc or WAMIT .1")
    fit.add_argument("--order", type=_positive_int, help="model order (default: automatic)")
    fit.add_argument(
        "--max-order",
        type=_positive_int,
        default=10,
        help="highest order of the automatic choice (default 10)",
    )
    fit.add_argument(
        "--cutoff",
        type=_positive_float,
        help="cut-off frequency of eq. (5) [rad/s] (default: the database's)",
    )
    fit.add_argument(
        "--added-mass-inf",
        type=_positive_float,
        help="A(inf) override [kg] (default: the database's)",
    )
    fit.add_argument("--json", action="store_true", help="print one JSON object")
    fit.add_argument("--plot", metavar="FILE.png", help="write the comparison figure")
    fit.set_defaults(run=_hydro_fit)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except FloatoverError as exc:
        if args.debug:
            raise
        print(f"floatover: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())

"""The floatover command line: wave-induced LMU impacts during float-over installation.

Every user error (:class:`floatover_fmu.errors.FloatoverError`) ends in one
line on stderr and exit status 1; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from floatover_fmu.errors import FloatoverError
from floatover_fmu.files import check_writable, write_csv
from orchestrator.master.defaults import DEFAULT_TOLERANCE


def _hydro_fit_matrix(args) -> int:
    """``floatover hydro fit --dofs heave_roll_pitch`` (or ``six_dof``): the kernel
    matrix's fit, per entry; the one runs use (the fit cache's) unless ``--max-order``
    asks for another search."""
    from floatover_fmu.hydro.cache import cached_matrix_fit
    from floatover_fmu.hydro.identification import fit_radiation_matrix
    from floatover_fmu.hydro.multidof import read_multidof
    from floatover_fmu.models.layout import hydro_name
    from floatover_fmu.models.rigid import DOF_SETS

    if args.plot or args.added_mass_inf is not None:
        raise FloatoverError(
            f"--plot and --added-mass-inf are for the heave fit; --dofs {args.dofs} "
            "prints the fit of every entry"
        )
    hydro, dofs = hydro_name({"hydro": args.database, "dofs": args.dofs}), DOF_SETS[args.dofs]
    if args.max_order is None:
        db, fit = cached_matrix_fit(hydro, args.order, args.cutoff, dofs=dofs)
    else:
        db = read_multidof(hydro, dofs=dofs)
        fit = fit_radiation_matrix(
            db, order=args.order, cutoff=args.cutoff, max_order=args.max_order
        )
    rep = fit.report
    if args.json:
        print(json.dumps({"database": db.source, **rep.as_dict()}, indent=2, default=float))
        return 0
    print(
        f"{db.source}: {' x '.join([str(db.n_dofs)] * 2)} kernel, order {rep.order}, cut-off "
        f"{rep.cutoff:g} rad/s, passive {rep.passive}"
        + (", output matrix refitted in the band" if rep.refit_in_band else "")
        + (
            " (enforced: D = diag(" + ", ".join(f"{d:.3g}" for d in rep.feedthrough_added) + "))"
            if rep.passivity_enforced
            else ""
        )
    )
    print(f"{'influenced':>10} {'radiating':>10} {'B err':>8} {'A err':>8} {'IRF R2':>9}")
    for pair in rep.pairs:
        if pair.zero:
            print(f"{pair.influenced:>10} {pair.radiating:>10} {'zero in the data (symmetry)':>27}")
        else:
            print(
                f"{pair.influenced:>10} {pair.radiating:>10} {pair.B_max_rel_err:8.4f} "
                f"{pair.A_max_rel_err:8.4f} {pair.irf_r2:9.6f}"
            )
    for note in rep.notes:
        print(f"note: {note}")
    return 0


def _hydro_fit(args) -> int:
    from floatover_fmu.hydro import fit_radiation, load_database
    from floatover_fmu.hydro.report import fit_summary, plot_fit

    if args.dofs != "heave":
        return _hydro_fit_matrix(args)
    if args.plot:
        check_writable(args.plot, "--plot", folder=False)
    db = load_database(args.database)
    fit = fit_radiation(
        db,
        order=args.order,
        cutoff=args.cutoff,
        max_order=args.max_order or 10,
        added_mass_inf=args.added_mass_inf,
    )
    summary = fit_summary(fit)
    for note in fit.report.notes:
        if note.startswith("misses the"):
            _warn(f"{db.source}: the radiation fit {note}")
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


def _hydro_convert(args) -> int:
    from floatover_fmu.hydro.convert import wamit_to_netcdf

    check_writable(args.out, "--out", folder=False)
    summary = wamit_to_netcdf(
        args.wamit,
        args.out,
        dofs=args.dofs,
        ulen=args.ulen,
        rho=args.rho,
        g=args.g,
        cutoff=args.cutoff,
    )
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"{summary['out']}: {', '.join(summary['dofs'])} at {summary['frequencies']} "
            f"frequencies ({summary['omega'][0]:.4g} to {summary['omega'][1]:.4g} rad/s), "
            f"{len(summary['headings'])} heading(s), ULEN {args.ulen:g} m, rho {args.rho:g} "
            f"kg/m^3, g {args.g:g} m/s^2"
        )
    return 0


def _hydro_make(args) -> int:
    from floatover_fmu.hydro.make import MakeOptions, make_database

    check_writable(args.out, "--out", folder=False)
    headings = args.headings
    if headings is None:
        headings = (180.0,) if args.dofs == "heave" else tuple(range(90, 181, 15))
    options = MakeOptions(
        dofs=args.dofs,
        headings=tuple(float(h) for h in headings),
        omega=tuple(args.omega),
        water_depth=args.water_depth,
        rho=args.rho,
        g=args.g,
        rotation_center=tuple(args.rotation_center),
        lid=not args.no_lid,
        lid_z=args.lid_z,
        lid_mesh=args.lid_mesh,
        symmetry=args.symmetry,
        mass=args.mass,
        center_of_mass=None if args.center_of_mass is None else tuple(args.center_of_mass),
        cutoff=args.cutoff,
        file_format=args.file_format,
    )
    summary = make_database(args.mesh, args.out, options, progress=not args.json)
    if args.mass is not None and abs(args.mass / summary["displacement"] - 1) > 0.01:
        _warn(
            f"--mass {args.mass:.6g} kg differs from the displacement rho V = "
            f"{summary['displacement']:.6g} kg by {100 * (args.mass / summary['displacement'] - 1):+.1f} %: "
            "the hull would not float at the mesh's draft"
        )
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    resumed = f", {summary['resumed']} resumed" if summary["resumed"] else ""
    print(
        f"wrote {summary['database']}: {', '.join(summary['dofs'])} at "
        f"{summary['frequencies']} frequencies and {len(summary['headings'])} heading(s) "
        f"({summary['solved']} solved{resumed}, A(inf) included); "
        f"{summary['wetted_panels']} wetted panels, displacement {summary['displacement']:.6g} kg, "
        f"recommended cut-off {summary['recommended_cutoff']:.3g} rad/s"
    )
    return 0


def _run_row(
    row,
    lyapunov=False,
    steps_per_period=64,
    mode="monolithic",
    tolerance=DEFAULT_TOLERANCE,
    progress=False,
):
    from orchestrator.scenario.run import run_scenario

    return run_scenario(
        row,
        mode=mode,
        tolerance=tolerance,
        lyapunov=lyapunov,
        steps_per_period=steps_per_period,
        progress=progress,
    )


def _check_coupled(row, path):
    """ScenarioError naming the row's dofs when its system has no co-simulation in them."""
    from floatover_fmu.models.scenario import Scenario
    from orchestrator.scenario.positioned import coupled_problem
    from orchestrator.scenario.schema import ScenarioError

    sc = Scenario.from_row(row)
    issue = coupled_problem(sc) if sc.positioned else None
    if issue:
        raise ScenarioError(path, [f"scenario_id={sc.scenario_id}, column 'dofs': {issue}"])


def _simulate(args) -> int:
    from pathlib import Path

    from orchestrator.scenario.schema import find, read_scenarios

    if args.plot:
        check_writable(args.plot, "--plot", folder=True)
    if args.mode == "coupled" and args.lyapunov:
        _warn("--lyapunov is estimated by the monolithic solver; --mode coupled ignores it")
    if args.mode == "monolithic" and args.tolerance is not None:
        _warn("--tolerance is the coupling tolerance; the monolithic solver ignores it")
    row = find(read_scenarios(args.csv), args.id, args.csv)
    if args.mode == "coupled":
        _check_coupled(row, args.csv)
    try:
        rec, summary = _run_row(
            row,
            lyapunov=args.lyapunov and args.mode == "monolithic",
            steps_per_period=max(args.steps_per_period, 256 if args.plot else 0),
            mode=args.mode,
            tolerance=DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance,
            progress=not args.json,
        )
    except KeyboardInterrupt as exc:
        raise KeyboardInterrupt(_joined(exc, "nothing was written")) from None
    summary["mode"] = args.mode
    if args.plot:
        from orchestrator.study.plotting import plot_run

        summary["plot"] = str(plot_run(rec, summary, Path(args.plot)))
    if args.json:
        print(json.dumps(summary, indent=2))
    elif summary["motion"] == "mating":
        print(_mating_text(summary))
        if args.plot:
            print(f"wrote {summary['plot']}")
    else:
        leg = f" (leg {summary['max_lmu_leg']})" if summary.get("max_lmu_leg") else ""
        print(
            f"{summary['scenario_id']}: {summary['motion']}, max LMU force "
            f"{summary['max_lmu_force']:.4g} N{leg}, max penetration "
            f"{summary['max_penetration']:.4g} m, {summary['wall_time_s']:.2f} s"
        )
        for item in summary.get("lmu", []):
            across = (
                f"; horizontal {item['max_force_x']:.4g} N along x, {item['max_force_y']:.4g} N "
                "along y"
                if "max_force_x" in item
                else ""
            )
            print(
                f"  LMU {item['name']} at ({item['x']:g}, {item['y']:g}) m: "
                f"{item['max_force']:.4g} N, {item['impact_count']} impacts, "
                f"{item['max_impact_velocity']:.3g} m/s{across}"
            )
        for item in summary.get("fender", []):
            print(
                f"  fender {item['name']} at ({item['x']:g}, {item['y']:g}) m: "
                f"{item['max_force']:.4g} N, {item['impact_count']} impacts, "
                f"{item['max_impact_velocity']:.3g} m/s"
            )
        for item in summary.get("dsu", []):
            print(
                f"  DSU {item['name']} at ({item['x']:g}, {item['y']:g}) m: {item['max_force']:.4g} N"
            )
        if args.plot:
            print(f"wrote {summary['plot']}")
    return 0


def _mating_text(s) -> str:
    """A mating operation's key figures, one per line (every force a total)."""

    def at(t):
        return "never" if t is None else f"{t:.1f} s"

    lines = [
        f"{s['scenario_id']}: mating by {s['lowering']}"
        + (" (co-simulated)" if s.get("mode") == "coupled" else "")
        + f", started at {at(s['t_start'])}, ended at {at(s['t_end'])} ({s['wall_time_s']:.2f} s)",
        f"  first contact {at(s['t_first_contact'])}"
        + (
            f" (leg {s['first_contact_leg']}, {s['v_first_contact']:.3g} m/s)"
            if s["t_first_contact"] is not None
            else ""
        )
        + f", {s['n_recontacts']} re-contacts, {s['hold_impacts']} impacts while holding",
        f"  load transfer 10 % at {at(s['t_transfer_10'])}, 90 % at {at(s['t_transfer_90'])}"
        + (f" ({s['transfer_duration']:.1f} s)" if s["transfer_duration"] is not None else ""),
        f"  DSUs separated at {at(s['t_separation'])}"
        + ("" if s["separated"] is None else f"; end clearance reached: {s['separated']}"),
    ]
    if s["min_hold_clearance"] is not None:
        lines.append(f"  least LMU clearance while holding {s['min_hold_clearance']:.4g} m")
    for item in s["lmu"]:
        lines.append(
            f"  LMU {item['name']} at ({item['x']:g}, {item['y']:g}) m: total {item['max_force']:.4g} N, "
            f"{item['impact_count']} impacts, {item['max_impact_velocity']:.3g} m/s"
        )
    for item in s["dsu"]:
        lines.append(
            f"  DSU {item['name']} at ({item['x']:g}, {item['y']:g}) m: total {item['max_force']:.4g} N"
        )
    return "\n".join(lines)


def _waves(args) -> int:
    from floatover_fmu.models.assembly import radiation, sea_state
    from floatover_fmu.models.reference import components_table
    from floatover_fmu.models.scenario import Scenario
    from orchestrator.scenario.schema import ScenarioError, find, read_scenarios

    check_writable(args.out, "--out", folder=False)
    sc = Scenario.from_row(find(read_scenarios(args.csv), args.id, args.csv))
    if not sc.irregular:
        raise ScenarioError(args.csv, [f"scenario_id={args.id}: sea=regular has no components"])
    db, _ = radiation(sc.hydro, sc.ssm_order, sc.cutoff)
    excitation, real = sea_state(db, sc)
    table = components_table(real, excitation)
    write_csv(args.out, table, index=False, float_format="%.17g")
    from orchestrator.study.columns import write_file_columns

    write_file_columns(args.out, [args.out])
    print(
        f"wrote {args.out}: {len(table)} components, Hs {real.hs:.4g} m, band "
        f"{real.band[0]:.4g} to {real.band[1]:.4g} rad/s, lost energy "
        f"{100 * real.lost_energy_fraction:.3g} %"
    )
    return 0


def _stats(args) -> int:
    from orchestrator.study.stats import batch_statistics, parse_limits

    limits = parse_limits(args.limit)
    group_by = [c.strip() for c in args.group_by.split(",") if c.strip()]
    frame = batch_statistics(
        args.dir,
        group_by,
        exposure=args.exposure,
        limits=limits,
        progress=not args.quiet,
        plot=not args.no_plot,
    )
    log_command(args.dir, args.argv)
    if "n_runs" in frame:  # mating operations: one operation is the exposure
        print(
            f"wrote {Path(args.dir) / 'stats.csv'}: {len(frame)} groups of mating operations, "
            f"{int(frame['n_runs'].sum())} runs (the MPM is of one operation)"
        )
        return 0
    print(
        f"wrote {Path(args.dir) / 'stats.csv'}: {len(frame)} sea states, exposure {args.exposure:g} s"
    )
    return 0


def _operability(args) -> int:
    from orchestrator.study.operability import DEFAULT_STUDY, read_study, run_study

    path = Path(args.study) if args.study else DEFAULT_STUDY
    out = Path(args.out) if args.out else Path("results") / path.stem
    check_writable(out, "--out", folder=True)
    study = read_study(path)
    # Ctrl-C: the batch keeps what finished and says that --resume runs the rest
    result = run_study(
        study,
        out,
        jobs=args.jobs,
        scheduler=args.scheduler,
        resume=args.resume,
        plot=not args.no_plot,
        progress=not args.quiet,
        keep_records=args.keep_records,
    )
    log_command(out, args.argv, None)
    print(
        f"{result['realisations']} realisations ({study.method_text}); wrote {out / 'operability.csv'}, "
        f"{out / 'cells.csv'}" + (f", {result['figure']}" if "figure" in result else "")
    )
    for tp, hs in result["allowable_hs"].items():
        print(f"  Tp {tp} s: allowable Hs {hs} m")
    if "operable_percent" in result:
        print(f"  operable: {result['operable_percent']:.1f} % of the scatter diagram")
    return 0


def log_command(directory, argv, scenario_file=None):
    """The command in DIR/commands.txt (the report's provenance)."""
    from orchestrator.study.report import log_command as log

    log(directory, argv, scenario_file)


def _report(args) -> int:
    from orchestrator.study.report import write_report

    path = write_report(args.dir)
    log_command(args.dir, args.argv)
    print(f"wrote {path}")
    return 0


def _bifurcation(args) -> int:
    from tqdm import tqdm

    from orchestrator.scenario.schema import ScenarioError, read_scenarios
    from orchestrator.study.plotting import plot_bifurcation

    rows = read_scenarios(args.csv)
    if any(row.get(args.sweep) is None for row in rows):
        raise ScenarioError(
            args.csv, [f"column {args.sweep!r}: --sweep needs a value in every row"]
        )
    irregular = [r["scenario_id"] for r in rows if (r.get("sea") or "regular") != "regular"]
    if irregular:
        raise ScenarioError(
            args.csv,
            [
                f"scenario_id={irregular[0]}: an irregular sea has no Poincare section to "
                "draw over a sweep; use floatover batch and floatover stats"
            ],
        )
    results = []
    for row in tqdm(rows, desc="scenarios", unit="run"):
        rec, summary = _run_row(row)
        results.append((row, rec, summary))
        tqdm.write(f"{row['scenario_id']}: {args.sweep}={row[args.sweep]:g} {summary['motion']}")
    path = plot_bifurcation(results, args.sweep, args.plot)
    print(f"wrote {path}")
    return 0


def _variable_units(ex) -> dict:
    """``{"unit.variable": (unit, description)}`` of every variable of an execution's units,
    as their model descriptions declare them."""
    out = {}
    for name, slave in ex.slaves.items():
        for var, v in slave.variables.items():
            unit = v.unit or getattr(getattr(v, "declaredType", None), "unit", None) or "-"
            text = v.description or f"{var} of the unit {name}"
            out[f"{name}.{var}"] = (unit, text)
    return out


def _cosim(args) -> int:
    from tqdm import tqdm

    from orchestrator.master.algorithm import EventLocatingAlgorithm, FixedStepAlgorithm
    from orchestrator.master.execution import Execution
    from orchestrator.master.observers import EventRecorder, TimeSeriesRecorder
    from orchestrator.master.system import read_system
    from orchestrator.scenario.cosim import floatover_fmus

    system = read_system(args.system, fmus=floatover_fmus)
    if args.out:
        check_writable(args.out, "--out", folder=False)
    if args.algorithm == "fixed":
        algorithm = FixedStepAlgorithm(args.step)
    else:
        algorithm = EventLocatingAlgorithm(
            args.tolerance, max_step=args.step, time_tol=args.time_tol
        )
    series, events = TimeSeriesRecorder(), EventRecorder()
    interval = args.interval or args.step
    try:
        with (
            Execution(system, algorithm, [series, events]) as ex,
            tqdm(total=args.stop_time, unit="s", desc=system.name, disable=args.quiet) as bar,
        ):
            ex.simulate_until(args.stop_time, interval, progress=lambda t: bar.update(t - bar.n))
            ended, end_time = ex.terminated, ex.time
            described = _variable_units(ex)
    except KeyboardInterrupt as exc:
        raise KeyboardInterrupt(_joined(exc, "nothing was written")) from None
    if ended is not None:  # a unit's normal end before --stop-time: said once, results kept
        print(f"floatover: {ended}; the run ends there", file=sys.stderr)
    frame, table = series.frame(), events.frame()
    if args.out:
        from pathlib import Path

        out = Path(args.out)
        write_csv(out, frame)
        write_csv(out.with_name(out.stem + "_events.csv"), table, index=False)
        from orchestrator.study.columns import write_file_columns

        write_file_columns(out, [out, out.with_name(out.stem + "_events.csv")], described)
        print(f"wrote {out} ({len(frame)} rows) and {out.stem}_events.csv ({len(table)} events)")
    st = algorithm.stats
    print(
        f"{system.name}: t = {end_time:g} s, {st.accepted} steps accepted, "
        f"{st.rejected_error} rejected for error, {st.rejected_event} for events, "
        f"{len(table)} events"
    )
    return 0


def _export_ssp(args) -> int:
    from pathlib import Path

    from orchestrator.master.system import export_ssp
    from orchestrator.scenario.cosim import floatover_fmus

    out = Path(args.out or Path(args.system).with_suffix(".ssp"))
    check_writable(out, "--out", folder=False)
    export_ssp(args.system, out, fmus=floatover_fmus)
    print(f"wrote {out}")
    return 0


DEFAULT_CAMPAIGN = "fig10_one_body_period_sweep.csv"


def _batch(args) -> int:
    from pathlib import Path

    from orchestrator.study.batch import plot_batch, run_batch

    csv = args.csv
    if csv is None:  # the embedded default: the paper's Fig. 10 barge campaign
        csv = Path(__file__).resolve().parent / "study" / "campaigns" / DEFAULT_CAMPAIGN
    out = Path(args.out or Path("results") / Path(csv).stem)
    if args.mode == "monolithic" and args.tolerance is not None:
        _warn("--tolerance is the coupling tolerance; a monolithic batch is exact and ignores it")
    summary = run_batch(
        csv,
        out,
        mode=args.mode,
        jobs=args.jobs,
        scheduler=args.scheduler,
        resume=args.resume,
        skip_invalid=args.skip_invalid,
        tolerance=DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance,
        progress=not args.quiet,
        plot=not args.no_plot and not args.no_panels,
        records=not args.no_records,
    )
    log_command(out, args.argv, csv)
    ok = int((summary["status"] == "ok").sum())
    resumed = summary.attrs.get("resume")
    if args.resume and resumed:
        print(
            f"resume: {resumed['reused']} reused, {resumed['rerun_changed']} rerun (inputs "
            f"changed), {resumed['rerun_unreadable']} rerun (unreadable), "
            f"{resumed['rerun_environment']} rerun (failed by the environment: a worker's "
            f"death, a full disk), {resumed['run']} run for the first time"
        )
    print(f"{ok} of {len(summary)} scenarios ok; wrote {out / 'summary.csv'}")
    for _, r in summary.iterrows():
        detail = r["motion"] if r["status"] == "ok" else r["error"]
        print(f"  {r['scenario_id']}: {r['status']} {detail}")
    if not args.no_plot and ok and args.no_records:  # the workers drew each run's panels
        drawn = sorted((out / "figures").glob("*.png")) if (out / "figures").is_dir() else []
        if drawn:
            print(
                f"wrote {_count(len(drawn), 'figure')} in {out / 'figures'} (no records: no bifurcation diagram)"
            )
    elif not args.no_plot and ok:
        figures = plot_batch(out, panels=not args.no_panels, redraw=False, jobs=args.jobs)
        print(f"wrote {_count(len(figures), 'figure')} in {out}, {figures[0]}")
    return 0 if ok == len(summary) else 2


def _joined(exc, text):
    """An interruption's own message (where it stopped), then ``text``."""
    return "; ".join(part for part in (str(exc).strip(), text) if part)


def _count(n, noun):
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _warn(message):
    print(f"floatover: warning: {message}", file=sys.stderr)


def _plot(args) -> int:
    from orchestrator.study.batch import plot_batch

    figures = plot_batch(args.dir, sweep=args.sweep, panels=not args.no_panels, jobs=args.jobs)
    log_command(args.dir, args.argv)
    for f in figures:
        print(f"wrote {f}")
    return 0


def _build_fmus(args) -> int:
    from floatover_fmu.build import build_fmus

    manifest = build_fmus(args.out)
    for name, entry in manifest["fmus"].items():
        print(
            f"{name}: {args.out}/{entry['file']} ({len(entry['variables'])} variables, "
            f"sha256 {entry['sha256'][:12]})"
        )
    print(f"wrote {args.out}/manifest.json")
    return 0


def _positive_int(text):
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text}")
    return value


#: the longest time the master takes [s]: its clock counts nanoseconds in 64 bits (9.2e9 s)
MAX_TIME = 1e9


def _time(text):
    """A time option [s]: a finite number > 0, at most :data:`MAX_TIME`."""
    value = _positive_float(text)
    if value > MAX_TIME:
        raise argparse.ArgumentTypeError(
            f"expected at most {MAX_TIME:g} s (the master counts nanoseconds in 64 bits), "
            f"got {text}"
        )
    return value


def _numbers(what, count=None):
    """An argparse type: comma-separated finite numbers (``count`` of them when given)."""

    def parse(text):
        try:
            values = tuple(float(p) for p in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected {what}, comma-separated, got {text!r}"
            ) from None
        if not all(math.isfinite(v) for v in values) or (count and len(values) != count):
            n = f"{count} " if count else ""
            raise argparse.ArgumentTypeError(f"expected {n}finite {what}, got {text!r}")
        return values

    return parse


def _grid(text):
    """``START:STOP:STEP`` (STOP included) or a comma-separated list [rad/s]."""
    if ":" not in text:
        return _numbers("frequencies [rad/s]")(text)
    try:
        start, stop, step = (float(p) for p in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected START:STOP:STEP [rad/s], got {text!r}"
        ) from None
    if not all(math.isfinite(v) for v in (start, stop, step)) or step <= 0 or stop < start:
        raise argparse.ArgumentTypeError(
            f"expected finite START <= STOP and STEP > 0 [rad/s], got {text!r}"
        )
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    if count > 10_000:
        raise argparse.ArgumentTypeError(
            f"{text!r} gives {count} frequencies; expected at most 10000"
        )
    return tuple(round(start + i * step, 12) for i in range(count))


def _depth(text):
    if text.strip().lower() == "inf":
        return math.inf
    return _positive_float(text)


def _positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text}")
    return value


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage error on one line (the usage itself is in --help)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _jobs(parser, help_text):
    parser.add_argument("--jobs", type=_positive_int, default=os.cpu_count() or 1, help=help_text)


def build_parser() -> argparse.ArgumentParser:
    import floatover_fmu

    parser = _Parser(prog="floatover", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--debug", action="store_true", help="show tracebacks on errors (anywhere on the line)"
    )
    parser.add_argument(
        "--version", action="version", version=f"floatover {floatover_fmu.__version__}"
    )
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
        help="highest order of the automatic choice (default 10; 40 with --dofs "
        "heave_roll_pitch or six_dof, then up to 55 refitted in the band where none meets 2 %%)",
    )
    fit.add_argument(
        "--dofs",
        choices=("heave", "heave_roll_pitch", "six_dof"),
        default="heave",
        help="heave (default), or the 3 x 3 kernel of heave, roll and pitch (barge_3dof for "
        "the shipped barge) or the 6 x 6 of six DOFs (barge_6dof), reported entry by entry",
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
    make = hydro_commands.add_parser(
        "make",
        help="a database of a hull mesh with capytaine (pip install 'floatover[bem]')",
        description="Solve the radiation and diffraction problems of a hull mesh with "
        "capytaine and write a database every command reads (docs/hydrodynamics.md). "
        "Solutions are kept per frequency in OUT.parts/: an interrupted run goes on.",
    )
    make.add_argument(
        "mesh", help="hull mesh: .stl, .msh and other meshio formats, WAMIT .gdf, NEMOH .dat"
    )
    make.add_argument("--out", required=True, metavar="DB.nc", help="the database to write")
    make.add_argument(
        "--dofs",
        choices=("heave", "heave_roll_pitch", "six"),
        default="heave",
        help="rigid-body DOFs (default heave)",
    )
    make.add_argument(
        "--headings",
        type=_numbers("angles [deg]"),
        help="wave directions [deg], comma-separated (180: head seas on a bow at +x; "
        "default 180, or 90 to 180 every 15 with more than heave)",
    )
    make.add_argument(
        "--omega",
        type=_grid,
        default=_grid("0.02:2.47:0.05"),
        metavar="START:STOP:STEP",
        help="frequencies [rad/s], a range or a comma-separated list (default 0.02:2.47:0.05)",
    )
    make.add_argument(
        "--water-depth",
        type=_depth,
        default=math.inf,
        help="water depth [m] (default inf: deep water)",
    )
    make.add_argument("--rho", type=_positive_float, default=1025.0, help="[kg/m^3] (1025)")
    make.add_argument("--g", type=_positive_float, default=9.81, help="[m/s^2] (9.81)")
    make.add_argument(
        "--rotation-center",
        type=_numbers("x,y,z [m]", 3),
        default=(0.0, 0.0, 0.0),
        metavar="X,Y,Z",
        help="the point rotations are about [m] (default 0,0,0: midships on the waterline)",
    )
    lid = make.add_mutually_exclusive_group()
    lid.add_argument(
        "--lid-z",
        type=float,
        help="height of the irregular-frequency lid [m] (default 5 %% of the draft below z = 0)",
    )
    lid.add_argument("--no-lid", action="store_true", help="no irregular-frequency lid")
    lid.add_argument(
        "--lid-mesh",
        metavar="FILE",
        help="the lid's panels from a mesh file (read with --symmetry, as the hull)",
    )
    make.add_argument(
        "--symmetry",
        choices=("none", "xOz", "yOz", "xOz,yOz"),
        help="the mesh is the part y >= 0 (xOz), x >= 0 (yOz) or both of a symmetric hull "
        "(default: as the file declares; a GDF's ISX and ISY)",
    )
    make.add_argument("--format", dest="file_format", help="mesh format, when not its suffix's")
    make.add_argument(
        "--mass", type=_positive_float, help="hull mass [kg] (default: the displacement rho V)"
    )
    make.add_argument(
        "--center-of-mass",
        type=_numbers("x,y,z [m]", 3),
        metavar="X,Y,Z",
        help="recorded with the mass [m] (the stiffness excludes gravity terms either way)",
    )
    make.add_argument(
        "--cutoff",
        type=_positive_float,
        help="recommended cut-off of the radiation fit [rad/s] (default: a wavelength of "
        "six panels)",
    )
    make.add_argument("--json", action="store_true", help="print one JSON object")
    make.set_defaults(run=_hydro_make)
    convert = hydro_commands.add_parser(
        "convert",
        help="WAMIT .1/.3/.hst made dimensional with ULEN, rho and g, written as a database",
        description="Read WAMIT's non-dimensional .1 file with its .3 and .hst siblings, "
        "dimensional with the run's ULEN, rho and g (WAMIT User Manual, section 4), and write "
        "a NetCDF database every command reads; the WAMIT files' sha256 and the scale are "
        "recorded in it (docs/hydrodynamics.md).",
    )
    convert.add_argument("wamit", metavar="FILE.1", help="WAMIT .1 file (.3 and .hst beside it)")
    convert.add_argument("--out", required=True, metavar="DB.nc", help="the database to write")
    convert.add_argument(
        "--dofs",
        choices=("heave", "heave_roll_pitch"),
        default="heave",
        help="DOFs to keep (default heave)",
    )
    convert.add_argument(
        "--ulen", type=_positive_float, default=1.0, help="WAMIT's length scale ULEN [m] (1)"
    )
    convert.add_argument("--rho", type=_positive_float, default=1025.0, help="[kg/m^3] (1025)")
    convert.add_argument("--g", type=_positive_float, default=9.81, help="[m/s^2] (9.81)")
    convert.add_argument(
        "--cutoff",
        type=_positive_float,
        help="cut-off frequency of eq. (5) recorded as the database's [rad/s] (default none: "
        "scenarios give it)",
    )
    convert.add_argument("--json", action="store_true", help="print one JSON object")
    convert.set_defaults(run=_hydro_convert)

    sim = commands.add_parser("simulate", help="run one scenario of a CSV file")
    sim.add_argument("csv", help="scenario CSV (see scenarios/README.md)")
    sim.add_argument("--id", required=True, help="scenario_id of the row to run")
    sim.add_argument("--mode", choices=["monolithic", "coupled"], default="monolithic")
    sim.add_argument(
        "--tolerance",
        type=_positive_float,
        help=(
            f"coupling error per step, relative (coupled mode; default {DEFAULT_TOLERANCE:g}; "
            "at most 1e-5 for a deck on undamped DSUs)"
        ),
    )
    sim.add_argument(
        "--lyapunov",
        action="store_true",
        help="also estimate the largest Lyapunov exponent (monolithic)",
    )
    sim.add_argument(
        "--steps-per-period",
        type=_positive_int,
        default=64,
        help="recording grid per wave period (default 64; 256 with --plot)",
    )
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.add_argument("--plot", metavar="DIR", help="write the Fig. 11 panels as DIR/ID.png")
    sim.set_defaults(run=_simulate)

    batch = commands.add_parser("batch", help="run every scenario of a CSV file")
    batch.add_argument(
        "csv",
        nargs="?",
        help="scenario CSV (default: the paper's Fig. 10 barge campaign, embedded)",
    )
    batch.add_argument("--out", help="output folder (default results/CSV_STEM)")
    batch.add_argument("--mode", choices=["monolithic", "coupled"], default="monolithic")
    _jobs(batch, "worker processes (default: the number of cores)")
    batch.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port)")
    batch.add_argument("--resume", action="store_true", help="run only what is missing")
    batch.add_argument(
        "--skip-invalid",
        action="store_true",
        help="run the valid rows, record the invalid ones as failed",
    )
    batch.add_argument(
        "--tolerance",
        type=_positive_float,
        help=(
            f"coupling tolerance (coupled mode; default {DEFAULT_TOLERANCE:g}; at most 1e-5 "
            "for a deck on undamped DSUs)"
        ),
    )
    batch.add_argument("--no-plot", action="store_true", help="no figures")
    batch.add_argument(
        "--no-panels", action="store_true", help="bifurcation diagrams only, no per-scenario panels"
    )
    batch.add_argument("--quiet", action="store_true", help="no progress bar")
    batch.add_argument(
        "--no-records",
        action="store_true",
        help="no NetCDF record per run (runs/ID.json and summary.csv only: what a campaign's "
        "statistics of mating operations need)",
    )
    batch.set_defaults(run=_batch)

    plot = commands.add_parser("plot", help="figures of a batch folder")
    plot.add_argument("dir", help="a folder written by floatover batch")
    plot.add_argument("--sweep", help="the swept column (default: the one that varies)")
    plot.add_argument("--no-panels", action="store_true", help="bifurcation diagrams only")
    _jobs(plot, "processes drawing the panels (default: the number of cores)")
    plot.set_defaults(run=_plot)

    cosim = commands.add_parser("cosim", help="run an SSP system of FMUs")
    cosim.add_argument("system", help="system structure file (.ssd) or SSP archive (.ssp)")
    cosim.add_argument("--stop-time", type=_time, required=True, help="[s]")
    cosim.add_argument(
        "--algorithm",
        choices=["event", "fixed"],
        default="event",
        help="event-locating with rollback (default) or plain fixed-step Jacobi",
    )
    cosim.add_argument(
        "--step",
        type=_time,
        default=0.1,
        help="fixed step, or the largest step of the event algorithm [s]",
    )
    cosim.add_argument(
        "--tolerance",
        type=_positive_float,
        default=DEFAULT_TOLERANCE,
        help="coupling error per step (event algorithm)",
    )
    cosim.add_argument("--time-tol", type=_time, default=1e-6, help="event location tolerance [s]")
    cosim.add_argument("--interval", type=_time, help="recording interval [s]")
    cosim.add_argument("--out", help="CSV of every output (events beside it)")
    cosim.add_argument("--quiet", action="store_true", help="no progress bar")
    cosim.set_defaults(run=_cosim)

    export = commands.add_parser("export-ssp", help="an SSP archive of a system and its FMUs")
    export.add_argument("system", help="system structure file (.ssd)")
    export.add_argument("--out", help="the archive (default: SYSTEM.ssp beside the .ssd)")
    export.set_defaults(run=_export_ssp)

    build = commands.add_parser("build-fmus", help="build every FMU and its manifest")
    build.add_argument("--out", default="fmus", help="output folder (default fmus/)")
    build.set_defaults(run=_build_fmus)

    waves = commands.add_parser("waves", help="the realised wave components of an irregular sea")
    waves.add_argument("csv", help="scenario CSV (see scenarios/README.md)")
    waves.add_argument("--id", required=True, help="scenario_id of the row")
    waves.add_argument("--out", required=True, metavar="FILE.csv", help="components CSV")
    waves.set_defaults(run=_waves)

    stats = commands.add_parser("stats", help="extreme statistics of a batch of irregular seas")
    stats.add_argument("dir", help="a folder written by floatover batch")
    stats.add_argument(
        "--group-by", default="hs,tp", help="columns that name a sea state (default hs,tp)"
    )
    stats.add_argument(
        "--exposure",
        type=_positive_float,
        default=10800.0,
        help="exposure E of the most probable maximum [s] (default 10800, 3 hours)",
    )
    stats.add_argument(
        "--limit",
        action="append",
        metavar="QUANTITY=VALUE",
        help="a not-to-exceed limit (lmu_force [N], dsu_force [N], impact_velocity [m/s], "
        "penetration [m]); repeatable",
    )
    stats.add_argument("--no-plot", action="store_true", help="no DIR/stats/*.png figures")
    stats.add_argument("--quiet", action="store_true", help="no progress bar")
    stats.set_defaults(run=_stats)

    op = commands.add_parser(
        "operability", help="allowable Hs per Tp from LMU, DSU and impact-velocity limits"
    )
    op.add_argument("study", nargs="?", help="study TOML (default: the embedded two-body study)")
    op.add_argument("--out", help="output folder (default results/STUDY_STEM)")
    _jobs(op, "worker processes (default: the number of cores)")
    op.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port)")
    op.add_argument("--resume", action="store_true", help="run only what is missing or changed")
    op.add_argument("--no-plot", action="store_true", help="no operability.png")
    op.add_argument(
        "--keep-records",
        action="store_true",
        help="a NetCDF record per realisation (runs/ID.nc, for floatover stats or plot on "
        "the folder); by default the study streams: summary.csv, elements.csv and "
        "runs/ID.json only",
    )
    op.add_argument("--quiet", action="store_true", help="no progress bar")
    op.set_defaults(run=_operability)

    report = commands.add_parser(
        "report", help="DIR/report.html: one self-contained page of a results folder"
    )
    report.add_argument("dir", help="a folder written by floatover batch, stats or operability")
    report.set_defaults(run=_report)

    bif = commands.add_parser("bifurcation", help="bifurcation diagram over a swept column")
    bif.add_argument("csv", help="scenario CSV, one row per value of the swept column")
    bif.add_argument("--sweep", required=True, help="the swept column, e.g. wave_period")
    bif.add_argument("--plot", required=True, metavar="FILE.png")
    bif.set_defaults(run=_bifurcation)
    return parser


def main(argv=None) -> int:
    # the solver's matrices are tiny: BLAS threads only spin and compete with the solver
    # (set before numpy is first imported; a value the user set is kept)
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv  # accepted anywhere on the line
    argv = [a for a in argv if a != "--debug"]
    if argv[:2] != ["hydro", "make"]:  # the BEM solver's dense matrices do use threads
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
    if not debug:  # a warning is one line, as an error is
        import warnings

        warnings.formatwarning = lambda message, *args, **kwargs: f"floatover: warning: {message}\n"
    parser = build_parser()
    args = parser.parse_args(argv)
    args.debug = debug
    args.argv = argv
    terminated = []

    def on_sigterm(signum, frame):  # stop as Ctrl-C does: keep what is done, say so
        terminated.append(signum)
        raise KeyboardInterrupt

    import signal
    import threading

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, on_sigterm)
    try:
        return args.run(args)
    except KeyboardInterrupt as exc:
        if debug:
            raise
        detail = str(exc).strip()
        what = "terminated" if terminated else "interrupted"
        print(f"floatover: {what}" + (f": {detail}" if detail else ""), file=sys.stderr)
        return 143 if terminated else 130
    except FloatoverError as exc:
        if debug:
            raise
        print(f"floatover: error: {exc}", file=sys.stderr)
        from orchestrator.master.slave import Slave

        if Slave.fatal:  # an FMU said Fatal: leave without running its libraries' teardown
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(1)
        return 1
    except BrokenPipeError:  # the reader went away (``floatover ... | head``): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except OSError as exc:  # a file that cannot be read or written, named by the OS
        if debug:
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        if exc.filename2:  # a copy or a rename: the second file is the one written
            where = f"{exc.filename2} (from {exc.filename}): "
        print(f"floatover: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())

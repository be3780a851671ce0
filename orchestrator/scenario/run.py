"""One scenario, run: the single entry the command line and the batch both use."""

from __future__ import annotations

import numpy as np

from floatover_fmu.models.scenario import Scenario
from orchestrator.master.defaults import DEFAULT_TOLERANCE

#: a coupled run whose label is marginal (orchestrator.scenario.results.marginal) is run again at
#: this factor times its tolerance, not below CONFIRM_FLOOR
CONFIRM_FACTOR = 0.01
CONFIRM_FLOOR = 1e-6


def run_scenario(
    scenario,
    *,
    mode="monolithic",
    tolerance=DEFAULT_TOLERANCE,
    lyapunov=False,
    steps_per_period=64,
    progress=False,
    confirm=True,
):
    """Run a scenario (a :class:`~floatover_fmu.models.scenario.Scenario` or a validated CSV
    row) with the exact monolithic solver or as a co-simulation of the FMUs; return the
    Recording and its summary (:func:`orchestrator.scenario.results.summarize`).

    ``lyapunov`` adds the largest Lyapunov exponent (monolithic only); ``progress`` shows a
    bar over the simulated time for long runs.

    ``confirm``: a co-simulation whose label is within 10x of its coupling error (label
    margin between 0.1 and 10) is run again at ``CONFIRM_FACTOR`` times the tolerance it
    ran at, and that run is returned, its summary saying so under ``confirmed``
    (``tolerance``, ``motion``, ``label_margin`` of the first run). Near a bifurcation
    the coupling error can settle the coupled run on a nearby orbit (the Fig. 15 stiff-LMU
    case: Poincare points repeating to 2e-4 of their range at tolerances of 1e-3 to 1e-4,
    to 1e-8 at 3e-5 and below), so a marginal label says little until a tighter run
    confirms or changes it. The tighter run starts from the first run's units' states
    ``RESTART_PERIODS`` periods before the end of its transient
    (:data:`orchestrator.scenario.cosim.RESTART_PERIODS`; ``restarted_at`` under
    ``confirmed``): its own transient at the tighter tolerance is those periods, long
    enough for the orbit's slowest decaying mode to settle onto the tighter run's (a
    Floquet multiplier of 0.93 leaves 7e-4 of a deviation after 100 periods), not the whole
    of it; a shorter transient is run again from the start."""
    from orchestrator.scenario.results import marginal, summarize

    sc = Scenario.from_row(scenario)
    if sc.operation == "mating" and mode == "coupled":
        return _mating_coupled(sc, tolerance, progress)
    if lyapunov and (sc.irregular or sc.operation == "mating"):
        import warnings

        warnings.warn(
            "--lyapunov needs a periodic forcing; an irregular sea or an operation in time "
            "has none (ignored)",
            stacklevel=2,
        )
        lyapunov = False
    if mode == "coupled":
        from orchestrator.scenario.coupled import run_coupled

        def run(tol, what="simulated", restart=None):
            bar = None
            if progress:
                from tqdm import tqdm

                t_end = sum(sc.record_time)
                bar = tqdm(
                    total=round(t_end - (restart.time if restart else 0.0)),
                    unit="s",
                    desc=f"{sc.scenario_id or sc.system} {what}",
                )
            t_from = restart.time if restart else 0.0
            try:
                return run_coupled(
                    sc,
                    tolerance=tol,
                    progress=None
                    if bar is None
                    else lambda t: bar.update(round(t - t_from) - bar.n),
                    restart=restart,
                    keep_restart=confirm and restart is None and not sc.irregular,
                )
            finally:
                if bar is not None:
                    bar.close()

        rec = run(tolerance)
        summary = summarize(rec, sc.scenario_id, warn_margin=not confirm)
        used, margin = rec.meta["tolerance"], summary.get("label_margin")
        if confirm and marginal(margin):
            tighter = max(used * CONFIRM_FACTOR, CONFIRM_FLOOR)
            if tighter >= used:  # at the floor already: say so as the summary would have
                return rec, summarize(rec, sc.scenario_id)
            import warnings

            warnings.warn(
                f"{sc.scenario_id or 'coupled run'}: the label {summary['motion']} is within "
                f"10x of the coupling error at a tolerance of {used:g} (label margin "
                f"{margin:.3g}): run again at {tighter:g} to confirm it",
                stacklevel=2,
            )
            first = {"tolerance": used, "motion": summary["motion"], "label_margin": margin}
            restart = getattr(rec, "restart", None)
            if restart is not None:  # its units' states, RESTART_PERIODS before the transient ends
                first["restarted_at"] = restart.time
            rec = run(tighter, "confirmed", restart)
            summary = summarize(rec, sc.scenario_id)
            summary["confirmed"] = first
            rec.meta["confirmed"] = first
        return rec, summary
    from threadpoolctl import threadpool_limits

    from floatover_fmu.models.reference import build_system, run_reference

    # BLAS on one thread, as the command line, the batch workers and the co-simulation run
    # it: the solver's matrices are small, and the threads' order of summation would make an
    # irregular sea's near-grazing contacts differ with the thread count (1.4e-4 on the
    # largest LMU force of a three-hour heave-roll-pitch sea, 6,700 impacts against 6,693)
    with threadpool_limits(limits=1, user_api="blas"):
        rec = run_reference(sc, steps_per_period=steps_per_period, progress=progress)
    lam = None
    if lyapunov:
        from floatover_fmu.models.lyapunov import largest_lyapunov

        system, period, _ = build_system(sc)
        x0 = np.zeros(system.n)
        x0[0], x0[system.names.index("v") if "v" in system.names else 1] = sc.z0, sc.v0
        lam = largest_lyapunov(system, x0, period, rec.meta["step"], transient=sc.transient_periods)
    return rec, summarize(rec, sc.scenario_id, lyapunov=lam)


def _mating_coupled(sc, tolerance, progress):
    """A jacking operation co-simulated (:mod:`orchestrator.scenario.mating`); the summary as
    a monolithic run's."""
    from orchestrator.scenario.mating import run_mating_coupled
    from orchestrator.scenario.results import summarize

    rec = run_mating_coupled(sc, tolerance=tolerance, progress=progress)
    return rec, summarize(rec, sc.scenario_id)

"""One scenario, run: the single entry the command line and the batch both use."""

from __future__ import annotations

import numpy as np

from floatover_fmu.models.scenario import Scenario
from orchestrator.defaults import DEFAULT_TOLERANCE


def run_scenario(
    scenario,
    *,
    mode="monolithic",
    tolerance=DEFAULT_TOLERANCE,
    lyapunov=False,
    steps_per_period=64,
    progress=False,
):
    """Run a scenario (a :class:`~floatover_fmu.models.scenario.Scenario` or a validated CSV
    row) with the exact monolithic solver or as a co-simulation of the FMUs; return the
    Recording and its summary (:func:`orchestrator.results.summarize`).

    ``lyapunov`` adds the largest Lyapunov exponent (monolithic only); ``progress`` shows a
    bar over the simulated time for long runs."""
    from orchestrator.results import summarize

    sc = Scenario.from_row(scenario)
    if lyapunov and sc.irregular:
        import warnings

        warnings.warn(
            "--lyapunov needs a periodic forcing; an irregular sea has none (ignored)",
            stacklevel=2,
        )
        lyapunov = False
    if mode == "coupled":
        from orchestrator.coupled import run_coupled

        if sc.positioned:
            from orchestrator.positioned import run_positioned as run_coupled

        bar = None
        if progress:
            from tqdm import tqdm

            t_end = sum(sc.record_time)
            bar = tqdm(
                total=round(t_end), unit="s", desc=f"{sc.scenario_id or sc.system} simulated"
            )
        try:
            rec = run_coupled(
                sc,
                tolerance=tolerance,
                progress=None if bar is None else lambda t: bar.update(round(t) - bar.n),
            )
        finally:
            if bar is not None:
                bar.close()
        return rec, summarize(rec, sc.scenario_id)
    from floatover_fmu.models.reference import build_system, run_reference

    rec = run_reference(sc, steps_per_period=steps_per_period, progress=progress)
    lam = None
    if lyapunov:
        from floatover_fmu.models.lyapunov import largest_lyapunov

        system, period, _ = build_system(sc)
        x0 = np.zeros(system.n)
        x0[0], x0[system.names.index("v") if "v" in system.names else 1] = sc.z0, sc.v0
        lam = largest_lyapunov(system, x0, period, rec.meta["step"], transient=sc.transient_periods)
    return rec, summarize(rec, sc.scenario_id, lyapunov=lam)

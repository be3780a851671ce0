"""The monolithic reference run: one scenario in, recorded time series and events out.

This is the one narrow function through which the orchestrator reaches the monolithic
models (:func:`run_reference`). Its input is a :class:`~floatover_fmu.models.scenario.Scenario`
(or a validated CSV row, parsed into one), its output a
:class:`~floatover_fmu.recording.Recording` of plain pandas tables that the analysis reads,
the same as for a co-simulation.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from floatover_fmu.models import systems
from floatover_fmu.models.assembly import radiation
from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.scenario import Scenario
from floatover_fmu.recording import Recording, check_memory, record_decimation

__all__ = ["Recording", "build_system", "run_reference", "warm_radiation"]


def warm_radiation(scenario):
    """Fit (and cache in this process) the radiation model a scenario will use."""
    sc = Scenario.from_row(scenario)
    if sc.system == "andreaus":
        return
    if sc.dofs != "heave":
        from floatover_fmu.hydro.cache import cached_matrix_fit
        from floatover_fmu.models.layout import hydro_name
        from floatover_fmu.models.rigid import DOF_SETS

        cached_matrix_fit(hydro_name(sc), sc.ssm_order, sc.cutoff, dofs=DOF_SETS[sc.dofs])
    else:
        radiation(sc.hydro, sc.ssm_order, sc.cutoff)


def build_system(scenario):
    """The system, its period [s] and the derived quantities of a scenario: the Andreaus
    oscillator here, every floating system by :func:`floatover_fmu.models.layout.build`."""
    sc = Scenario.from_row(scenario)
    period = sc.period
    if sc.system == "andreaus":
        omega = 2 * np.pi / period
        excitation = WaveExcitation.harmonic_force(float(sc.force_amplitude), omega, sc.wave_phase)
        law = systems.Andreaus(sc.body_mass, sc.k1, sc.k2, sc.b1, sc.b2, sc.delta)
        return systems.andreaus(law, excitation), period, {"omega": omega}
    from floatover_fmu.models import layout

    return layout.build(sc)


def run_reference(
    scenario, *, steps_per_period: int = 64, max_step: float | None = None, progress=False
) -> Recording:
    """Simulate one scenario with the exact monolithic solver.

    The grid step is ``T / N`` with N a multiple of ``steps_per_period`` such that the
    step is at most ``max_step`` (default: 1/8 of the shortest natural period of the
    contact mode), so that sections at phase 0.25, 0.5, 0.75 of the period fall on the grid.
    ``n_periods`` periods are recorded after ``transient_periods``. A recording that would
    not fit in memory is refused before the run (:class:`RecordingTooLarge`); ``progress``
    shows a bar over the simulated time for runs of more than a million steps.
    """
    t_wall = time.perf_counter()
    sc = Scenario.from_row(scenario)
    if sc.operation == "mating":
        return run_mating(sc, progress=progress)
    system, period, derived = build_system(sc)
    if max_step is None:
        stiffest = system.all_closed() if hasattr(system, "all_closed") else 1
        lam = np.linalg.eigvals(system.physical(stiffest))
        fastest = np.max(np.abs(lam.imag)) if np.any(lam.imag) else np.max(np.abs(lam))
        max_step = 2 * np.pi / fastest / 8 if fastest > 0 else period
    n = steps_per_period * max(1, int(np.ceil(period / steps_per_period / max_step)))
    h = period / n
    transient_time, record_time = sc.record_time
    # the record starts on the grid: whole steps of transient and of record
    transient, periods = transient_time / period, record_time / period
    n_record = int(round(periods * n))
    # a record too long for the memory is decimated, by a factor that keeps the quarter
    # periods (the Poincare sections) on it; refused only if 4 points per period do not fit
    what = f"duration={record_time:g}" if sc.irregular else f"n_periods={sc.n_periods}"
    every = record_decimation(n_record + 1, system.n + 8, n)
    if every > 1:
        import warnings

        warnings.warn(
            f"{what}: the record keeps every {every}th of the {n} steps per "
            "period to fit in memory (contact peaks and events stay exact)",
            stacklevel=2,
        )
    check_memory(
        n_record // every + 1,
        system.n + 8,
        what,
        detail=f", {n // every} per period" if every > 1 else "",
    )
    x0 = np.zeros(system.n)
    x0[0], x0[system.names.index("v") if "v" in system.names else 1] = sc.z0, sc.v0
    t_start = round(transient * n) * h
    t_end = t_start + n_record * h
    bar = None
    if progress and (transient + periods) * n > 1_000_000:
        from tqdm import tqdm

        bar = tqdm(total=round(t_end), unit="s", desc=f"{sc.scenario_id or sc.system} simulated")
    try:
        traj = system.simulate(
            x0,
            t_end,
            h,
            record_from=t_start,
            progress=None if bar is None else lambda t: bar.update(round(t) - bar.n),
            record_every=every,
        )
    finally:
        if bar is not None:
            bar.close()
    real = derived.pop("realisation", None)
    meta = {"scenario": sc.as_row(), **derived, "step": h, "record_step": h * every}
    waves = None if real is None else components_table(real, system.excitation, sc, system)
    if sc.system == "andreaus":
        series, events = _record_andreaus(system, traj, float(traj.t[-1]))
    else:
        from floatover_fmu.models.layout import record

        series, events, tables = record(system, traj, float(traj.t[-1]), real)
        meta.update(tables)
    meta["wall_time_s"] = time.perf_counter() - t_wall
    return Recording(series=series, events=events, period=period, meta=meta, waves=waves)


def _record_andreaus(system, traj, t_end):
    """The Andreaus oscillator's series and events: its obstacle's force and penetration,
    and each contact's exact peaks."""
    from floatover_fmu.models.piecewise import contact_peaks

    law = system.law
    data = {name: traj.x[:, i] for i, name in enumerate(system.names)}
    contact = traj.mode.astype(bool)
    data["contact"] = contact
    x, v = traj.x[:, 0], traj.x[:, 1]
    data["z_impact"], data["v_impact"] = x, v
    data["lmu_force"] = law.force(x, v, contact)
    data["penetration"] = np.where(contact, law.penetration(x), 0.0)
    series = pd.DataFrame(data, index=pd.Index(traj.t, name="t"))
    force_row, depth_row, offsets = law.rows(system.n, 0)
    peaks = contact_peaks(system, traj, [np.vstack([force_row, depth_row])], [offsets], t_end)
    ev = traj.events
    events = pd.DataFrame(
        {
            "t": [e.t for e in ev],
            "kind": ["penetration" if e.direction > 0 else "separation" for e in ev],
            "z": [e.state[0] for e in ev],
            "v": [e.state[1] for e in ev],
            "peak_force": peaks[:, 0] if len(ev) else [],
            "peak_penetration": peaks[:, 1] if len(ev) else [],
        }
    )
    return series, events


def components_table(real, excitation, sc=None, system=None) -> pd.DataFrame:
    """The realised components: ``omega`` [rad/s], ``amplitude`` [m], ``phase`` [rad], and
    the heave force's ``force_amplitude_heave`` [N] and ``force_phase_heave`` [rad], so that
    ``F(t) = sum force_amplitude cos(omega t + force_phase)``. With the scenario ``sc``, the
    target spectrum at each component's frequency, ``target_spectrum`` [m^2 s/rad] (NaN for
    a sea given by components or an elevation); with the run's ``system``, the heave RAO of
    its free (no-contact) mode there, ``heave_rao`` [m/m]: what a figure of the response
    spectrum draws, stored with the run so that figures never rebuild the model."""
    from floatover_fmu.models.sea import target_spectrum

    x = excitation.X[:, 0]
    table = {
        "omega": real.omega,
        "amplitude": real.amplitude,
        "phase": real.phase,
        "force_amplitude_heave": real.amplitude * np.abs(x),
        "force_phase_heave": np.mod(real.phase - np.angle(x), 2 * np.pi),
    }
    if sc is not None:
        spectrum = target_spectrum(sc)
        table["target_spectrum"] = (
            np.full(len(real.omega), np.nan) if spectrum is None else spectrum(real.omega)
        )
    if system is not None:
        row = np.zeros(system.n)
        row[0] = 1.0
        table["heave_rao"] = np.abs(systems.transfer(system, real.omega, row)) * np.abs(x)
    return pd.DataFrame(table)


def run_mating(sc, *, progress=False) -> Recording:
    """A mating scenario (:mod:`floatover_fmu.models.mating`) run exactly: its Recording,
    ``meta["mating"]`` the key figures and ``meta["operation"] = "mating"``."""
    from floatover_fmu.models.layout import tables
    from floatover_fmu.models.mating import check_end, from_scenario, record, simulate, step

    t_wall = time.perf_counter()
    model, derived = from_scenario(sc)
    period = sc.period
    h = step(model, period)
    t_end = model.lowering.start + float(sc.lowering_duration)
    check_end(model, sc.end_clearance, t_end)
    check_memory(
        int(t_end / h) + 1, model.n_physical + 4 * len(model.contact_names), "lowering_duration"
    )
    bar = None
    if progress and t_end / h > 200_000:
        from tqdm import tqdm

        bar = tqdm(total=round(t_end), unit="s", desc=f"{sc.scenario_id or 'mating'} simulated")
    try:
        run = simulate(
            model,
            t_end,
            h,
            end_clearance=sc.end_clearance,
            progress=None if bar is None else lambda t: bar.update(round(t) - bar.n),
        )
        if bar is not None:  # the end clearance reached before lowering_duration: done
            bar.total = bar.n
            bar.refresh()
    finally:
        if bar is not None:
            bar.close()
    real = derived.pop("realisation", None)
    series, events, figures = record(run, model.wave)
    meta = {
        "scenario": sc.as_row(),
        **derived,
        "operation": "mating",
        "step": h,
        "record_step": h,
        "mating": figures,
    }
    meta.update(tables(model))  # the legs and DSUs, as a snapshot run's
    for item, preload in zip(meta["dsus"], model.preload, strict=True):
        item["preload"] = float(preload)
    waves = None if real is None else components_table(real, model.wave, sc)
    meta["wall_time_s"] = time.perf_counter() - t_wall
    return Recording(series=series, events=events, period=period, meta=meta, waves=waves)

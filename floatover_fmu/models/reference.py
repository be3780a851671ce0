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
from floatover_fmu.models.assembly import floating, radiation, scenario_wave, sea_state
from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.scenario import Scenario
from floatover_fmu.models.systems import ParameterError
from floatover_fmu.recording import Recording, check_memory, record_decimation

__all__ = ["Recording", "build_system", "run_reference", "warm_radiation"]


def warm_radiation(scenario):
    """Fit (and cache in this process) the radiation model a scenario will use."""
    sc = Scenario.from_row(scenario)
    if sc.system == "andreaus":
        return
    if sc.dofs == "heave_roll_pitch":
        from floatover_fmu.hydro.cache import cached_matrix_fit
        from floatover_fmu.models.layout import hydro_name

        cached_matrix_fit(hydro_name(sc), sc.ssm_order, sc.cutoff)
    else:
        radiation(sc.hydro, sc.ssm_order, sc.cutoff)


def contact_law(sc: Scenario):
    """The obstacle of the scenario's system: the Andreaus stop or the LMU."""
    if sc.system == "andreaus":
        return systems.Andreaus(sc.body_mass, sc.k1, sc.k2, sc.b1, sc.b2, sc.delta)
    return systems.Contact(sc.k_lmu, sc.b_lmu, sc.gap)


def build_system(scenario):
    """The system, its period [s] and the derived quantities of a scenario."""
    sc = Scenario.from_row(scenario)
    period = sc.period
    omega = 2 * np.pi / period
    derived = {"omega": omega}
    if sc.system == "andreaus":
        excitation = WaveExcitation.harmonic_force(float(sc.force_amplitude), omega, sc.wave_phase)
        return systems.andreaus(contact_law(sc), excitation), period, derived
    if sc.positioned:
        from floatover_fmu.models import layout

        return layout.build(sc)
    db, fit = radiation(sc.hydro, sc.ssm_order, sc.cutoff)
    if sc.irregular:
        excitation, real = sea_state(db, sc)
        derived.update(
            realisation=real,
            lost_energy_fraction=real.lost_energy_fraction,
            n_components=excitation.n_components,
            hs=real.hs,
        )
    else:
        excitation = scenario_wave(db, sc, omega)
    body = floating(db, fit, sc.body_mass, sc.added_mass_inf, sc.k_hydrostatic)
    derived.update(
        force_amplitude=excitation.nominal_force(),
        added_mass_inf=body.added_mass_inf,
        k_hydrostatic=body.stiffness,
        ssm_order=fit.report.order,
        hydro=db.source,
    )
    if sc.system == "two_body":
        deck = systems.Deck(sc.m_deck, sc.k_dsu, sc.dsu_damping_ratio)
        derived["b_dsu"] = deck.b_dsu
        mooring = systems.Mooring(sc.k_mooring or 0.0, sc.c_mooring or 0.0)
        system = systems.two_body(body, deck, contact_law(sc), excitation, mooring=mooring)
        return system, period, derived
    if sc.system == "free_decay":
        return systems.free_body(body), period, derived
    if sc.system == "one_body":
        return systems.one_body(body, contact_law(sc), excitation), period, derived
    raise ParameterError(
        f"system={sc.system!r} is not one of one_body, two_body, andreaus, free_decay"
    )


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
    if sc.positioned:
        from floatover_fmu.models.layout import record

        series, events, tables = record(system, traj, float(traj.t[-1]), real)
        meta.update(tables, wall_time_s=time.perf_counter() - t_wall)
        return Recording(series=series, events=events, period=period, meta=meta, waves=waves)
    z_index = system.names.index("z_deck") if "z_deck" in system.names else 0
    data = {name: traj.x[:, i] for i, name in enumerate(system.names)}
    data["contact"] = traj.mode.astype(bool)
    series = pd.DataFrame(data, index=pd.Index(traj.t, name="t"))
    if real is not None:
        series["eta"] = real.elevation(traj.t)
    series["z_impact"] = traj.x[:, z_index]
    series["v_impact"] = traj.x[:, z_index + 1]
    law = contact_law(sc)
    contact = traj.mode.astype(bool)
    z, v = series["z_impact"].to_numpy(), series["v_impact"].to_numpy()
    series["lmu_force"] = law.force(z, v, contact)
    series["penetration"] = np.where(contact, law.penetration(z), 0.0)
    if sc.system == "two_body":
        deck = systems.Deck(sc.m_deck, sc.k_dsu, sc.dsu_damping_ratio)
        series["dsu_force"] = deck.force_on_barge(
            series["z"], series["v"], series["z_deck"], series["v_deck"]
        )
    events = pd.DataFrame(
        {
            "t": [e.t for e in traj.events],
            "kind": ["penetration" if e.direction > 0 else "separation" for e in traj.events],
            "z": [e.state[z_index] for e in traj.events],
            "v": [e.state[z_index + 1] for e in traj.events],
        }
    )
    events["peak_force"], events["peak_penetration"] = _contact_peaks(
        law, system, traj, z_index, float(series.index[-1])
    )
    meta["wall_time_s"] = time.perf_counter() - t_wall
    return Recording(series=series, events=events, period=period, meta=meta, waves=waves)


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


def _contact_peaks(law, system, traj, z_index, t_end):
    """Exact peak mating force [N] and penetration [m] of each contact, on its penetration
    row (NaN on separations): the maxima of linear functions of the state over the contact,
    from the contact mode's exact solution (not the recording grid)."""
    force_row, depth_row, (f_off, d_off) = law.rows(system.n, z_index)
    peaks_f = np.full(len(traj.events), np.nan)
    peaks_d = np.full(len(traj.events), np.nan)
    ends = [e.t for e in traj.events[1:]] + [t_end]
    starts = [i for i, e in enumerate(traj.events) if e.direction > 0 and ends[i] - e.t > 0]
    if starts:
        peaks = system.maxima(
            np.array([traj.events[i].state for i in starts]),
            np.array([traj.events[i].t for i in starts]),
            np.array([ends[i] - traj.events[i].t for i in starts]),
            1,
            np.vstack([force_row, depth_row]),
        )
        peaks_f[starts] = peaks[:, 0] + f_off
        peaks_d[starts] = peaks[:, 1] + d_off
    return peaks_f, peaks_d

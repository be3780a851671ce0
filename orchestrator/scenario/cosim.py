"""One scenario's co-simulation, for every system: where the FMUs are built, the runner
(:func:`execute`: tolerance, master, observers, the record from the transient's end) and
the sea's parameters of a barge unit. :func:`orchestrator.scenario.coupled.run_coupled`
runs every system through it, by the system's :class:`Plan`: the heave systems'
(:mod:`orchestrator.scenario.coupled`) and a layout's (:mod:`orchestrator.scenario.positioned`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from orchestrator.master.algorithm import EventLocatingAlgorithm
from orchestrator.master.execution import Execution
from orchestrator.master.observers import EventRecorder, StepRecorder, TimeSeriesRecorder
from orchestrator.scenario.results import refined_max

#: the coupling tolerance in contact, relative to the tolerance elsewhere, for every
#: system: the heave systems' labels near a period doubling need it, and so does the
#: one-body heave-roll-pitch system at 150 deg, whose co-simulation at the plain tolerance
#: settles on a periodic orbit of the same label with per-leg peaks 40 % off
CONTACT_FACTOR = 0.3

#: the largest coupling tolerance of a deck on undamped DSUs
UNDAMPED_TOLERANCE = 1e-5


class Restart(NamedTuple):
    """Every unit's serialized state at ``time`` [s] of a run: where a run of the same
    system may start instead of at 0 (:func:`execute`)."""

    time: float
    states: dict


#: a run that may be confirmed keeps its units' states this many periods before the end of
#: its transient (or at its start, for a shorter transient): the confirmation starts there,
#: and its own transient at the tighter tolerance is these periods, not the whole of it
RESTART_PERIODS = 100


class Executed(NamedTuple):
    """A co-simulation's record from the end of the transient on: the recording, the
    events, the values after every accepted step, its run figures (``fmu_sha256``,
    the tolerance used, steps, rejections, passes), and the units' states kept for a
    restart (:class:`Restart`, or None)."""

    frame: pd.DataFrame
    events: pd.DataFrame
    steps: pd.DataFrame
    meta: dict
    restart: Restart | None = None


class Plan(NamedTuple):
    """What a scenario's co-simulation runs, reads and records, for every system: the
    system and its units' parameters, the coupling signals' nominal sizes, the columns
    recorded on the grid and the ``fine`` ones after every accepted step (for the peaks),
    the DSUs' damping ratios (the tolerance's bound), and ``record(executed)`` that makes
    the monolithic run's ``(series, events, meta, waves)`` of the run
    (:func:`orchestrator.scenario.coupled.run_coupled`)."""

    system: object
    params: dict
    nominal: dict
    columns: list
    fine: list
    damping_ratios: list
    record: object


def execute(
    system,
    sc,
    params,
    nominal,
    columns,
    fine,
    *,
    tolerance,
    damping_ratios,
    contact_factor=CONTACT_FACTOR,
    time_tol,
    records_per_period,
    progress=None,
    restart=None,
    keep_restart=False,
) -> Executed:
    """Run ``system`` over scenario ``sc``'s transient and record with the event-locating
    master: ``columns`` recorded at ``records_per_period`` points per period, ``fine``
    after every accepted step of the analysed periods (for the peaks). The tolerance is
    ``coupling_tolerance`` of the one asked for and the DSUs' ``damping_ratios``,
    ``contact_factor`` times it in contact.

    ``restart`` (a :class:`Restart` of a run of the same system) starts the run at its
    time from its states; ``keep_restart`` keeps one, ``RESTART_PERIODS`` periods before
    the transient's end (whole periods: on the record grid), in the result's ``restart``
    (None when that is the start, or when a unit cannot serialize its state)."""
    period = sc.period
    transient_time, record_time = sc.record_time
    algorithm = scenario_algorithm(period, tolerance, damping_ratios, time_tol, contact_factor)
    tolerance = algorithm.tolerance
    start = transient_time - 1e-9
    recorder, events = TimeSeriesRecorder(columns), EventRecorder()
    steps = StepRecorder(fine, after=start)
    t0 = 0.0 if restart is None else restart.time
    keep_at = None
    if keep_restart and restart is None:
        keep_at = max(0.0, transient_time - RESTART_PERIODS * period)
        keep_at = period * round(keep_at / period) if keep_at > 0 else None
    kept = None
    interval = period / records_per_period
    with Execution(
        system,
        algorithm,
        [recorder, events, steps],
        parameters=params,
        nominal=nominal,
        start_time=t0,
    ) as ex:
        if restart is not None:
            ex.restore(restart.states)
        if keep_at is not None and not all(
            s.description.coSimulation.canSerializeFMUstate for s in ex.slaves.values()
        ):
            keep_at = None  # a unit that cannot serialize its state: a confirmation runs whole
        # one record grid over the transient and the analysed periods: a change of step
        # pattern between them kicks the orbit's slowly decaying modes (at T = 25 s a
        # Floquet multiplier near -0.93 kept alternating Poincare points in the record)
        if keep_at is not None:
            ex.simulate_until(keep_at, interval, progress=progress)
            kept = Restart(ex.time, ex.snapshot())
        ex.simulate_until(transient_time + record_time, interval, progress=progress)
        loaded = ex.fmu_sha256
    stats = algorithm.stats
    frame, ev, at_steps = recorder.frame(), events.frame(), steps.frame()
    meta = {
        "fmu_sha256": loaded,
        "tolerance": tolerance,
        "accepted_steps": stats.accepted,
        "rejected_error": stats.rejected_error,
        "rejected_event": stats.rejected_event,
        "iterations": stats.iterations,
    }
    if restart is not None:
        meta["restarted_at"] = restart.time
    return Executed(
        frame[frame.index >= start],
        ev[ev["t"] >= start].reset_index(drop=True),
        at_steps[at_steps.index >= start],
        meta,
        kept,
    )


def scenario_algorithm(
    period, tolerance, damping_ratios, time_tol, contact_factor=CONTACT_FACTOR
) -> EventLocatingAlgorithm:
    """The event-locating master of a scenario's run: the tolerance of
    :func:`coupling_tolerance`, ``contact_factor`` times it in contact, steps from
    ``period / 1000`` up to ``period / 16``."""
    tolerance = coupling_tolerance(tolerance, damping_ratios)
    return EventLocatingAlgorithm(
        tolerance,
        contact_tolerance=tolerance * contact_factor,
        max_step=period / 16,
        min_step=1e-7,
        initial_step=period / 1000,
        time_tol=time_tol,
    )


def coupling_tolerance(tolerance, damping_ratios) -> float:
    """The tolerance a run uses: the one asked for, but no more than
    ``UNDAMPED_TOLERANCE`` when a DSU has no damping (``damping_ratios``: the DSUs' mu,
    empty without a deck). The deck's mode on undamped DSUs is neutral: each step's
    coupling error shifts its phase and nothing damps it out, so the errors add up over
    the run (Fig. 15 with mu = 0 at 1e-3: peaks 6 % and 21 % off after 230 periods; at
    1e-5, 0.04 % and 0.13 %, in 2.5 times the time)."""
    if any(mu == 0 for mu in damping_ratios) and tolerance > UNDAMPED_TOLERANCE:
        import warnings

        warnings.warn(
            f"a DSU is undamped (dsu_damping_ratio = 0): coupled at a tolerance of "
            f"{UNDAMPED_TOLERANCE:g}, not {tolerance:g} (its neutral mode adds up the "
            "coupling errors)",
            stacklevel=3,
        )
        return UNDAMPED_TOLERANCE
    return tolerance


def signal_units(system, described=None) -> dict:
    """The SI unit of every coupling signal, ``{(unit, connector): unit}``, from the model
    description of the unit it comes from (``described``: each unit's variables by name,
    when they have been read already)."""
    if described is None:
        from orchestrator.master.slave import model_description

        described = {
            name: {v.name: v for v in model_description(comp.source).modelVariables}
            for name, comp in system.components.items()
        }
    units = {
        (name, var): v.unit for name, variables in described.items() for var, v in variables.items()
    }
    return {
        (c.start_element, c.start_connector): units.get((c.start_element, c.start_connector))
        for c in system.connections
    }


def nominal_sizes(sc, excitation, buoyancy, arm, units) -> dict:
    """The nominal size of each coupling signal, by its unit (``units``, from
    :func:`signal_units`): a force of the wave's size (its amplitude, or a sea's
    significant force amplitude ``2 sqrt(2 m0_F)``), the heave it causes on the
    hydrostatic spring ``buoyancy[0, 0]`` and the velocity of that heave; with roll and
    pitch, an angle (the larger of the wave moments' static roll or pitch and the heave
    over the legs' lever ``arm``), a moment, and their rates
    (:func:`~floatover_fmu.models.defaults.nominal_by_unit`). The master holds each
    signal's coupling error relative to its size."""
    from floatover_fmu.models.defaults import nominal_by_unit

    n_dofs = excitation.X.shape[1]
    force = excitation.nominal_force(0)
    if sc.irregular:
        force = 2.0 * np.sqrt(np.sum(np.abs(excitation.phasors(0)) ** 2))
    force = max(force, 1.0)
    k_heave = float(buoyancy[0, 0])
    omega = 2 * np.pi / sc.period
    rotations = {}
    if n_dofs >= 3:  # heave, roll and pitch first (six DOFs: surge and sway in m)
        moments = [excitation.nominal_force(d) for d in (1, 2)]
        statics = (m / float(buoyancy[d, d]) for m, d in zip(moments, (1, 2), strict=True))
        rotations = {
            "arm": arm,
            "angle": max(force / k_heave / arm, *statics),
            "moment": max(force * arm, *moments),
        }
    by_unit = nominal_by_unit(force, k_heave, omega, **rotations)
    return {key: by_unit[unit] if unit in SIZED else 1.0 for key, unit in units.items()}


#: the units of the coupling signals :func:`nominal_sizes` sizes; a force's or a moment's
#: rate (a Hermite pair's derivative input) is held relative to its largest value so far
#: (nominal 1), as the reference results were made: its size at the wave's frequency
#: moves the coupled fixture's figures by 7e-4
SIZED = ("m", "m/s", "N", "rad", "rad/s", "N m")


def closure_peaks(times, kinds, steps, force, depth):
    """Each closure's peak force [N] and penetration [m], on its penetration event (NaN on
    separations): the largest value at the accepted steps ``steps`` [s] between the
    penetration and the next separation (``times``, ``kinds``: one contact's events),
    refined by a parabola (the steps are short where the contact is)."""
    times, kinds = np.asarray(times), np.asarray(kinds)
    peaks_f, peaks_d = np.full(len(times), np.nan), np.full(len(times), np.nan)
    for i in np.flatnonzero(kinds == "penetration"):
        later = times[(kinds == "separation") & (times > times[i])]
        t_out = later[0] if later.size else np.inf
        inside = (steps >= times[i] - 1e-12) & (steps <= t_out + 1e-12)
        if inside.any():
            peaks_f[i] = refined_max(steps[inside], force[inside])
            peaks_d[i] = refined_max(steps[inside], depth[inside])
    return peaks_f, peaks_d


#: the shipped systems: units as (name, FMU, parameters), and connections
def fmu_dir() -> Path:
    """Where FMUs are built on demand: ``$FLOATOVER_FMU_DIR`` or a per-user cache."""
    env = os.environ.get("FLOATOVER_FMU_DIR")
    if env:
        return Path(env)
    from floatover_fmu.hydro.cache import cache_dir
    from orchestrator import __version__

    return cache_dir() / f"fmus-{__version__}"


def floatover_fmus() -> Path:
    """The folder of floatover's own FMUs, built there first when missing or stale."""
    from floatover_fmu.build import ensure_fmus

    return ensure_fmus(fmu_dir())


def switched(name, value, switch) -> dict:
    """A unit's value and its Boolean switch: ``{switch: True}`` for a Scenario's None
    (from the database, automatic, the band's own), else the value with the switch off."""
    if value is None:
        return {switch: True}
    return {name: float(value), switch: False}


def _band(sc) -> dict:
    if sc.omega_min is None and sc.omega_max is None:
        return {"band_from_spectrum": True}
    return {
        **switched("omega_min", sc.omega_min, "band_from_spectrum"),
        **switched("omega_max", sc.omega_max, "band_from_spectrum"),
    }


def sea_parameters(sc) -> dict:
    """A Barge unit's parameters of a scenario's irregular sea (no swell is hs_swell 0; the
    wave file's path made absolute)."""

    return {
        "sea": sc.sea,
        "hs": float(sc.hs or 0.0),
        "tp": float(sc.tp or 10.0),
        "gamma": float(sc.gamma),
        "seed": int(sc.seed),
        "n_components": int(sc.n_components),
        **_band(sc),
        "wave_file": str(Path(sc.wave_file).resolve()) if sc.wave_file else "",
        "hs_swell": float(sc.hs_swell or 0.0),
        "tp_swell": float(sc.tp_swell or 16.0),
        "gamma_swell": float(sc.gamma_swell),
        "wave_heading": float(sc.wave_heading),
        "wave_height": 0.0,
    }


def barge_parameters(sc) -> dict:
    """The heave Barge unit's parameters of a scenario: its body's mass, the database, the
    wave or sea; what the Scenario holds as None (from the database, automatic) is the
    unit's Boolean switch beside the value."""
    from floatover_fmu.models.excitation import format_components

    barge = {
        "mass": sc.body_mass,
        "hydro": sc.hydro,
        "wave_height": float(sc.wave_height),
        "wave_period": sc.period,
        "wave_phase": float(sc.wave_phase),
        **switched("force_amplitude", sc.force_amplitude, "force_from_wave"),
        **switched("added_mass_inf", sc.added_mass_inf, "added_mass_inf_from_database"),
        **switched("k_hydrostatic", sc.k_hydrostatic, "k_hydrostatic_from_database"),
        **switched("ssm_order", sc.ssm_order, "ssm_order_automatic"),
        "z0": float(sc.z0),
        "v0": float(sc.v0),
    }
    if sc.components:
        barge["wave_components"] = format_components(*zip(*sc.components, strict=True))
    if sc.irregular:
        barge.update(sea_parameters(sc))
    return barge

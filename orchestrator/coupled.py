"""Scenarios run as co-simulations of the FMUs: the shipped SSP systems, and the runner.

The shipped systems (``one_body.ssd``, ``two_body.ssd``, ``two_body_mooring.ssd``) are
written next to the built FMUs by :func:`system_files`; the copies in the repository's
``fmus/`` are the same files. :func:`run_coupled` maps a scenario row onto the units'
parameters, runs the system with the event-locating algorithm and returns a
:class:`~floatover_fmu.models.reference.Recording` with the monolithic run's columns, so
the analysis treats both alike.
"""

from __future__ import annotations

import functools
import math
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.algorithm import DEFAULT_TOLERANCE, EventLocatingAlgorithm
from orchestrator.execution import Execution
from orchestrator.observers import EventRecorder, StepRecorder, TimeSeriesRecorder
from orchestrator.results import refined_max
from orchestrator.system import read_ssd, write_ssd

#: the shipped systems: units as (name, FMU, parameters), and connections
_SYSTEMS = {
    "one_body": (
        [("Barge", "Barge", {"mass": 6.61e7}), ("LMU", "LMUContact", {})],
        [
            ("Barge", "z", "LMU", "z_carrier"),
            ("Barge", "v", "LMU", "v_carrier"),
            ("LMU", "F_lmu", "Barge", "F_deck"),
        ],
    ),
    "two_body": (
        [("Barge", "Barge", {"mass": 4.59e7}), ("Deck", "Deck", {})],
        [
            ("Barge", "z", "Deck", "z_barge"),
            ("Barge", "v", "Deck", "v_barge"),
            ("Deck", "F_dsu", "Barge", "F_deck"),
        ],
    ),
    "two_body_mooring": (
        [
            ("Barge", "Barge", {"mass": 4.59e7}),
            ("Deck", "Deck", {}),
            ("Mooring", "Mooring", {"k_mooring": 5e6}),
        ],
        [
            ("Barge", "z", "Deck", "z_barge"),
            ("Barge", "v", "Deck", "v_barge"),
            ("Deck", "F_dsu", "Barge", "F_deck"),
            ("Barge", "z", "Mooring", "z"),
            ("Barge", "v", "Mooring", "v"),
            ("Mooring", "F_mooring", "Barge", "F_mooring"),
        ],
    ),
}
SYSTEM_NAMES = tuple(_SYSTEMS)


@functools.cache
def system_definition(name) -> tuple[list, list]:
    """A shipped system as :func:`~orchestrator.system.write_ssd` takes it: components
    ``(name, source, connectors, parameters)``, with each FMU's inputs and outputs (type
    and unit) from its slave's own declarations, and the connections."""
    from floatover_fmu.build import ports

    comps, conns = _SYSTEMS[name]
    return [(n, f"{fmu}.fmu", ports(fmu), p) for n, fmu, p in comps], list(conns)


def write_systems(out) -> dict:
    """Write the shipped ``.ssd`` files into ``out``; return their paths by name."""
    out = Path(out)
    return {
        name: write_ssd(out / f"{name}.ssd", name, *system_definition(name))
        for name in SYSTEM_NAMES
    }


def fmu_dir() -> Path:
    """Where FMUs are built on demand: ``$FLOATOVER_FMU_DIR`` or a per-user cache."""
    env = os.environ.get("FLOATOVER_FMU_DIR")
    if env:
        return Path(env)
    from orchestrator import __version__

    return (
        Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
        / "floatover"
        / (f"fmus-{__version__}")
    )


def floatover_fmus() -> Path:
    """The folder of floatover's own FMUs, built there first when missing or stale."""
    from floatover_fmu.build import ensure_fmus

    return ensure_fmus(fmu_dir())


def system_files(directory=None) -> dict:
    """Built FMUs and the shipped systems in one folder (built when missing or stale)."""
    from floatover_fmu.build import ensure_fmus

    directory = ensure_fmus(directory or fmu_dir())
    return write_systems(directory)


def _get(row, key, default=None):
    value = row.get(key)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return default
    return value


def scenario_parameters(row) -> tuple[str, dict]:
    """The system name and ``{unit: {parameter: value}}`` of a scenario row."""
    from floatover_fmu.models.reference import TABLE1

    kind = row["system"]
    if kind not in ("one_body", "two_body"):
        from floatover_fmu.models.systems import ParameterError

        raise ParameterError(f"system={kind!r} has no co-simulation (one_body, two_body)")
    m_barge = float(_get(row, "m_barge", TABLE1["m_barge"]))
    m_deck = float(_get(row, "m_deck", TABLE1["m_deck"]))
    barge = {
        "mass": float(_get(row, "mass", m_barge + m_deck)) if kind == "one_body" else m_barge,
        "hydro": str(_get(row, "hydro", "barge")),
        "wave_height": float(_get(row, "wave_height", 0.0)),
        "wave_period": float(row["wave_period"]),
        "wave_phase": float(_get(row, "wave_phase", 0.0)),
        "force_amplitude": float(_get(row, "force_amplitude", -1.0)),
        "added_mass_inf": float(_get(row, "added_mass_inf", -1.0)),
        "k_hydrostatic": float(_get(row, "k_hydrostatic", -1.0)),
        "ssm_order": float(_get(row, "ssm_order", 0)),
        "z0": float(_get(row, "z0", 0.0)),
        "v0": float(_get(row, "v0", 0.0)),
    }
    contact = {
        "k_lmu": float(_get(row, "k_lmu", TABLE1["k_lmu"])),
        "b_lmu": float(_get(row, "b_lmu", TABLE1["b_lmu"])),
        "gap": float(_get(row, "gap", TABLE1["gap"])),
    }
    if kind == "one_body":
        return "one_body", {"Barge": barge, "LMU": contact}
    deck = {
        "m_deck": m_deck,
        "k_dsu": float(_get(row, "k_dsu", TABLE1["k_dsu"])),
        "dsu_damping_ratio": float(_get(row, "dsu_damping_ratio", TABLE1["dsu_damping_ratio"])),
        **contact,
    }
    if _get(row, "k_mooring") is not None or _get(row, "c_mooring") is not None:
        mooring = {
            "k_mooring": float(_get(row, "k_mooring", 0.0)),
            "c_mooring": float(_get(row, "c_mooring", 0.0)),
            "slack": 0.0,
        }
        return "two_body_mooring", {"Barge": barge, "Deck": deck, "Mooring": mooring}
    return "two_body", {"Barge": barge, "Deck": deck}


def run_coupled(
    row,
    *,
    tolerance=DEFAULT_TOLERANCE,
    time_tol=1e-6,
    records_per_period=None,
    directory=None,
    progress=None,
):
    """Co-simulate one scenario; the Recording has the monolithic run's columns.

    The coupling error per step is held below ``tolerance`` relative to each coupling
    signal's nominal size (the wave force, and the heave it causes on the hydrostatic
    spring); events are located to ``time_tol`` [s]; the record has
    ``records_per_period`` points per wave period (steps land on them; default 128).
    Peak forces and penetrations are taken at every accepted step, not from the record
    (the steps are short where the forces change fast: the DSU mode rings at ~14 rad/s).
    """
    from floatover_fmu.models.reference import Recording

    t_wall = time.perf_counter()
    name, params = scenario_parameters(row)
    custom = _get(row, "ssd")  # a user's system file with the same unit names
    system = read_ssd(custom) if custom else read_ssd(system_files(directory)[name])
    period = float(row["wave_period"])
    if records_per_period is None:
        records_per_period = 128
    transient = int(_get(row, "transient_periods", 0))
    periods = int(_get(row, "n_periods", 50))
    # nominal sizes of the coupling signals: a force of the wave's size and the heave it
    # causes on the hydrostatic spring
    force = _nominal_force(params["Barge"])
    k33 = 9.3e7 if params["Barge"]["k_hydrostatic"] < 0 else params["Barge"]["k_hydrostatic"]
    z_nom = force / k33
    v_nom = z_nom * 2 * np.pi / period
    nominal = {
        ("Barge", "z"): z_nom,
        ("Barge", "v"): v_nom,
        ("LMU", "F_lmu"): force,
        ("Deck", "F_dsu"): force,
    }
    impact_unit = "LMU" if name == "one_body" else "Deck"
    nominal[("Mooring", "F_mooring")] = force
    algorithm = EventLocatingAlgorithm(
        tolerance,
        max_step=period / 16,
        min_step=1e-7,
        initial_step=period / 1000,
        time_tol=time_tol,
    )
    columns = [
        ("Barge", "z"),
        ("Barge", "v"),
        (impact_unit, "F_lmu"),
        (impact_unit, "gap_indicator"),
        (impact_unit, "gap_rate"),
    ]
    if impact_unit == "Deck":
        columns += [("Deck", "z_deck"), ("Deck", "v_deck"), ("Deck", "F_dsu")]
    fine = [(impact_unit, "F_lmu"), (impact_unit, "gap_indicator")]
    if impact_unit == "Deck":
        fine.append(("Deck", "F_dsu"))
    recorder, events, steps = TimeSeriesRecorder(columns), EventRecorder(), StepRecorder(fine)
    observers = [recorder, events, steps]
    with Execution(system, algorithm, observers, parameters=params, nominal=nominal) as ex:
        ex.simulate_until(
            (transient + periods) * period, period / records_per_period, progress=progress
        )
        stats = algorithm.stats
        loaded = ex.fmu_sha256
    frame = recorder.frame()
    frame = frame[frame.index >= transient * period - 1e-9]
    series = pd.DataFrame(index=frame.index)
    series["z"], series["v"] = frame["Barge.z"], frame["Barge.v"]
    gap = params[impact_unit]["gap"]
    series["z_impact"] = frame[f"{impact_unit}.gap_indicator"] - gap
    series["v_impact"] = frame[f"{impact_unit}.gap_rate"]
    if impact_unit == "Deck":
        series["z_deck"], series["v_deck"] = frame["Deck.z_deck"], frame["Deck.v_deck"]
        series["dsu_force"] = frame["Deck.F_dsu"]
    series["lmu_force"] = frame[f"{impact_unit}.F_lmu"]
    series["contact"] = series["lmu_force"] != 0
    series["penetration"] = np.where(series["contact"], -(series["z_impact"] + gap), 0.0)
    ev = events.frame()
    ev = ev[ev["t"] >= transient * period - 1e-9].reset_index(drop=True)
    ev = pd.DataFrame({"t": ev["t"], "kind": ev["kind"], "z": -gap, "v": ev["v"]})
    at_steps = steps.frame()
    at_steps = at_steps[at_steps.index >= transient * period - 1e-9]
    ev["peak_force"], ev["peak_penetration"] = _contact_peaks(
        ev, at_steps[f"{impact_unit}.F_lmu"], -at_steps[f"{impact_unit}.gap_indicator"]
    )
    meta = {
        "scenario": dict(row),
        "mode": "coupled",
        "fmu_sha256": loaded,
        "tolerance": tolerance,
        "accepted_steps": stats.accepted,
        "rejected_error": stats.rejected_error,
        "rejected_event": stats.rejected_event,
        "iterations": stats.iterations,
        "peaks": (
            {
                "dsu_force": refined_max(
                    at_steps.index.to_numpy(), at_steps["Deck.F_dsu"].abs().to_numpy()
                )
            }
            if impact_unit == "Deck"
            else {}
        ),
        "wall_time_s": time.perf_counter() - t_wall,
    }
    return Recording(series=series, events=ev, period=period, meta=meta)


def _contact_peaks(events, force, depth):
    """Peak mating force [N] and penetration [m] of each contact, on its penetration row
    (NaN on separations): the largest value at the accepted steps between penetration
    and separation, refined by a parabola (the steps are short where the contact is)."""
    t = force.index.to_numpy()
    f, d = force.to_numpy(), depth.to_numpy()
    peaks_f, peaks_d = np.full(len(events), np.nan), np.full(len(events), np.nan)
    times, kinds = events["t"].to_numpy(), events["kind"].to_numpy()
    for i in np.flatnonzero(kinds == "penetration"):
        later = np.flatnonzero((kinds == "separation") & (times > times[i]))
        t_out = times[later[0]] if later.size else np.inf
        inside = (t >= times[i] - 1e-12) & (t <= t_out + 1e-12)
        if inside.sum() >= 1:
            peaks_f[i] = refined_max(t[inside], f[inside])
            peaks_d[i] = refined_max(t[inside], d[inside])
    return peaks_f, peaks_d


def _nominal_force(barge):
    if barge["force_amplitude"] >= 0:
        return max(barge["force_amplitude"], 1.0)
    from floatover_fmu.hydro import load_database

    db = load_database(barge["hydro"])
    w = 2 * np.pi / barge["wave_period"]
    return max(
        float(np.interp(w, db.omega, np.abs(db.excitation_force))) * barge["wave_height"] / 2, 1.0
    )

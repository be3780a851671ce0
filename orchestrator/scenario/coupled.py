"""Scenarios run as co-simulations of the FMUs: the shipped SSP systems, and the runner.

The shipped systems (``one_body.ssd``, ``two_body.ssd``, ``two_body_mooring.ssd``) are
written next to the built FMUs by :func:`system_files`; the copies in the repository's
``fmus/`` are the same files. :func:`run_coupled` maps a scenario row onto the units'
parameters, runs the system with the event-locating algorithm and returns a
:class:`~floatover_fmu.recording.Recording` with the monolithic run's columns, so
the analysis treats both alike.
"""

from __future__ import annotations

import functools
import time
from pathlib import Path

import numpy as np
import pandas as pd

from floatover_fmu.models.defaults import MOORING, TABLE1
from floatover_fmu.models.scenario import Scenario
from floatover_fmu.recording import Recording
from orchestrator.master.algorithm import DEFAULT_TOLERANCE
from orchestrator.master.system import SystemFileError, read_ssd, write_ssd
from orchestrator.scenario.cosim import (
    Plan,
    barge_parameters,
    closure_peaks,
    execute,
    fmu_dir,
    nominal_sizes,
    signal_units,
)
from orchestrator.scenario.results import refined_max

_SYSTEMS = {
    "one_body": (
        [
            ("Barge", "Barge", {"mass": TABLE1["m_barge"] + TABLE1["m_deck"]}),
            ("LMU", "LMUContact", {}),
        ],
        [
            ("Barge", "z", "LMU", "z_carrier"),
            ("Barge", "v", "LMU", "v_carrier"),
            ("LMU", "F_lmu", "Barge", "F_deck"),
        ],
    ),
    "two_body": (
        [("Barge", "Barge", {"mass": TABLE1["m_barge"]}), ("Deck", "Deck", {})],
        [
            ("Barge", "z", "Deck", "z_barge"),
            ("Barge", "v", "Deck", "v_barge"),
            ("Deck", "F_dsu", "Barge", "F_hermite"),
            ("Deck", "F_dsu_rate", "Barge", "F_hermite_rate"),
        ],
    ),
    "two_body_mooring": (
        [
            ("Barge", "Barge", {"mass": TABLE1["m_barge"]}),
            ("Deck", "Deck", {}),
            ("Mooring", "Mooring", {"k_mooring": MOORING["k_mooring"]}),
        ],
        [
            ("Barge", "z", "Deck", "z_barge"),
            ("Barge", "v", "Deck", "v_barge"),
            ("Deck", "F_dsu", "Barge", "F_hermite"),
            ("Deck", "F_dsu_rate", "Barge", "F_hermite_rate"),
            ("Barge", "z", "Mooring", "z"),
            ("Barge", "v", "Mooring", "v"),
            ("Mooring", "F_mooring", "Barge", "F_mooring"),
        ],
    ),
}
SYSTEM_NAMES = tuple(_SYSTEMS)


@functools.cache
def system_definition(name) -> tuple[list, list]:
    """A shipped system as :func:`~orchestrator.master.system.write_ssd` takes it: components
    ``(name, source, connectors, parameters)``, with each FMU's inputs and outputs (type
    and unit) from its slave's own declarations, and the connections."""
    from floatover_fmu.build import ports

    comps, conns = _SYSTEMS[name]
    return [(n, f"{fmu}.fmu", ports(fmu, "heave"), p) for n, fmu, p in comps], list(conns)


def write_systems(out, positioned=True) -> dict:
    """Write the shipped ``.ssd`` files into ``out``; return their paths by name: the heave
    systems, and (``positioned``) the heave-roll-pitch ones of the default layout (four
    legs, six DSUs) and the one-body six-DOF one (four legs with their cones, four fenders,
    four mooring lines; :mod:`orchestrator.scenario.positioned` writes them for any layout).
    Those read the several-DOF databases and their radiation fits, which a heave run does
    not need."""
    out = Path(out)
    paths = {
        name: write_ssd(out / f"{name}.ssd", name, *system_definition(name))
        for name in SYSTEM_NAMES
    }
    if not positioned:
        return paths
    from orchestrator.scenario.positioned import system_definition as positioned_definition

    for system, dofs in (
        ("one_body", "heave_roll_pitch"),
        ("two_body", "heave_roll_pitch"),
        ("one_body", "six_dof"),
        ("two_body", "six_dof"),
    ):
        sc = Scenario(system, dofs=dofs, wave_height=1.5, wave_period=10.0)
        name, components, conns, _ = positioned_definition(sc)
        paths[name] = write_ssd(out / f"{name}.ssd", name, components, conns)
    from floatover_fmu.models.mating import from_scenario
    from orchestrator.scenario.mating import system_definition as mating_definition

    for dofs in ("heave", "heave_roll_pitch"):  # the jacking operation, as MATING_EXAMPLE
        sc = Scenario("two_body", dofs=dofs, **MATING_EXAMPLE)
        name, components, conns, _ = mating_definition(sc, from_scenario(sc)[0])
        paths[name] = write_ssd(out / f"{name}.ssd", name, components, conns)
    return paths


#: the jacking operation of the shipped ``mating_*.ssd`` files: a regular wave, 1 m high
#: and 10 s, the lowering at 0.1 m/min from 200 s (scenarios/mating_regular.csv)
MATING_EXAMPLE = {
    "operation": "mating",
    "lowering": "jacking",
    "wave_height": 1.0,
    "wave_period": 10.0,
    "jacking_rate": 0.1,
    "hold": 200.0,
}


def system_files(directory=None, positioned=True) -> dict:
    """Built FMUs and the shipped systems in one folder (built when missing or stale);
    ``positioned``: the heave-roll-pitch systems too (see :func:`write_systems`)."""
    from floatover_fmu.build import ensure_fmus

    directory = ensure_fmus(directory or fmu_dir())
    return write_systems(directory, positioned)


def scenario_parameters(scenario) -> tuple[str, dict]:
    """The shipped system's name and ``{unit: {parameter: value}}`` of a scenario: the FMUs'
    parameter sets: what the Scenario holds as None (from the database, automatic) is the
    unit's Boolean switch beside the value)."""
    sc = Scenario.from_row(scenario)
    if sc.system not in ("one_body", "two_body"):
        from floatover_fmu.models.systems import ParameterError

        raise ParameterError(f"system={sc.system!r} has no co-simulation (one_body, two_body)")
    barge = barge_parameters(sc)
    contact = {"k_lmu": float(sc.k_lmu), "b_lmu": float(sc.b_lmu), "gap": float(sc.gap)}
    if sc.system == "one_body":
        return "one_body", {"Barge": barge, "LMU": contact}
    deck = {
        "m_deck": float(sc.m_deck),
        "k_dsu": float(sc.k_dsu),
        "dsu_damping_ratio": float(sc.dsu_damping_ratio),
        **contact,
    }
    if sc.has_mooring:
        mooring = {
            "k_mooring": float(sc.k_mooring or 0.0),
            "c_mooring": float(sc.c_mooring or 0.0),
            "slack": 0.0,
        }
        return "two_body_mooring", {"Barge": barge, "Deck": deck, "Mooring": mooring}
    return "two_body", {"Barge": barge, "Deck": deck}


def _roles(system):
    """From the units' model descriptions: the impacting unit (it has a ``gap_indicator``),
    the unit that carries it (the source of its inputs) and the outputs of each."""
    from orchestrator.master.slave import model_description

    described = {
        name: {
            v.name: v
            for v in model_description(comp.source).modelVariables
            if v.causality == "output"
        }
        for name, comp in system.components.items()
    }
    impact = [n for n, outputs in described.items() if "gap_indicator" in outputs]
    if len(impact) != 1:
        raise SystemFileError(
            f"{system.path}: expected one unit with a gap_indicator output, found {impact}"
        )
    impact = impact[0]
    carriers = [c.start_element for c in system.connections if c.end_element == impact]
    if not carriers:
        raise SystemFileError(f"{system.path}: nothing is connected to {impact!r}'s inputs")
    return impact, carriers[0], described


def run_coupled(
    scenario,
    *,
    tolerance=DEFAULT_TOLERANCE,
    time_tol=1e-6,
    records_per_period=256,
    directory=None,
    progress=None,
    restart=None,
    keep_restart=False,
):
    """Co-simulate one scenario of any system and DOF set; the Recording has the
    monolithic run's columns.

    The system's plan (:class:`~orchestrator.scenario.cosim.Plan`) says what runs, what is
    read and how the record is made: the shipped heave systems (or a user's system file,
    ``ssd``, whose units play the same roles) here, a layout's in heave, roll and pitch or
    six DOFs :func:`orchestrator.scenario.positioned.plan`. The coupling error per step is
    held below ``tolerance`` relative to each coupling signal's nominal size (a force [N]
    of the wave's size, the heave [m] it causes on the hydrostatic spring and the velocity
    [m/s] of that heave, by the unit of the signal); while a unit is in contact the
    tolerance is ``CONTACT_FACTOR`` times smaller (the coupling forces change fastest
    there, and their error moves the impact: at T = 25 s the one-body orbit is near a
    period doubling and an error of 1e-3 doubles it); events are located to ``time_tol``
    [s]; the record has ``records_per_period`` points per period (steps land on them)
    over the transient and the analysed periods alike. Peak forces and penetrations are
    taken at every accepted step, not from the record (the steps are short where the
    forces change fast: the DSU mode rings at ~14 rad/s).
    """
    from floatover_fmu.recording import check_memory

    t_wall = time.perf_counter()
    sc = Scenario.from_row(scenario)
    if sc.positioned:
        from orchestrator.scenario.positioned import plan as layout_plan

        plan = layout_plan(sc, directory)
    else:
        plan = _heave_plan(sc, directory)
    transient_time, record_time = sc.record_time
    what = f"duration={record_time:g}" if sc.irregular else f"n_periods={sc.n_periods}"
    samples = int((transient_time + record_time) / sc.period * records_per_period) + 1
    check_memory(samples, len(plan.columns) + 4, what)
    run = execute(
        plan.system,
        sc,
        plan.params,
        plan.nominal,
        plan.columns,
        plan.fine,
        tolerance=tolerance,
        damping_ratios=plan.damping_ratios,
        time_tol=time_tol,
        records_per_period=records_per_period,
        progress=progress,
        restart=restart,
        keep_restart=keep_restart,
    )
    series, events, meta, waves = plan.record(run)
    meta = {
        "scenario": sc.as_row(),
        "mode": "coupled",
        **meta,
        **run.meta,
        "wall_time_s": time.perf_counter() - t_wall,
    }
    rec = Recording(series=series, events=events, period=sc.period, meta=meta, waves=waves)
    rec.restart = run.restart  # the units' states for a confirmation (cosim.execute)
    return rec


def _heave_plan(sc, directory) -> Plan:
    """The plan of a heave scenario: its shipped system (or the user's ``ssd``), the
    impacting unit (the one with a ``gap_indicator``) and its carrier found in the units'
    model descriptions, and the record of the paper's columns."""
    from floatover_fmu.models.assembly import (
        hydrostatic_stiffness,
        radiation,
        scenario_wave,
        sea_state,
    )

    name, params = scenario_parameters(sc)
    # a user's system file plays the same roles, whatever its units are called
    system = (
        read_ssd(sc.ssd) if sc.ssd else read_ssd(system_files(directory, positioned=False)[name])
    )
    impact, carrier, described = _roles(system)
    db, _ = radiation(sc.hydro, sc.ssm_order, sc.cutoff)
    if sc.irregular:
        import warnings

        with warnings.catch_warnings():  # the Barge realises the sea and says what it loses
            warnings.simplefilter("ignore")
            excitation, real = sea_state(db, sc)
    else:
        real = None
        excitation = scenario_wave(db, sc, 2 * np.pi / sc.period)
    k33 = hydrostatic_stiffness(db, sc.k_hydrostatic)
    nominal = nominal_sizes(sc, excitation, np.array([[k33]]), 1.0, signal_units(system, described))
    has_deck = "F_dsu" in described[impact]
    columns = [
        (carrier, "z"),
        (carrier, "v"),
        (impact, "F_lmu"),
        (impact, "gap_indicator"),
        (impact, "gap_rate"),
    ]
    if has_deck:
        columns += [(impact, "z_deck"), (impact, "v_deck"), (impact, "F_dsu")]
    if real is not None and "eta" in described[carrier]:
        columns.append((carrier, "eta"))
    fine = [(impact, "F_lmu"), (impact, "gap_indicator")]
    if has_deck:
        fine.append((impact, "F_dsu"))

    def record(run):
        return _heave_record(sc, run, impact, carrier, has_deck, real, excitation, db)

    damping = [sc.dsu_damping_ratio] if sc.system == "two_body" else []
    return Plan(system, params, nominal, columns, fine, damping, record)


def _heave_record(sc, run, impact, carrier, has_deck, real, excitation, db):
    """The paper's record of a heave co-simulation: ``(series, events, meta, waves)``."""
    frame = run.frame
    series = pd.DataFrame(index=frame.index)
    series["z"], series["v"] = frame[f"{carrier}.z"], frame[f"{carrier}.v"]
    gap = sc.gap
    series["z_impact"] = frame[f"{impact}.gap_indicator"] - gap
    series["v_impact"] = frame[f"{impact}.gap_rate"]
    if has_deck:
        series["z_deck"], series["v_deck"] = frame[f"{impact}.z_deck"], frame[f"{impact}.v_deck"]
        series["dsu_force"] = frame[f"{impact}.F_dsu"]
    if real is not None:
        series["eta"] = (
            frame[f"{carrier}.eta"]
            if f"{carrier}.eta" in frame
            else real.elevation(series.index.to_numpy())
        )
    series["lmu_force"] = frame[f"{impact}.F_lmu"]
    series["contact"] = series["lmu_force"] != 0
    series["penetration"] = np.where(series["contact"], -(series["z_impact"] + gap), 0.0)
    ev, at_steps = run.events, run.steps
    ev = pd.DataFrame({"t": ev["t"], "kind": ev["kind"], "z": -gap, "v": ev["v"]})
    ev["peak_force"], ev["peak_penetration"] = closure_peaks(
        ev["t"].to_numpy(),
        ev["kind"].to_numpy(),
        at_steps.index.to_numpy(),
        at_steps[f"{impact}.F_lmu"].to_numpy(),
        -at_steps[f"{impact}.gap_indicator"].to_numpy(),
    )
    peaks = {}
    if has_deck:
        peaks["dsu_force"] = refined_max(
            at_steps.index.to_numpy(), at_steps[f"{impact}.F_dsu"].abs().to_numpy()
        )
    meta = {"hydro": db.source, "peaks": peaks}
    waves = None
    if real is not None:
        import warnings

        from floatover_fmu.models.reference import build_system, components_table

        meta.update(lost_energy_fraction=real.lost_energy_fraction, hs=real.hs)
        with warnings.catch_warnings():  # the run has said what the sea loses
            warnings.simplefilter("ignore")
            mono, _, _ = build_system(sc)  # its free mode's heave RAO, for the figures
        waves = components_table(real, excitation, sc, mono)
    return series, ev, meta, waves

"""The mating operation co-simulated: a barge unit, the ``MatingDeck`` (the deck on its
unilateral DSUs over the LMUs) and a ``Jacking`` unit that lowers the DSU tops, coupled
through the DSUs' force and the stroke (``mating_heave.ssd``, ``mating_hrp.ssd``).

Another tool's jacking or ballast controller replaces the ``Jacking`` unit by feeding
the MatingDeck's ``stroke`` input (and ``stroke_rate``) in the ``.ssd``.
:func:`run_mating_coupled` returns a Recording with the monolithic run's columns, events
and key figures (:func:`floatover_fmu.models.mating.record`), so the two compare alike.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import numpy as np
import pandas as pd

from floatover_fmu.errors import ParameterError
from floatover_fmu.models.rigid import DOF_SETS, force_names, state_names
from floatover_fmu.recording import Recording
from orchestrator.master.algorithm import DEFAULT_TOLERANCE
from orchestrator.master.system import read_ssd, write_ssd
from orchestrator.scenario.results import refined_max

MOTION = tuple(state_names(DOF_SETS["heave_roll_pitch"]))
FORCES = tuple(force_names(DOF_SETS["heave_roll_pitch"]))
#: the operation is run in pieces of this many seconds, the end clearance checked after each
CHUNK = 60.0


def _legs_text(legs) -> str:
    return ";".join(
        f"{leg.name},{leg.x!r},{leg.y!r},{leg.gap!r},{leg.k_lmu!r},{leg.b_lmu!r}" for leg in legs
    )


def system_definition(sc, model):
    """``(name, components, connections, parameters)`` of a mating scenario's co-simulation
    (``model``: its :class:`~floatover_fmu.models.mating.Mating`)."""
    from floatover_fmu.build import ports
    from floatover_fmu.slaves.floatover_mating_deck import DSU_SLOTS, LEG_SLOTS

    low = model.lowering
    if low.method != "jacking":
        raise ParameterError.of(
            "lowering",
            "ballast is run monolithic only: its water changes the barge's mass, which a "
            "barge unit holds fixed (jacking is co-simulated, its Jacking unit replaceable)",
        )
    if len(model.legs) > LEG_SLOTS or len(model.supports) > DSU_SLOTS:
        raise ParameterError(
            f"{len(model.legs)} LMU contacts and {len(model.supports)} DSUs: the MatingDeck "
            f"unit has {LEG_SLOTS} and {DSU_SLOTS} slots"
        )
    heave = model.dofs == ("Heave",)
    deck = {
        "dofs": "heave" if heave else "heave_roll_pitch",
        "m_deck": model.deck.mass,
        "g": model.g,
        "legs": _legs_text(model.legs),
        "dsus": ";".join(
            f"{s.name},{s.x!r},{s.y!r},{s.k_dsu!r},{s.damping_ratio!r}" for s in model.supports
        ),
    }
    jacking = {"rate": low.rate, "start": low.start}
    if np.isfinite(low.duration):
        jacking.update(limited=True, stroke_limit=low.rate * low.duration)
    else:
        jacking["limited"] = False
    mooring = model.k_mooring or model.c_mooring
    if heave:
        from orchestrator.scenario.cosim import barge_parameters

        barge = barge_parameters(sc)
        comps = [("Barge", "Barge", barge), ("Deck", "MatingDeck", deck)]
        conns = [("Barge", "z", "Deck", "z_barge"), ("Barge", "v", "Deck", "v_barge")]
        conns += [("Deck", "F_heave", "Barge", "F_hermite")]
        conns += [("Deck", "F_heave_rate", "Barge", "F_hermite_rate")]
        port = "F_mooring"
        name = "mating_heave"
    else:
        from floatover_fmu.models import layout
        from orchestrator.scenario.positioned import _body_parameters, _wave_parameters

        barge = _wave_parameters(sc)
        barge["roll_damping"] = float(layout.hull(sc)[3]["roll_damping"])
        barge.update(_body_parameters(model.barge))
        d = model.deck
        deck.update(
            x_cog=d.cog[0],
            y_cog=d.cog[1],
            z_cog=d.cog[2],
            r_roll=d.r_roll,
            r_pitch=d.r_pitch,
            product_xy=d.product_xy,
        )
        comps = [("Barge", "Barge", barge), ("Deck", "MatingDeck", deck)]
        conns = [("Barge", m, "Deck", f"{m}_barge") for m in MOTION]
        conns += [("Deck", f, "Barge", f"{f}_hermite") for f in FORCES]
        conns += [("Deck", f"{f}_rate", "Barge", f"{f}_hermite_rate") for f in FORCES]
        port = "F_heave_1"
        name = "mating_hrp"
    comps.append(("Jacks", "Jacking", jacking))
    conns += [
        ("Jacks", "stroke", "Deck", "stroke"),
        ("Jacks", "stroke_rate", "Deck", "stroke_rate"),
    ]
    if mooring:
        comps.append(
            (
                "Mooring",
                "Mooring",
                {"k_mooring": model.k_mooring, "c_mooring": model.c_mooring, "slack": 0.0},
            )
        )
        conns += [("Barge", "z", "Mooring", "z"), ("Barge", "v", "Mooring", "v")]
        conns += [("Mooring", "F_mooring", "Barge", port)]
        name += "_mooring"
    params = {n: p for n, _, p in comps}
    components = [(n, f"{fmu}.fmu", ports(fmu, sc.dofs), p) for n, fmu, p in comps]
    return name, components, conns, params


def _roles(system):
    """``(deck, barge, stroke source)`` of a mating system: the unit with DSU gap
    indicators (``gap_indicator_dsu_1``), the unit that feeds its ``z_barge``, and the
    ``(unit, output)`` that feeds its ``stroke``, whatever the units are called."""
    from orchestrator.master.slave import model_description
    from orchestrator.master.system import SystemFileError

    decks = [
        name
        for name, comp in system.components.items()
        if any(
            v.name == "gap_indicator_dsu_1" for v in model_description(comp.source).modelVariables
        )
    ]
    if len(decks) != 1:
        raise SystemFileError(
            f"{system.path}: expected one unit with DSU gap indicators (a MatingDeck), found "
            f"{decks}"
        )
    deck = decks[0]
    into = {c.end_connector: c for c in system.connections if c.end_element == deck}
    for needed in ("z_barge", "stroke"):
        if needed not in into:
            raise SystemFileError(f"{system.path}: nothing is connected to {deck}.{needed}")
    stroke = into["stroke"]
    return deck, into["z_barge"].start_element, (stroke.start_element, stroke.start_connector)


def run_mating_coupled(
    sc, *, tolerance=DEFAULT_TOLERANCE, time_tol=1e-6, directory=None, progress=False
):
    """Co-simulate a jacking operation (``operation = mating``); the Recording has the
    monolithic run's series, events and ``meta["mating"]`` key figures
    (:func:`floatover_fmu.models.mating.record`), the peaks taken at every accepted step;
    ``progress`` shows a bar over the simulated time.

    With the scenario's ``ssd`` the system is that file (a vendor's jacking controller in
    place of the Jacking unit, say): the scenario sets the barge's and the deck's
    parameters, and the Jacking unit's when the system uses floatover's; another
    controller keeps the parameters its ``.ssd`` gives it."""
    from floatover_fmu.build import ensure_fmus
    from floatover_fmu.files import atomic_write
    from floatover_fmu.models import mating
    from floatover_fmu.models.layout import tables
    from orchestrator.master.execution import Execution
    from orchestrator.master.observers import EventRecorder, StepRecorder, TimeSeriesRecorder
    from orchestrator.scenario.cosim import (
        fmu_dir,
        nominal_sizes,
        scenario_algorithm,
        signal_units,
    )

    t_wall = time.perf_counter()
    model, derived = mating.from_scenario(sc)
    period = sc.period
    low = model.lowering
    t_end = low.start + float(sc.lowering_duration)
    mating.check_end(model, sc.end_clearance, t_end)
    name, components, conns, params = system_definition(sc, model)
    if sc.ssd:
        system = read_ssd(sc.ssd)
    else:
        folder = ensure_fmus(directory or fmu_dir())
        path = folder / f"{name}.ssd"
        atomic_write(path, lambda tmp: write_ssd(tmp, name, components, conns))
        system = read_ssd(path)
    deck, barge, stroke = _roles(system)
    ours = {"Barge": barge, "Deck": deck, "Mooring": "Mooring"}
    if Path(system.components[stroke[0]].source).stem == "Jacking":
        ours["Jacks"] = stroke[0]
    params = {ours[k]: v for k, v in params.items() if k in ours}
    arm = max([np.hypot(leg.x, leg.y) for leg in model.legs] + [1.0])
    nominal = nominal_sizes(sc, model.wave, model.hull.buoyancy, arm, signal_units(system))
    # the stroke's nominal size: what the lowering moves the deck by, and its rate
    amount = max(float(low.amount(t_end)), 1e-3)
    nominal[stroke] = amount
    into = {c.end_connector: c for c in system.connections if c.end_element == deck}
    if "stroke_rate" in into:
        rate = into["stroke_rate"]
        nominal[(rate.start_element, rate.start_connector)] = max(low.rate, amount / period)
    n_legs, n_dsus = len(model.legs), len(model.supports)
    idx = _dof_index(model.dofs)
    barge_names = [MOTION[i] for i in idx] + [MOTION[i + 3] for i in idx]
    columns = (
        [(barge, m) for m in barge_names]
        + [(deck, f"{m}_deck") for m in barge_names]
        + [(deck, f"{w}_{k}") for k in range(1, n_legs + 1) for w in ("F_lmu", "gap_indicator")]
        + [
            (deck, w)
            for k in range(1, n_dsus + 1)
            for w in (f"F_dsu_{k}", f"gap_indicator_dsu_{k}")
        ]
        + [stroke]
    )
    forces = [(deck, f"F_lmu_{k}") for k in range(1, n_legs + 1)] + [
        (deck, f"F_dsu_{k}") for k in range(1, n_dsus + 1)
    ]
    algorithm = scenario_algorithm(
        period, tolerance, [s.damping_ratio for s in model.supports], time_tol
    )
    tol = algorithm.tolerance
    h = mating.step(model, period)
    recorder, events, steps = TimeSeriesRecorder(columns), EventRecorder(), StepRecorder(forces)
    gap_at = [columns.index((deck, f"gap_indicator_dsu_{k}")) for k in range(1, n_dsus + 1)]
    clear_at, checked = None, 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(t_end), unit="s", desc=f"{sc.scenario_id or 'mating'} co-simulated")
    with contextlib.ExitStack() as stack:
        if bar is not None:
            stack.callback(bar.close)
        ex = stack.enter_context(
            Execution(
                system, algorithm, [recorder, events, steps], parameters=params, nominal=nominal
            )
        )
        t = 0.0
        while t < t_end - 1e-9 and clear_at is None:
            t = min(t + CHUNK, t_end)
            ex.simulate_until(t, h)
            if bar is not None:
                bar.update(round(t) - bar.n)
            if sc.end_clearance is None:
                continue
            # the first recorded time every DSU is open by the end clearance
            for k in range(checked, len(recorder.rows)):
                row = recorder.rows[k]
                if min(row[i] for i in gap_at) >= sc.end_clearance:
                    clear_at = recorder.times[k]
                    break
            checked = len(recorder.rows)
        loaded = ex.fmu_sha256
        if bar is not None and clear_at is not None:  # ended early: the bar is complete
            bar.total = bar.n
            bar.refresh()
    frame, ev, at_steps = recorder.frame(), events.frame(), steps.frame()
    if clear_at is not None:
        frame = frame[frame.index <= clear_at]
        ev = ev[ev["t"] <= clear_at].reset_index(drop=True)
        at_steps = at_steps[at_steps.index <= clear_at]
    series, event_table = _record(model, frame, ev, deck, barge, stroke)
    peaks = _peaks(model, at_steps, deck)
    free = (series[[f"dsu_gap_{s.name}" for s in model.supports]].to_numpy() > 0).all(axis=1)
    figures = mating.figures(
        model,
        series,
        event_table,
        peaks,
        free,
        float(series.index[-1]),
        clear_at is not None,
        sc.end_clearance,
    )
    stats = algorithm.stats
    meta = {
        "scenario": sc.as_row(),
        **{k: v for k, v in derived.items() if k != "realisation"},
        "mode": "coupled",
        "operation": "mating",
        "record_step": h,
        "mating": figures,
        "fmu_sha256": loaded,
        "tolerance": tol,
        "accepted_steps": stats.accepted,
        "rejected_error": stats.rejected_error,
        "rejected_event": stats.rejected_event,
        "iterations": stats.iterations,
    }
    meta.update(tables(model))
    for item, preload in zip(meta["dsus"], model.preload, strict=True):
        item["preload"] = float(preload)
    meta["wall_time_s"] = time.perf_counter() - t_wall
    return Recording(series=series, events=event_table, period=period, meta=meta)


def _dof_index(dofs):
    return [("Heave", "Roll", "Pitch").index(d) for d in dofs]


def _record(model, frame, ev, deck, barge, stroke):
    """The monolithic record's series and events (:func:`floatover_fmu.models.mating.record`)
    from the co-simulation's columns."""
    from floatover_fmu.models import mating

    dofs = model.dofs
    idx = _dof_index(dofs)
    data = {}
    for i in idx:
        data[MOTION[i]] = frame[f"{barge}.{MOTION[i]}"].to_numpy()
    for i in idx:
        data[MOTION[i + 3]] = frame[f"{barge}.{MOTION[i + 3]}"].to_numpy()
    for i in idx:
        data[f"{MOTION[i]}_deck"] = frame[f"{deck}.{MOTION[i]}_deck"].to_numpy()
    for i in idx:
        data[f"{MOTION[i + 3]}_deck"] = frame[f"{deck}.{MOTION[i + 3]}_deck"].to_numpy()
    n_legs = len(model.legs)
    force = np.column_stack(
        [frame[f"{deck}.F_lmu_{k}"] for k in range(1, n_legs + 1)]
        + [frame[f"{deck}.F_dsu_{k}"] for k in range(1, len(model.supports) + 1)]
    )
    gaps = np.column_stack(
        [frame[f"{deck}.gap_indicator_{k}"] for k in range(1, n_legs + 1)]
        + [frame[f"{deck}.gap_indicator_dsu_{k}"] for k in range(1, len(model.supports) + 1)]
    )
    if model.wave.n_components:
        data["eta"] = model.wave.elevation(frame.index.to_numpy())
    data.update(mating.element_columns(model, force, gaps))
    data["stroke"] = frame[f"{stroke[0]}.{stroke[1]}"].to_numpy()
    data["draft_change"] = -frame[f"{barge}.z"].to_numpy()
    series = pd.DataFrame(data, index=pd.Index(frame.index.to_numpy(), name="t"))
    # each event's contact: legs' indicators first, then the DSUs'
    contact = []
    for indicator in ev["indicator"]:
        k = int(indicator.rsplit("_", 1)[1])
        contact.append(n_legs + k - 1 if "_dsu_" in indicator else k - 1)
    kinds, elements = [], []
    for c, direction in zip(contact, ev["direction"], strict=True):
        kind, element = mating.event_kind(model, c, direction)
        kinds.append(kind)
        elements.append(element)
    events = pd.DataFrame(
        {
            "t": ev["t"].to_numpy(float),
            "kind": kinds,
            "element": elements,
            "gap_rate": ev["v"].to_numpy(float),
        }
    )
    return series, events


def _peaks(model, at_steps, deck):
    """Each element's largest total force [N] over the accepted steps, refined by a
    parabola (:func:`~orchestrator.scenario.results.refined_max`)."""
    t = at_steps.index.to_numpy()
    n_legs = len(model.legs)
    columns = [f"{deck}.F_lmu_{k}" for k in range(1, n_legs + 1)] + [
        f"{deck}.F_dsu_{k}" for k in range(1, len(model.supports) + 1)
    ]
    force = at_steps[columns].to_numpy()
    out = []
    for _, _, _, _, contacts in model.elements():
        total = force[:, contacts].sum(axis=1)
        out.append(refined_max(t, total) if total.size else 0.0)
    return np.array(out)

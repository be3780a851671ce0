"""Co-simulation of positioned scenarios: heave, roll and pitch with LMUs and DSUs at their
positions (:mod:`floatover_fmu.models.layout`), as FMUs.

The systems are written per layout next to the built FMUs:

* ``one_body_hrp_<N>legs.ssd``: a ``BargeHRP`` (barge and deck as one rigid body) and one
  ``LegContact`` unit per LMU, ``LMU_<name>``, each reading the barge's motion and
  returning its generalised force on a port of its own (a vendor swaps one leg's model
  by swapping that unit);
* ``two_body_hrp.ssd``: a ``BargeHRP`` and a ``DeckHRP`` (the deck on its DSUs, with the
  LMUs below it, one ``gap_indicator_<k>`` per leg), coupled through the DSUs'
  generalised force.

The master locates events on every event indicator of every unit
(:func:`orchestrator.master.coupling.event_indicators`). :func:`run_positioned` returns a
Recording with the monolithic run's columns (:func:`floatover_fmu.models.layout.record`).
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from floatover_fmu.models import layout
from floatover_fmu.models.scenario import Scenario
from floatover_fmu.models.systems import ParameterError
from floatover_fmu.recording import Recording
from orchestrator.master.algorithm import DEFAULT_TOLERANCE
from orchestrator.master.system import read_ssd, write_ssd
from orchestrator.scenario.cosim import closure_peaks, nominal_sizes, signal_units, switched
from orchestrator.scenario.results import refined_max

MOTION = ("z", "phi", "theta", "v", "phi_rate", "theta_rate")
FORCES = ("F_heave", "M_roll", "M_pitch")


def equivalent_body(sc):
    """The one-body system's barge and deck as the one MassBody the BargeHRP unit holds:
    their rigid assembly (:func:`floatover_fmu.models.rigid.assembly`)."""
    from floatover_fmu.models.rigid import assembly

    return assembly(layout.bodies(sc))


def _wave_parameters(sc) -> dict:
    out = {
        "hydro": layout.hydro_name(sc),
        "wave_height": float(sc.wave_height),
        "wave_period": float(sc.period),
        "wave_phase": float(sc.wave_phase),
        "wave_heading": float(sc.wave_heading),
        **switched("ssm_order", sc.ssm_order, "ssm_order_automatic"),
    }
    if sc.irregular:
        from orchestrator.scenario.cosim import sea_parameters

        out.update(sea_parameters(sc))
    return out


def _body_parameters(body, mass="mass") -> dict:
    """A rigid body's parameters of the BargeHRP or DeckHRP unit (its mass under ``mass``)."""
    x, y, z = body.cog
    return {
        mass: body.mass,
        "x_cog": x,
        "y_cog": y,
        "z_cog": z,
        "r_roll": body.r_roll,
        "r_pitch": body.r_pitch,
        "product_xy": body.product_xy,
    }


def system_definition(sc):
    """``(name, components, connections, parameters)`` of a positioned scenario's system."""
    from floatover_fmu.build import ports
    from floatover_fmu.slaves.floatover_barge_hrp import PORTS
    from floatover_fmu.slaves.floatover_deck_hrp import DSU_SLOTS, LEG_SLOTS

    if sc.dofs != "heave_roll_pitch":
        raise ParameterError(
            f"dofs={sc.dofs}: the co-simulation of LMUs and DSUs at their positions is in "
            "heave, roll and pitch (dofs=heave_roll_pitch); six DOFs run monolithic"
        )
    legs = layout.legs(sc)
    hull_derived = layout.hull(sc)[3]
    barge = _wave_parameters(sc)
    barge["roll_damping"] = float(hull_derived["roll_damping"])
    if sc.system == "one_body":
        if len(legs) > PORTS:
            raise ParameterError(f"{len(legs)} legs: the BargeHRP unit has {PORTS} force ports")
        barge.update(_body_parameters(equivalent_body(sc)), z0=float(sc.z0), v0=float(sc.v0))
        comps = [("Barge", "BargeHRP", barge)]
        conns, params = [], {"Barge": barge}
        for k, leg in enumerate(legs, 1):
            unit = f"LMU_{leg.name}"
            p = {"x": leg.x, "y": leg.y, "gap": leg.gap, "k_lmu": leg.k_lmu, "b_lmu": leg.b_lmu}
            comps.append((unit, "LegContact", p))
            params[unit] = p
            conns += [("Barge", m, unit, f"{m}_carrier") for m in MOTION]
            conns += [(unit, f, "Barge", f"{f}_{k}") for f in FORCES]
        name = f"one_body_hrp_{len(legs)}legs"
    else:
        supports = layout.supports(sc)
        if len(legs) > LEG_SLOTS or len(supports) > DSU_SLOTS:
            raise ParameterError(
                f"{len(legs)} legs and {len(supports)} DSUs: the DeckHRP unit has {LEG_SLOTS} "
                f"LMU and {DSU_SLOTS} DSU slots"
            )
        b, d = layout.bodies(sc)
        barge.update(_body_parameters(b))
        deck = {
            **_body_parameters(d, "m_deck"),
            "legs": ";".join(
                f"{leg.name},{leg.x!r},{leg.y!r},{leg.gap!r},{leg.k_lmu!r},{leg.b_lmu!r}"
                for leg in legs
            ),
            "dsus": ";".join(
                f"{s.name},{s.x!r},{s.y!r},{s.k_dsu!r},{s.damping_ratio!r}" for s in supports
            ),
        }
        comps = [("Barge", "BargeHRP", barge), ("Deck", "DeckHRP", deck)]
        conns = [("Barge", m, "Deck", f"{m}_barge") for m in MOTION]
        # the DSUs' forces come with their derivatives: the barge's Hermite port
        conns += [("Deck", f, "Barge", f"{f}_hermite") for f in FORCES]
        conns += [("Deck", f"{f}_rate", "Barge", f"{f}_hermite_rate") for f in FORCES]
        params = {"Barge": barge, "Deck": deck}
        name = "two_body_hrp"
    components = [(n, f"{fmu}.fmu", ports(fmu), p) for n, fmu, p in comps]
    return name, components, conns, params


def run_positioned(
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
    """Co-simulate a positioned scenario (as :func:`orchestrator.scenario.coupled.run_coupled`)."""
    from floatover_fmu.build import ensure_fmus
    from floatover_fmu.files import atomic_write
    from floatover_fmu.models.reference import build_system
    from orchestrator.scenario.cosim import execute, fmu_dir

    t_wall = time.perf_counter()
    sc = Scenario.from_row(scenario)
    name, components, conns, params = system_definition(sc)
    folder = ensure_fmus(directory or fmu_dir())
    path = folder / f"{name}.ssd"  # written each time: its units' ports follow the build
    atomic_write(path, lambda tmp: write_ssd(tmp, name, components, conns))
    system = read_ssd(path)
    period = sc.period
    mono, _, derived = build_system(sc)  # the layout (checked) and the wave's size
    lay = mono.layout
    buoyancy = layout.hull(sc)[0].buoyancy
    arm = max([np.hypot(leg.x, leg.y) for leg in lay.legs] + [1.0])
    nominal = nominal_sizes(sc, mono.excitation, buoyancy, arm, signal_units(system))
    two = sc.system == "two_body"
    legs = lay.legs
    if two:
        leg_cols = [
            (("Deck", f"F_lmu_{k}"), ("Deck", f"gap_indicator_{k}"), ("Deck", f"gap_rate_{k}"))
            for k in range(1, len(legs) + 1)
        ]
    else:
        leg_cols = [
            (
                (f"LMU_{leg.name}", "F_lmu"),
                (f"LMU_{leg.name}", "gap_indicator"),
                (f"LMU_{leg.name}", "gap_rate"),
            )
            for leg in legs
        ]
    columns = [("Barge", m) for m in MOTION] + [c for cols in leg_cols for c in cols]
    deck_motion = [("Deck", f"{m}_deck") for m in MOTION] if two else []
    dsu_cols = [("Deck", f"F_dsu_{k}") for k in range(1, len(lay.supports) + 1)] if two else []
    columns += deck_motion + dsu_cols
    if sc.irregular:
        columns.append(("Barge", "eta"))
    fine = [c for cols in leg_cols for c in cols[:2]] + dsu_cols
    run = execute(
        system,
        sc,
        params,
        nominal,
        columns,
        fine,
        tolerance=tolerance,
        damping_ratios=[s.damping_ratio for s in lay.supports] if two else [],
        time_tol=time_tol,
        records_per_period=records_per_period,
        progress=progress,
        restart=restart,
        keep_restart=keep_restart,
    )
    frame = run.frame
    series = pd.DataFrame(index=frame.index)
    for name_, state in zip(MOTION, mono.names[:6], strict=True):
        series[state] = frame[f"Barge.{name_}"]
    if two:
        for name_ in MOTION:
            series[f"{name_}_deck"] = frame[f"Deck.{name_}_deck"]
    impact = "z_deck" if two else "z"
    series["z_impact"] = series[impact]
    series["v_impact"] = series["v_deck" if two else "v"]
    if sc.irregular:
        series["eta"] = frame["Barge.eta"]
    total = np.zeros(len(series))
    closed_any = np.zeros(len(series), bool)
    for leg, (f, g, _) in zip(legs, leg_cols, strict=True):
        force_ = frame[f"{f[0]}.{f[1]}"].to_numpy()
        series[f"lmu_force_{leg.name}"] = force_
        closed = force_ != 0
        series[f"penetration_{leg.name}"] = np.where(
            closed, -frame[f"{g[0]}.{g[1]}"].to_numpy(), 0.0
        )
        total += force_
        closed_any |= closed
    series["lmu_force"] = total
    series["contact"] = closed_any
    series["penetration"] = np.where(
        closed_any, series[[f"penetration_{leg.name}" for leg in legs]].max(axis=1), 0.0
    )
    if two:
        for s, (u, v) in zip(lay.supports, dsu_cols, strict=True):
            series[f"dsu_force_{s.name}"] = frame[f"{u}.{v}"]
        series["dsu_force"] = series[[f"dsu_force_{s.name}" for s in lay.supports]].sum(axis=1)
    ev = run.events
    if two:
        leg_of = {("Deck", f"gap_indicator_{k}"): legs[k - 1] for k in range(1, len(legs) + 1)}
    else:
        leg_of = {(f"LMU_{leg.name}", "gap_indicator"): leg for leg in legs}
    which = [leg_of[(u, i)] for u, i in zip(ev["unit"], ev["indicator"], strict=True)]
    out = pd.DataFrame(
        {
            "t": ev["t"],
            "kind": ev["kind"],
            "z": [-leg.gap for leg in which],
            "v": ev["v"],
            "leg": [leg.name for leg in which],
        }
    )
    at_steps = run.steps
    peak_f, peak_d = np.full(len(out), np.nan), np.full(len(out), np.nan)
    t_steps = at_steps.index.to_numpy()
    for leg, (f, g, _) in zip(legs, leg_cols, strict=True):
        mine = np.flatnonzero(out["leg"].to_numpy() == leg.name)
        peak_f[mine], peak_d[mine] = closure_peaks(
            out["t"].to_numpy()[mine],
            out["kind"].to_numpy()[mine],
            t_steps,
            at_steps[f"{f[0]}.{f[1]}"].to_numpy(),
            -at_steps[f"{g[0]}.{g[1]}"].to_numpy(),
        )
    out["peak_force"], out["peak_penetration"] = peak_f, peak_d
    meta = {
        "scenario": sc.as_row(),
        "mode": "coupled",
        "hydro": derived.get("hydro"),
        **run.meta,
        **layout.tables(lay),
        "wall_time_s": time.perf_counter() - t_wall,
    }
    if two and dsu_cols:
        meta["peaks"] = {
            f"dsu_force_{s.name}": refined_max(t_steps, np.abs(at_steps[f"{u}.{v}"].to_numpy()))
            for s, (u, v) in zip(lay.supports, dsu_cols, strict=True)
        }
    rec = Recording(series=series, events=out, period=period, meta=meta)
    rec.restart = run.restart  # the units' states for a confirmation (cosim.execute)
    return rec

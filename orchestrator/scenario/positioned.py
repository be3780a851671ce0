"""Co-simulation of positioned scenarios: heave, roll and pitch, or six DOFs, with LMUs,
DSUs (and in six DOFs cones, fenders and moorings) at their positions
(:mod:`floatover_fmu.models.layout`), as FMUs.

The systems are written per layout next to the built FMUs:

* ``one_body_hrp_<N>legs.ssd``: a ``Barge`` (barge and deck as one rigid body) and one
  ``LMUContact`` unit per LMU, ``LMU_<name>``, each reading the barge's motion and
  returning its generalised force on a port of its own (a vendor swaps one leg's model
  by swapping that unit);
* ``two_body_hrp.ssd``: a ``Barge`` and a ``Deck`` (the deck on its DSUs, with the
  LMUs below it, one ``gap_indicator_<k>`` per leg), coupled through the DSUs'
  generalised force;
* six DOFs, ``one_body_6dof_<N>legs_<M>fenders.ssd`` and ``two_body_6dof_<M>fenders.ssd``:
  the same units with ``dofs = six_dof`` (the barge with its mooring lines, each leg's cone
  with an indicator per side), and a ``Fender`` unit per fender, ``Fender_<name>``, on a
  barge port of its own.

The master locates events on every event indicator of every unit
(:func:`orchestrator.master.coupling.event_indicators`). :func:`plan` is what
:func:`orchestrator.scenario.coupled.run_coupled` runs and records for them: a Recording
with the monolithic run's columns (:func:`floatover_fmu.models.layout.record`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from floatover_fmu.models import layout, rigid
from floatover_fmu.models.systems import ParameterError
from orchestrator.master.system import read_ssd, write_ssd
from orchestrator.scenario.cosim import (
    Plan,
    closure_peaks,
    nominal_sizes,
    signal_units,
    switched,
)
from orchestrator.scenario.results import refined_max

MOTION = tuple(rigid.state_names(rigid.DOF_SETS["heave_roll_pitch"]))
FORCES = tuple(rigid.force_names(rigid.DOF_SETS["heave_roll_pitch"]))
#: six DOFs: the Barge unit's surge, sway and yaw (dofs=six_dof)
MOTION_SIX = tuple(rigid.state_names(rigid.added_dofs()[2]))
FORCES_SIX = tuple(rigid.force_names(rigid.added_dofs()[2]))
#: a LMUContact's cone sides (its gap_indicator_<side>) and the events they give
CONE_SIDES = {"xp": "x+", "xm": "x-", "yp": "y+", "ym": "y-"}


def equivalent_body(sc):
    """The one-body system's barge and deck as the one MassBody the Barge unit holds:
    their rigid assembly (:func:`floatover_fmu.models.rigid.assembly`)."""
    from floatover_fmu.models.rigid import assembly

    return assembly(layout.bodies(sc))


def _wave_parameters(sc) -> dict:
    out = {
        "dofs": sc.dofs,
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
    """A rigid body's parameters of the Barge or Deck unit (its mass under ``mass``)."""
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


def coupled_problem(sc) -> str | None:
    """What keeps a positioned scenario from its co-simulation (the value of ``dofs`` and
    why), or None: the units co-simulate heave, roll and pitch and six DOFs."""
    if sc.dofs in ("heave_roll_pitch", "six_dof"):
        return None
    return (
        f"{sc.dofs}: the co-simulation of LMUs and DSUs at their positions is in heave, roll "
        "and pitch (heave_roll_pitch) or six DOFs (six_dof)"
    )


def system_definition(sc):
    """``(name, components, connections, parameters)`` of a positioned scenario's system."""
    from floatover_fmu.build import ports
    from floatover_fmu.slaves.floatover_barge import PORTS
    from floatover_fmu.slaves.floatover_deck import DSU_SLOTS, LEG_SLOTS

    six = sc.dofs == "six_dof"
    issue = coupled_problem(sc)
    if issue:
        raise ParameterError.of("dofs", issue)
    legs = layout.legs(sc)
    hull_derived = layout.hull(sc)[3]
    barge = _wave_parameters(sc)
    barge["roll_damping"] = float(hull_derived["roll_damping"])
    motion, forces = MOTION, FORCES
    if six:
        motion, forces = MOTION + MOTION_SIX, FORCES + FORCES_SIX
        for dof in ("surge", "sway", "yaw"):
            barge[f"{dof}_damping"] = float(hull_derived[f"{dof}_damping"])
        barge["moorings"] = ";".join(
            ",".join([m.name] + [repr(float(getattr(m, c))) for c in layout.MOORING_COLUMNS[1:]])
            for m in layout.moorings(sc)
        )
    fenders = layout.fenders(sc)
    if sc.system == "one_body":
        if len(legs) + len(fenders) > PORTS:
            raise ParameterError(
                f"{len(legs)} legs and {len(fenders)} fenders: the Barge unit has {PORTS} "
                "force ports"
            )
        body = equivalent_body(sc)
        barge.update(_body_parameters(body), z0=float(sc.z0), v0=float(sc.v0))
        if six:
            barge["r_yaw"] = body.yaw_radius
        comps = [("Barge", "Barge", barge)]
        conns, params = [], {"Barge": barge}
        for k, leg in enumerate(legs, 1):
            unit = f"LMU_{leg.name}"
            p = {"x": leg.x, "y": leg.y, "gap": leg.gap, "k_lmu": leg.k_lmu, "b_lmu": leg.b_lmu}
            if six:
                p.update({c: float(getattr(leg, c)) for c in layout.LEG_HORIZONTAL_COLUMNS})
            comps.append((unit, "LMUContact", p))
            params[unit] = p
            conns += [("Barge", m, unit, f"{m}_carrier") for m in motion]
            conns += [(unit, f, "Barge", f"{f}_{k}") for f in forces]
        _fender_units(fenders, len(legs) + 1, motion, forces, comps, conns, params)
        name = f"one_body_hrp_{len(legs)}legs"
        if six:
            name = f"one_body_6dof_{len(legs)}legs_{len(fenders)}fenders"
    else:
        supports = layout.supports(sc)
        if len(legs) > LEG_SLOTS or len(supports) > DSU_SLOTS:
            raise ParameterError(
                f"{len(legs)} legs and {len(supports)} DSUs: the Deck unit has {LEG_SLOTS} "
                f"LMU and {DSU_SLOTS} DSU slots"
            )
        if len(fenders) > PORTS:
            raise ParameterError(f"{len(fenders)} fenders: the Barge unit has {PORTS} ports")
        b, d = layout.bodies(sc)
        barge.update(_body_parameters(b))
        deck = {
            "dofs": sc.dofs,
            **_body_parameters(d, "m_deck"),
            "legs": ";".join(
                f"{leg.name},{leg.x!r},{leg.y!r},{leg.gap!r},{leg.k_lmu!r},{leg.b_lmu!r}"
                for leg in legs
            ),
            "dsus": ";".join(
                f"{s.name},{s.x!r},{s.y!r},{s.k_dsu!r},{s.damping_ratio!r}" for s in supports
            ),
        }
        if six:
            barge["r_yaw"] = b.yaw_radius
            deck.update(r_yaw=d.yaw_radius)
            deck["cones"] = ";".join(
                ",".join([leg.name] + [repr(float(getattr(leg, c))) for c in CONE_COLUMNS])
                for leg in legs
            )
        comps = [("Barge", "Barge", barge), ("Deck", "Deck", deck)]
        conns = [("Barge", m, "Deck", f"{m}_barge") for m in motion]
        # the DSUs' forces come with their derivatives: the barge's Hermite port
        conns += [("Deck", f, "Barge", f"{f}_hermite") for f in forces]
        conns += [("Deck", f"{f}_rate", "Barge", f"{f}_hermite_rate") for f in forces]
        params = {"Barge": barge, "Deck": deck}
        _fender_units(fenders, 1, motion, forces, comps, conns, params)
        name = "two_body_hrp" if not six else f"two_body_6dof_{len(fenders)}fenders"
    components = [(n, f"{fmu}.fmu", ports(fmu, sc.dofs), p) for n, fmu, p in comps]
    return name, components, conns, params


#: a leg's cone columns of the Deck parameter ``cones`` (after the leg's name)
CONE_COLUMNS = ("z", "k_x", "k_y", "clearance_x", "clearance_y", "cone_slope")


def _fender_units(fenders, first_port, motion, forces, comps, conns, params):
    """A Fender unit per fender, ``Fender_<name>``, on the barge's ports from
    ``first_port`` on: each reads the barge's motion and returns its generalised force."""
    for k, fender in enumerate(fenders, first_port):
        unit = f"Fender_{fender.name}"
        p = {c: float(getattr(fender, c)) for c in layout.FENDER_COLUMNS[1:]}
        comps.append((unit, "Fender", p))
        params[unit] = p
        conns += [("Barge", m, unit, f"{m}_carrier") for m in motion]
        conns += [(unit, f, "Barge", f"{f}_{k}") for f in forces]


def _leg_column(two, k, leg, base, side=None):
    """The ``unit.variable`` of leg ``k`` (1-based) named ``leg``: ``base`` of its
    LMUContact unit (``LMU_<leg>``, one body) or of the deck's slot k (two bodies), with a
    cone side's suffix."""
    if two:
        return f"Deck.{base}_{k}" + (f"_{side}" if side else "")
    return f"LMU_{leg}.{base}" + (f"_{side}" if side else "")


def _element_columns(lay, leg_cols, fender_cols, two=False):
    """``(element, force column, gap column, magnitude)`` of every contact whose events
    carry peaks: each leg (its LMU), each cone side's sleeve and funnel (the leg's force
    along the axis, by magnitude: a side pushes either way) and each fender."""
    out = [
        (leg.name, f"{f[0]}.{f[1]}", f"{g[0]}.{g[1]}", False)
        for leg, (f, g, _) in zip(lay.legs, leg_cols, strict=True)
    ]
    sides = {v: k for k, v in CONE_SIDES.items()}
    number = {leg.name: k for k, leg in enumerate(lay.legs, 1)}
    for stop in lay.stops:
        side = sides[stop.name[len(stop.leg) + 1 :].rstrip("^")]
        k = number[stop.leg]
        gap = _leg_column(two, k, stop.leg, "gap_indicator", side)
        force = _leg_column(two, k, stop.leg, f"F_{'xy'[stop.axis]}")
        out.append((stop.name, force, gap, True))
    for f, ((u, v), (_, g)) in zip(lay.fenders, fender_cols, strict=True):
        out.append((f.name, f"{u}.{v}", f"{u}.{g}", False))
    return out


def _events(run, lay, two):
    """The co-simulation's events as the monolithic run's (``t, kind, z, v, leg``) and the
    values at the accepted steps: a leg's penetration and separation, a cone side's
    ``cone_contact`` and ``cone_release`` (named as its sleeve, ``A1.x+``, while the leg
    is closed, else its funnel, ``A1.x+^``), a fender's ``fender_contact`` and
    ``fender_release``; ``z`` the contact's motion at the event and ``v`` its rate (for a
    cone or fender, outwards along its side, as the monolithic record's)."""
    ev, at_steps = run.events, run.steps
    fenders = {f.name: f for f in lay.fenders}
    stops = {s.name: s for s in lay.stops}
    t_steps = at_steps.index.to_numpy()
    rows = []
    for t, kind, v, unit, indicator in zip(
        ev["t"], ev["kind"], ev["v"], ev["unit"], ev["indicator"], strict=True
    ):
        opening = kind != "penetration"
        if unit.startswith("Fender_"):
            f = fenders[unit[len("Fender_") :]]
            rows.append((t, "fender_" + ("release" if opening else "contact"), f.gap, -v, f.name))
            continue
        # a leg's: the deck's slot k (gap_indicator_k, a cone gap_indicator_k_xp) or the
        # LMUContact unit's (gap_indicator, gap_indicator_xp)
        parts = indicator[len("gap_indicator") :].strip("_").split("_")
        if two:
            k, side = int(parts[0]), (parts[1] if len(parts) > 1 else None)
        else:
            k = 1 + [leg.name for leg in lay.legs].index(unit[len("LMU_") :])
            side = parts[0] or None
        leg = lay.legs[k - 1]
        if side is None:
            rows.append((t, kind, -leg.gap, v, leg.name))
        else:  # a cone side: its sleeve while the leg is closed, else its funnel
            at = min(np.searchsorted(t_steps, t), len(t_steps) - 1)
            leg_gap = _leg_column(two, k, leg.name, "gap_indicator")
            leg_closed = at_steps[leg_gap].to_numpy()[at] < 0
            stop = stops[f"{leg.name}.{CONE_SIDES[side]}"]
            if not leg_closed:
                stop = stops[stop.name + "^"]
            kind = "cone_" + ("release" if opening else "contact")
            rows.append((t, kind, stop.gap, -v, stop.name))
    out = pd.DataFrame(rows, columns=["t", "kind", "z", "v", "leg"])
    return out, at_steps


def plan(sc, directory=None) -> Plan:
    """The plan of a positioned scenario for :func:`orchestrator.scenario.coupled.run_coupled`:
    its layout's system (written next to the built FMUs each time: its units' ports follow
    the build), the nominal sizes, what is recorded, and the record of the monolithic
    run's columns (:func:`floatover_fmu.models.layout.record`)."""
    from floatover_fmu.build import ensure_fmus
    from floatover_fmu.files import atomic_write
    from floatover_fmu.models.reference import build_system
    from orchestrator.scenario.cosim import fmu_dir

    name, components, conns, params = system_definition(sc)
    folder = ensure_fmus(directory or fmu_dir())
    path = folder / f"{name}.ssd"  # written each time: its units' ports follow the build
    atomic_write(path, lambda tmp: write_ssd(tmp, name, components, conns))
    system = read_ssd(path)
    mono, _, derived = build_system(sc)  # the layout (checked) and the wave's size
    lay = mono.layout
    buoyancy = layout.hull(sc)[0].buoyancy
    arm = max([np.hypot(leg.x, leg.y) for leg in lay.legs] + [1.0])
    nominal = nominal_sizes(sc, mono.excitation, buoyancy, arm, signal_units(system))
    two = sc.system == "two_body"
    six = sc.dofs == "six_dof"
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
    # six DOFs: each leg's cone forces and sides, each fender's force and gap
    coned = [(k, leg) for k, leg in enumerate(legs, 1) if any(s.leg == leg.name for s in lay.stops)]
    cone_cols = [
        (leg.name, axis, tuple(_leg_column(two, k, leg.name, f"F_{axis}").split(".", 1)))
        for k, leg in coned
        for axis in "xy"
    ]
    side_cols = [
        tuple(_leg_column(two, k, leg.name, "gap_indicator", key).split(".", 1))
        for k, leg in coned
        for key, side in CONE_SIDES.items()
        if any(s.name == f"{leg.name}.{side}" for s in lay.stops)
    ]
    fender_cols = [
        ((f"Fender_{f.name}", "F_fender"), (f"Fender_{f.name}", "gap_indicator"))
        for f in lay.fenders
    ]
    motion = MOTION + (MOTION_SIX if six else ())
    columns = [("Barge", m) for m in motion] + [c for cols in leg_cols for c in cols]
    columns += [c for _, _, c in cone_cols] + [c for cols in fender_cols for c in cols]
    deck_motion = [("Deck", f"{m}_deck") for m in motion] if two else []
    dsu_cols = [("Deck", f"F_dsu_{k}") for k in range(1, len(lay.supports) + 1)] if two else []
    columns += deck_motion + dsu_cols
    if sc.irregular:
        columns.append(("Barge", "eta"))
    fine = [c for cols in leg_cols for c in cols[:2]] + dsu_cols
    fine += [c for _, _, c in cone_cols] + side_cols + [c for cols in fender_cols for c in cols]
    columns_of = (leg_cols, cone_cols, fender_cols, dsu_cols)

    def record(run):
        return _record(sc, run, mono, lay, columns_of, derived)

    damping = [s.damping_ratio for s in lay.supports] if two else []
    return Plan(system, params, nominal, columns, fine, damping, record)


def _record(sc, run, mono, lay, columns_of, derived):
    """The record of a positioned co-simulation, as the monolithic run's
    (:func:`floatover_fmu.models.layout.record`): ``(series, events, meta, waves)``."""
    leg_cols, cone_cols, fender_cols, dsu_cols = columns_of
    two = sc.system == "two_body"
    legs = lay.legs
    motion = MOTION + (MOTION_SIX if sc.dofs == "six_dof" else ())
    frame = run.frame
    series = pd.DataFrame(index=frame.index)
    n = len(lay.dofs)
    for state in mono.names[: 2 * n]:  # the unit's outputs are named as the model's states
        series[state] = frame[f"Barge.{state}"]
    if two:
        for name_ in motion:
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
    for leg_name, axis, (u, v) in cone_cols:
        series[f"lmu_force_{axis}_{leg_name}"] = frame[f"{u}.{v}"]
    for f, ((u, v), _) in zip(lay.fenders, fender_cols, strict=True):
        series[f"fender_force_{f.name}"] = frame[f"{u}.{v}"]
    if lay.moorings:
        q = series[mono.names[:n]].to_numpy()
        for key, value in layout.mooring_tensions(lay.moorings, lay.dofs, q).items():
            series[key] = value
    out, at_steps = _events(run, lay, two)
    t_steps = at_steps.index.to_numpy()
    peak_f, peak_d = np.full(len(out), np.nan), np.full(len(out), np.nan)
    contact_of = {"penetration": "penetration", "separation": "separation"}
    contact_of |= {"cone_contact": "penetration", "cone_release": "separation"}
    contact_of |= {"fender_contact": "penetration", "fender_release": "separation"}
    kinds = np.array([contact_of[k] for k in out["kind"]], dtype=object)
    names, times = out["leg"].to_numpy(), out["t"].to_numpy()
    for element, force, gap, magnitude in _element_columns(lay, leg_cols, fender_cols, two):
        mine = np.flatnonzero(names == element)
        t_mine, kinds_mine = times[mine], kinds[mine]
        if magnitude:  # a cone side's part: its closures end with its leg's contact changing
            side = element.rstrip("^")
            both = (names == side) | (names == side + "^")
            leg = names == element.split(".", 1)[0]
            order = np.flatnonzero(both | leg)  # in time, as the events are
            t_mine = times[order]
            kinds_mine = np.where(leg[order], "separation", kinds[order])
            keep = names[order] == element
            mine = order[keep]
        f, d = closure_peaks(
            t_mine,
            kinds_mine,
            t_steps,
            np.abs(at_steps[force].to_numpy()) if magnitude else at_steps[force].to_numpy(),
            -at_steps[gap].to_numpy(),
        )
        if magnitude:
            f, d = f[keep], d[keep]
        peak_f[mine], peak_d[mine] = f, d
    out["peak_force"], out["peak_penetration"] = peak_f, peak_d
    meta = {"hydro": derived.get("hydro"), **layout.tables(lay)}
    peaks = {}
    if two and dsu_cols:
        peaks = {
            f"dsu_force_{s.name}": refined_max(t_steps, np.abs(at_steps[f"{u}.{v}"].to_numpy()))
            for s, (u, v) in zip(lay.supports, dsu_cols, strict=True)
        }
    # each leg's horizontal LMU force at the accepted steps (short where a cone engages):
    # its largest, unrefined, for a leg whose sleeve engages as the leg closes (no event)
    for leg_name, axis, (u, v) in cone_cols:
        force = np.abs(at_steps[f"{u}.{v}"].to_numpy())
        peaks[f"lmu_force_{axis}_{leg_name}"] = float(force.max(initial=0.0))
    if peaks:
        meta["peaks"] = peaks
    return series, out, meta, None

"""Six DOFs co-simulated: the Barge unit with dofs = six_dof (moorings inside it), a
LMUContact unit per leg (its LMU and its cone) and a Fender unit per fender, against the
exact monolithic solver (docs/six_dof.md, "Co-simulation")."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from floatover_fmu.models import layout, rigid
from floatover_fmu.models.scenario import Scenario
from orchestrator.master.slave import Slave
from orchestrator.scenario.positioned import system_definition
from orchestrator.scenario.run import run_scenario

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = pd.read_csv(ROOT / "scenarios" / "six_dof_coupled.csv", comment="#")
#: the coupling tolerance of the comparison: the six-DOF contact motion is sensitive (a
#: deviation grows tenfold in about 10 s), so the coupling error must be small over the
#: compared periods. At 1e-4 the beam seas missed a cone side that closes for 4 ms
#: (0.4 mm) before its leg lifts, 0.5 s before the end; at 3e-5 all three keep their
#: counts, the LMU peaks within 2.7e-5 (head seas), 8.9e-5 (beam seas) and 3.0e-4 (two
#: bodies)
TOLERANCE = 3e-5
CLOSINGS = ("penetration", "cone_contact", "fender_contact")


def _closings(events):
    hits = events[events["kind"].isin(CLOSINGS)]
    return hits.groupby("leg").size().to_dict()


@pytest.mark.parametrize("row", SHIPPED.to_dict("records"), ids=list(SHIPPED["scenario_id"]))
def test_shipped_six_dof_scenarios_coupled_equal_monolithic(fmu_dir, monkeypatch, row):
    """scenarios/six_dof_coupled.csv (head seas, and beam seas with the fenders closing),
    one period of transient and three analysed: every element's closings (each LMU, each
    cone side's sleeve and funnel, each fender) equal in number, and every per-element peak
    (each leg's vertical and horizontal LMU force, each fender's force) within 0.5 % of the
    exact solution's (the issue's acceptance; measured at TOLERANCE above), impact
    velocities within 1 %."""
    monkeypatch.setenv("FLOATOVER_FMU_DIR", str(fmu_dir))
    sc = Scenario.from_row(row)
    mono, sm = run_scenario(sc)
    co, sc_ = run_scenario(sc, mode="coupled", tolerance=TOLERANCE, confirm=False)
    assert co.meta["mode"] == "coupled"
    assert _closings(co.events) == _closings(mono.events)
    assert sum(leg["impact_count"] for leg in sm["lmu"]) > 0
    for a, b in zip(sc_["lmu"], sm["lmu"], strict=True):
        assert a["name"] == b["name"] and a["impact_count"] == b["impact_count"]
        for key in ("max_force", "max_force_x", "max_force_y"):
            assert a[key] == pytest.approx(b[key], rel=5e-3), (a["name"], key)
        assert a["max_impact_velocity"] == pytest.approx(b["max_impact_velocity"], rel=1e-2)
    for a, b in zip(sc_["fender"], sm["fender"], strict=True):
        assert a["name"] == b["name"] and a["impact_count"] == b["impact_count"]
        assert a["max_force"] == pytest.approx(b["max_force"], rel=5e-3, abs=1.0)
    if row["wave_heading"] == 90:  # the fenders close in beam seas
        assert sum(f["impact_count"] for f in sm["fender"]) > 0
    # the record's horizontal columns are the monolithic run's, with their units
    for column in ("sway", "psi", "lmu_force_x_A1", "fender_force_FA1", "mooring_tension_M1"):
        assert column in co.series
    t = mono.series.index.to_numpy()
    # within 0.5 % of each signal's range, or of a floor where head seas leave it at
    # round-off (1 cm of sway, 1e-4 rad of yaw, 10 kN of tension)
    for column, floor in (("sway", 1e-2), ("psi", 1e-4), ("mooring_tension_M1", 1e4)):
        a = mono.series[column].to_numpy()
        b = np.interp(t, co.series.index.to_numpy(), co.series[column].to_numpy())
        assert np.abs(a - b).max() < 5e-3 * max(np.ptp(a), floor), column


def _carrier(slave, q, qd):
    names = ("z", "phi", "theta", "surge", "sway", "psi")
    values = {f"{n}_carrier": float(v) for n, v in zip(names, q, strict=True)}
    rates = ("v", "phi_rate", "theta_rate", "surge_rate", "sway_rate", "psi_rate")
    values |= {f"{n}_carrier": float(v) for n, v in zip(rates, qd, strict=True)}
    slave.set(values)


GENERALISED = ("F_heave", "M_roll", "M_pitch", "F_surge", "F_sway", "M_yaw")


def test_the_leg_and_fender_units_are_the_models_laws(fmu_dir):
    """A LMUContact with its cone and a Fender, at random carrier motions that open and
    close every part: each unit's generalised force equals the monolithic model's for the
    same contacts (:func:`floatover_fmu.models.rigid._contact_terms` on the engaged set,
    ``-(K q + B q') + f``) to 1e-9 of its size, the leg's horizontal forces equal the
    record's rule (direction k g of each engaged side), and each indicator is the gap of the
    part that can act (the sleeve's while the leg is closed, else the funnel's)."""
    leg = rigid.Leg(
        "A1",
        40.0,
        25.0,
        0.05,
        1e8,
        2e6,
        z=20.0,
        k_x=3e7,
        k_y=4e7,
        clearance_x=0.02,
        clearance_y=0.03,
        cone_slope=1.0,
    )
    fender = rigid.Fender("FA1", 30.0, -23.0, 2.0, 0.1, 2e7, 1e5)
    rng = np.random.default_rng(7)
    params = {c: getattr(leg, c) for c in ("x", "y", "gap", "k_lmu", "b_lmu")}
    params |= {c: getattr(leg, c) for c in layout.LEG_HORIZONTAL_COLUMNS}
    contacts = (leg, *rigid.cone_stops([leg]))
    seen = set()
    fender_params = {c: getattr(fender, c) for c in layout.FENDER_COLUMNS[1:]}
    with (
        Slave(fmu_dir / "LMUContact.fmu", "leg6", params) as s,
        Slave(fmu_dir / "Fender.fmu", "fender6", fender_params) as f,
    ):
        s.initialize()
        f.initialize()
        for _ in range(300):
            q = rng.normal(0.0, [0.05, 0.002, 0.002, 0.04, 0.05, 0.001])
            qd = rng.normal(0.0, [0.1, 0.005, 0.005, 0.1, 0.1, 0.002])
            for unit in (s, f):
                _carrier(unit, q, qd)
            g = np.array([c.row(rigid.SIX) @ q + c.gap for c in contacts])
            r = np.array([c.row(rigid.SIX) @ qd for c in contacts])
            mask = sum(1 << i for i in range(len(g)) if rigid.closed(g[i], r[i]))
            on = rigid.engaged(contacts, mask)
            seen.add(tuple(on))
            k, b, f0 = rigid._contact_terms(contacts, mask, rigid.SIX)
            expected = -(k @ q + b @ qd) + f0
            got = np.array(list(s.get(GENERALISED).values()))
            scale = max(np.abs(expected).max(), 1.0)
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * scale)
            fx = sum(
                c.direction * c.k * g[i]
                for i, c in enumerate(contacts)
                if on[i] and i and c.axis == 0
            )
            assert s.get(["F_x"])["F_x"] == pytest.approx(fx, abs=1e-9 * scale)
            closed = bool(mask & 1)
            for i, c in enumerate(contacts[1:], start=1):
                side = f"{'xy'[c.axis]}{'p' if c.direction > 0 else 'm'}"
                if c.funnel != closed:  # the part that can act
                    name = f"gap_indicator_{side}"
                    assert s.get([name])[name] == pytest.approx(g[i], abs=1e-12)
            # the fender
            gf = fender.row(rigid.SIX) @ q + fender.gap
            rf = fender.row(rigid.SIX) @ qd
            on_f = rigid.closed(gf, rf)
            force = -fender.k_fender * gf - fender.b_fender * rf if on_f else 0.0
            expected_f = force * fender.row(rigid.SIX)
            got_f = np.array(list(f.get(GENERALISED).values()))
            np.testing.assert_allclose(got_f, expected_f, rtol=0, atol=1e-9 * max(abs(force), 1.0))
            got = f.get(["F_fender", "gap_indicator"])
            assert [got["F_fender"], got["gap_indicator"]] == pytest.approx([force, gf], abs=1e-9)
    # the leg closed and open, with sleeves and funnels engaged
    assert {on[0] for on in seen} == {False, True} and len(seen) > 10


def test_the_shipped_six_dof_system_and_what_is_refused():
    """The one-body six-DOF system: a Barge in six DOFs with its four mooring lines, a
    LMUContact per leg and a Fender per fender, each on a port of its own; the two-body one:
    the Barge and a Deck in six DOFs with the legs' cones, coupled by the barge's 12
    motion signals and the DSUs' six generalised forces with their rates (the Hermite
    port), and the fenders on ports 1 to 4."""
    sc = Scenario("one_body", dofs="six_dof", wave_height=1.5, wave_period=10.0)
    name, components, conns, params = system_definition(sc)
    assert name == "one_body_6dof_4legs_4fenders"
    units = [c[0] for c in components]
    assert units == ["Barge", "LMU_A1", "LMU_A2", "LMU_B1", "LMU_B2"] + [
        f"Fender_{f.name}" for f in layout.fenders(sc)
    ]
    assert params["Barge"]["dofs"] == "six_dof" and params["Barge"]["moorings"].count(";") == 3
    ports = {b_conn.rsplit("_", 1)[1] for a, _, b, b_conn in conns if b == "Barge"}
    assert ports == {str(k) for k in range(1, 9)}
    name, components, conns, params = system_definition(
        Scenario("two_body", dofs="six_dof", wave_height=1.5, wave_period=10.0)
    )
    assert name == "two_body_6dof_4fenders"
    assert params["Deck"]["dofs"] == "six_dof" and params["Deck"]["cones"].count(";") == 3
    into_deck = {b_conn for a, _, b, b_conn in conns if (a, b) == ("Barge", "Deck")}
    assert len(into_deck) == 12
    hermite = {b_conn for a, _, b, b_conn in conns if (a, b) == ("Deck", "Barge")}
    assert len(hermite) == 12 and all("hermite" in c for c in hermite)

"""Heave, roll and pitch co-simulated: Barge with LMUContact units (one per LMU) or with
a Deck (DSUs and LMUs at their positions), against the exact monolithic solver."""

import numpy as np
import pytest

from floatover_fmu.models.scenario import Scenario
from orchestrator.master.coupling import event_indicators
from orchestrator.scenario.coupled import run_coupled
from orchestrator.scenario.positioned import equivalent_body, system_definition
from orchestrator.scenario.results import summarize
from orchestrator.scenario.run import run_scenario


def test_event_indicators_pair_each_indicator_with_its_rate():
    names = [
        "F_lmu_1",
        "gap_indicator_2",
        "gap_rate_2",
        "gap_indicator_1",
        "gap_indicator",
        "gap_rate",
        "gap_indicator_x",
    ]
    assert event_indicators(names) == [
        ("gap_indicator", "gap_rate"),
        ("gap_indicator_1", None),
        ("gap_indicator_2", "gap_rate_2"),
        ("gap_indicator_x", None),
    ]


@pytest.mark.parametrize(
    "system, heading",
    [
        ("two_body", 135.0),
        ("two_body", 225.0),  # the mirror image of 135 deg (read from it by the symmetry)
        ("one_body", 180.0),
        pytest.param("one_body", 150.0, marks=pytest.mark.slow),  # 26 s; 180 deg is kept
    ],
)
def test_four_legs_coupled_equal_monolithic(fmu_dir, system, heading):
    """Four LMUs (and six DSUs), T = 10 s, H = 1.5 m, 40 periods of transient and 10
    analysed, at the default tolerance: the same label, the same impact count per leg,
    per-leg peak LMU forces and per-DSU peak forces within 0.5 % and impact instants within
    1e-3 T (the acceptance of the coupled-equals-monolithic issue, per leg). In head seas
    the port and starboard legs close at the same instants: two event indicators crossing
    in one step. At 150 deg the one-body system has a second periodic orbit of the same
    label that a co-simulation at the plain tolerance in contact settled on (per-leg peaks
    40 % off): the contact factor keeps it on the exact solution's."""
    sc = Scenario(
        system=system,
        dofs="heave_roll_pitch",
        wave_height=1.5,
        wave_period=10.0,
        wave_heading=heading,
        n_periods=10,
        transient_periods=40,
        scenario_id=f"{system}_{heading:g}",
    )
    mono, sm = run_scenario(sc)
    co = run_coupled(sc, directory=fmu_dir)
    sc_ = summarize(co, sc.scenario_id)
    assert sc_["motion"] == sm["motion"] and sm["motion"].startswith("P")
    for a, b in zip(sc_["lmu"], sm["lmu"], strict=True):
        assert a["name"] == b["name"] and a["impact_count"] == b["impact_count"] > 0
        assert a["max_force"] == pytest.approx(b["max_force"], rel=5e-3)
    for a, b in zip(sc_.get("dsu", []), sm.get("dsu", []), strict=True):
        assert a["max_force"] == pytest.approx(b["max_force"], rel=5e-3)
    for leg in sm["lmu"]:
        tm = mono.events[mono.events["leg"] == leg["name"]]["t"].to_numpy()
        tc = co.events[co.events["leg"] == leg["name"]]["t"].to_numpy()
        assert len(tm) == len(tc)
        assert np.max(np.abs(tm - tc)) < 1e-3 * sc.period
    if heading == 180.0:
        ev = co.events
        np.testing.assert_allclose(
            ev[ev["leg"] == "A1"]["t"].to_numpy(), ev[ev["leg"] == "A2"]["t"].to_numpy(), atol=1e-6
        )


def test_two_body_irregular_sea_of_many_components_coupled_equals_monolithic(fmu_dir, monkeypatch):
    """A JONSWAP sea of 100 components from 150 deg on the two-body heave-roll-pitch system:
    the Barge carries the sea's particular solution (more than 4 components), which it
    solves per component on the resolvent (the free barge's generator has no
    well-conditioned modal form: its initialisation failed). 120 s at the default
    tolerance: the same impacts per leg, each leg's largest force within 0.5 % (measured
    1e-4) and each DSU's."""
    sc = Scenario(
        "two_body",
        dofs="heave_roll_pitch",
        sea="jonswap",
        hs=1.5,
        tp=10.0,
        n_components=100,
        wave_heading=150.0,
        duration=120.0,
        gap=0.3,
        scenario_id="jonswap_h150",
    )
    monkeypatch.setenv("FLOATOVER_FMU_DIR", str(fmu_dir))
    _, sm = run_scenario(sc)
    _, sc_ = run_scenario(sc, mode="coupled", confirm=False)
    assert sm["impact_count"] > 0
    for a, b in zip(sc_["lmu"], sm["lmu"], strict=True):
        assert a["name"] == b["name"] and a["impact_count"] == b["impact_count"]
        assert a["max_force"] == pytest.approx(b["max_force"], rel=5e-3, abs=1.0)
    for a, b in zip(sc_["dsu"], sm["dsu"], strict=True):
        assert a["max_force"] == pytest.approx(b["max_force"], rel=5e-3)


def test_one_body_system_has_a_unit_per_leg():
    sc = Scenario(system="one_body", dofs="heave_roll_pitch", wave_height=1.5, wave_period=10.0)
    name, components, conns, params = system_definition(sc)
    assert name == "one_body_hrp_4legs"
    assert [c[0] for c in components] == ["Barge", "LMU_A1", "LMU_A2", "LMU_B1", "LMU_B2"]
    assert ("LMU_B2", "M_pitch", "Barge", "M_pitch_4") in conns
    body = equivalent_body(sc)
    assert body.mass == pytest.approx(sc.m_barge + sc.m_deck)
    assert params["LMU_A1"] == {"x": 30.0, "y": 30.0, "gap": 0.0, "k_lmu": 6.5e8 / 4, "b_lmu": 0.0}

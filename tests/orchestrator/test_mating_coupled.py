"""The mating operation co-simulated: a barge unit, the MatingDeck and the Jacking unit as
FMUs, against the exact monolithic solution of the same operation."""

import pytest

from floatover_fmu.models.reference import run_mating
from floatover_fmu.models.scenario import Scenario
from orchestrator.scenario.mating import run_mating_coupled

#: the issue's bound on the key figures of the coupled run against the monolithic one. The
#: runs below agree far better at the default coupling tolerance (1e-6 to 3e-4 of each
#: figure); the coupling error converges with the tolerance (heave: the largest LMU force
#: 2.9e-4, 1.2e-5 and 2e-8 off at 1e-3, 1e-4 and 1e-5)
REL = 5e-3

#: a fast operation: jacks at 1 m/min from 20 s, stopped 5 cm clear of the DSUs
FAST = {
    "operation": "mating",
    "lowering": "jacking",
    "wave_height": 1.0,
    "wave_period": 10.0,
    "jacking_rate": 1.0,
    "hold": 20.0,
    "start": "phase",
    "start_phase": 0.0,
    "end_clearance": 0.05,
    "lowering_duration": 300.0,
}

CASES = {
    "heave": {"dofs": "heave", "wave_heading": 180.0, "gap": 0.1},
    "heave_elastomer": {
        "dofs": "heave",
        "wave_heading": 180.0,
        "gap": 0.1,
        "lmu_curve": "scenarios/lmu_elastomer.csv",
    },
    "hrp_150": {"dofs": "heave_roll_pitch", "wave_heading": 150.0, "gap": 0.3},
}
#: the coupling tolerance of each case: the default, but for heave, roll and pitch at 150 deg
#: 1e-4: there DSU D6, lifted off, comes back within 34 um of contact at 189.84 s, and the
#: coupling error at 1e-3 (56 um there) closes it for 31 ms, one lift-off and one contact
#: more than the exact solution (at 3e-4 and 1e-4 the counts are equal; 13 % more time)
TOLERANCE = {"hrp_150": 1e-4}


def _figures_agree(a, b):
    """Every key figure of ``b`` (coupled) equals ``a``'s (monolithic): counts exactly,
    forces, times and velocities within REL."""
    assert b["separated"] is a["separated"] is True
    assert b["first_contact_leg"] == a["first_contact_leg"]
    for key in ("n_recontacts", "hold_impacts"):
        assert b[key] == a[key], key
    for key in (
        "t_first_contact",
        "v_first_contact",
        "t_transfer_10",
        "t_transfer_90",
        "transfer_duration",
        "t_separation",
        "max_lmu_force",
        "max_dsu_force",
        "max_draft_change",
    ):
        assert b[key] == pytest.approx(a[key], rel=REL), key
    for kind in ("lmu", "dsu"):
        assert [e["name"] for e in b[kind]] == [e["name"] for e in a[kind]]
        for x, y in zip(a[kind], b[kind], strict=True):
            assert y["max_force"] == pytest.approx(x["max_force"], rel=REL), (kind, x["name"])
            if kind == "lmu":
                assert y["impact_count"] == x["impact_count"], x["name"]
                assert y["max_impact_velocity"] == pytest.approx(x["max_impact_velocity"], rel=REL)


@pytest.mark.parametrize("case", list(CASES))
def test_coupled_operation_equals_the_monolithic_one(fmu_dir, case):
    """Hold, first contact, load transfer, the re-contacts and separation in the co-simulation
    (the DSUs' and LMUs' events located by the master on the MatingDeck's gap indicators)
    equal the exact piecewise-linear solution: equal contact counts, every key figure
    within 0.5 %, and the same DSU lift-offs and re-contacts."""
    sc = Scenario("two_body", **FAST, **CASES[case])
    mono = run_mating(sc)
    kwargs = {"tolerance": TOLERANCE[case]} if case in TOLERANCE else {}
    coupled = run_mating_coupled(sc, directory=fmu_dir, **kwargs)
    _figures_agree(mono.meta["mating"], coupled.meta["mating"])
    for kind in ("penetration", "dsu_lift_off", "dsu_contact", "segment_closing"):
        a = (mono.events["kind"] == kind).sum()
        assert (coupled.events["kind"] == kind).sum() == a, kind
    assert coupled.meta["mode"] == "coupled"
    # the record: the stroke, and the deck's weight passing to the LMUs
    assert coupled.series["stroke"].iloc[-1] == pytest.approx(
        mono.series["stroke"].iloc[-1], rel=1e-4
    )
    assert coupled.series["lmu_share"].iloc[-1] == pytest.approx(
        mono.series["lmu_share"].iloc[-1], rel=REL
    )


def test_ballast_is_refused_in_a_co_simulation(fmu_dir):
    from floatover_fmu.errors import ParameterError

    row = {**FAST, "lowering": "ballast", "ballast_rate": 50.0, "end_clearance": None}
    sc = Scenario("two_body", **row)
    with pytest.raises(ParameterError, match="lowering.*ballast is run monolithic only"):
        run_mating_coupled(sc, directory=fmu_dir)


def test_simulate_mode_coupled_runs_a_mating_row(fmu_dir, tmp_path, monkeypatch, capsys):
    """``floatover simulate --mode coupled`` on a mating row co-simulates it and says so; its
    figures are the monolithic run's within 0.5 %."""
    import json

    from orchestrator.cli import main

    monkeypatch.setenv("FLOATOVER_FMU_DIR", str(fmu_dir))
    row = {"scenario_id": "fast", "system": "two_body", **FAST, **CASES["heave"]}
    csv = tmp_path / "fast.csv"
    csv.write_text(",".join(row) + "\n" + ",".join(str(v) for v in row.values()) + "\n")
    runs = {}
    for mode in ("monolithic", "coupled"):
        assert main(["simulate", str(csv), "--id", "fast", "--mode", mode, "--json"]) == 0
        runs[mode] = json.loads(capsys.readouterr().out)
    assert runs["coupled"]["mode"] == "coupled" and runs["monolithic"]["mode"] == "monolithic"
    _figures_agree(runs["monolithic"], runs["coupled"])
    assert main(["simulate", str(csv), "--id", "fast", "--mode", "coupled"]) == 0
    assert "fast: mating by jacking (co-simulated)" in capsys.readouterr().out

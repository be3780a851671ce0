"""Scenario files: validation of a whole file, and the paper's motion labels."""

import json

import pytest

from orchestrator.cli import main
from orchestrator.scenario.schema import ScenarioError, read_scenarios

BAD = """scenario_id,system,wave_height,wave_period,colour
ok1,one_body,1.5,22,
neg,one_body,1.5,-22,
ok1,two_body,1.5,13,
bad,submarine,1.5,13,
"""


def test_every_problem_is_listed(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text(BAD)
    with pytest.raises(ScenarioError) as info:
        read_scenarios(path)
    text = str(info.value)
    assert "column 'colour': unknown column" in text
    assert "row 3 (scenario_id=neg), column 'wave_period': '-22' must be > 0" in text
    assert "row 4 (scenario_id=ok1), column 'scenario_id': duplicate of row 2" in text
    assert "row 5 (scenario_id=bad), column 'system': 'submarine' is not one of" in text
    assert len(info.value.problems) == 4


def test_missing_required_column(tmp_path):
    path = tmp_path / "andreaus.csv"
    path.write_text("scenario_id,system,force_amplitude\na,andreaus,1.0\n")
    with pytest.raises(
        ScenarioError,
        match=r"row 2 \(scenario_id=a\), column 'omega': required "
        r"for system=andreaus \(column missing\)",
    ):
        read_scenarios(path)


def test_cli_reports_and_exits_1(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text(BAD)
    assert main(["simulate", str(path), "--id", "ok1"]) == 1
    err = capsys.readouterr().err
    assert "4 problems" in err and "must be > 0" in err


@pytest.mark.parametrize(
    "sid, label", [("fig11_T5", "P1-I1"), ("fig11_T13", "P1-I2"), ("fig11_T22", "P1-I3")]
)
def test_fig11_labels(sid, label, capsys):
    """One-body barge, h = 1.5 m, Table 1 with the database's A(inf): the labels of Fig. 11."""
    assert main(["simulate", "scenarios/fig11_one_body.csv", "--id", sid, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["motion"] == label
    assert len(out["impacts"]) == int(label[-1])
    assert {
        "scenario_id",
        "period_m",
        "impacts_n",
        "max_lmu_force",
        "max_dsu_force",
        "max_penetration",
        "poincare",
        "wall_time_s",
    } <= set(out)


@pytest.mark.parametrize(
    "sid, label", [("fig14", "P1-I3"), ("fig15_soft_dsu", "P1-I2"), ("fig15_stiff_lmu", "P2-I8")]
)
def test_two_body_labels(sid, label, capsys):
    """Fig. 14 (two body, mu = 0.05: P1-I3) and the Fig. 15 variants (soft DSU: P1-I2, stiff
    LMU: the paper's period-2 impact-8)."""
    assert main(["simulate", "scenarios/fig14_15_two_body.csv", "--id", sid, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["motion"] == label
    assert out["max_dsu_force"] > 0


def test_table1_a_inf_misprint_does_not_reproduce(capsys):
    """Table 1's printed A33(inf) = 1.95e7 kg gives P1-I3 at T = 13 s where Fig. 11 shows
    P1-I2: the evidence that the database value (1.94e8) is the right one."""
    assert (
        main(
            ["simulate", "scenarios/table1_a_inf_misprint.csv", "--id", "Ainf1.95e7_T13", "--json"]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["motion"] != "P1-I2"

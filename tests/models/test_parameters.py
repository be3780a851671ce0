"""The parameter table is the one description of a scenario's inputs: the CSV schema, the
Scenario's fields and checks, and the README's column tables all come from it."""

import dataclasses
from pathlib import Path

import pytest

from floatover_fmu.errors import ParameterError
from floatover_fmu.models.parameters import BY_NAME, PARAMETERS, replace_tables
from floatover_fmu.models.scenario import Scenario
from orchestrator.scenario.schema import COLUMNS, ScenarioError, read_scenarios

ROOT = Path(__file__).resolve().parents[2]


def test_readme_tables_are_the_parameter_table():
    """scenarios/README.md's column tables are what the table generates (run
    ``python -m floatover_fmu.models.parameters scenarios/README.md`` after a change)."""
    text = (ROOT / "scenarios" / "README.md").read_text(encoding="utf-8")
    assert replace_tables(text) == text
    for p in PARAMETERS:
        assert f"| `{p.name}` | {p.unit} |" in text, p.name


def test_scenario_fields_and_defaults_are_the_table():
    fields = {f.name: f for f in dataclasses.fields(Scenario)}
    assert set(fields) == {p.name for p in PARAMETERS} | {"components", "extra"}
    assert set(COLUMNS) == set(BY_NAME)
    for p in PARAMETERS:
        if p.name != "system":
            assert fields[p.name].default == p.default, p.name


@pytest.mark.parametrize(
    "column, value, message",
    [
        ("hs", -2.0, "hs=-2.0 must be >= 0 m"),
        ("tp", 0.0, "tp=0.0 must be > 0 s"),
        ("wave_height", 80.0, "wave_height=80.0 must be <= 50 m"),
        ("n_components", 2.5, "n_components=2.5 must be a whole number"),
        ("k_lmu", float("inf"), "k_lmu=inf must be finite"),
        ("sea", "choppy", "sea='choppy' is not one of regular, jonswap"),
        ("dofs", "six", "dofs='six' is not one of heave, heave_roll_pitch"),
        ("gamma", "abc", "gamma='abc' is not a number"),
    ],
)
def test_scenario_checks_its_fields_as_the_csv_does(tmp_path, column, value, message):
    """A Scenario built from Python refuses a bad value with the CSV's words and carries the
    column as a field; the same value in a CSV row gives the same expectation, with its
    row."""
    base = {"system": "one_body", "sea": "jonswap", "hs": 1.0, "tp": 10.0}
    with pytest.raises(ParameterError) as err:
        Scenario(**{**base, column: value})
    assert err.value.column == column
    assert str(err.value).startswith(message)
    csv = tmp_path / "s.csv"
    row = {"scenario_id": "a", **base, column: value}
    csv.write_text(",".join(row) + "\n" + ",".join(str(v) for v in row.values()) + "\n")
    with pytest.raises(ScenarioError) as err:
        read_scenarios(csv)
    expectation = message.split(" ", 1)[1] if " " in message else message
    assert f"column {column!r}" in str(err.value) and expectation in str(err.value)


def test_a_regular_heave_row_with_a_heading_the_database_lacks_is_refused(tmp_path):
    """One rule for wave_heading: a regular heave row at 90 deg (the heave database holds
    180 only) is refused as an irregular one is, naming the headings held; from Python the
    run refuses it with the column."""
    csv = tmp_path / "s.csv"
    csv.write_text(
        "scenario_id,system,wave_height,wave_period,wave_heading\n"
        "beam,one_body,1.5,10,90\nhead,one_body,1.5,10,180\n"
    )
    with pytest.raises(ScenarioError) as err:
        read_scenarios(csv)
    assert len(err.value.problems) == 1
    assert "scenario_id=beam), column 'wave_heading'" in err.value.problems[0]
    assert "holds the excitation at 180 deg only" in err.value.problems[0]
    from orchestrator.scenario.run import run_scenario

    with pytest.raises(ParameterError) as err:
        run_scenario(Scenario("one_body", wave_height=1.5, wave_period=10.0, wave_heading=90.0))
    assert err.value.column == "wave_heading"


@pytest.mark.parametrize(
    "cells, expected",
    [
        ({"tp": "abc"}, "column 'tp': 'abc' is not a number"),
        ({"tp": "314"}, "column 'tp': '314' must be <= 100 s"),
        ({"tp": "0"}, "column 'tp': '0' must be > 0 s"),
        ({"duration": "0"}, "column 'duration': '0' must be > 0 s"),
        ({"omega_min": "-1"}, "column 'omega_min': '-1' must be > 0 rad/s"),
        ({"omega_min": "abc"}, "column 'omega_min': 'abc' is not a number"),
        ({"hs": "abc"}, "column 'hs': 'abc' is not a number"),
    ],
)
def test_a_bad_cell_of_an_irregular_row_is_one_problem(tmp_path, cells, expected):
    """An invalid cell is reported once, as the cell's problem: the checks across columns
    (the duration against tp, a spectrum's required hs) read the valid cells only, so they
    neither fail on the text nor report the cell again as missing."""
    row = {"scenario_id": "r", "system": "one_body", "sea": "jonswap", "hs": "1.5", "tp": "12"}
    row.update(cells)
    csv = tmp_path / "s.csv"
    csv.write_text(",".join(row) + "\n" + ",".join(row.values()) + "\n")
    with pytest.raises(ScenarioError) as err:
        read_scenarios(csv)
    assert err.value.problems == [f"row 2 (scenario_id=r), {expected}"]

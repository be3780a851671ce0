"""Every variable of every kind of run file has CF attributes: a ``long_name`` that is not
its name, and ``units`` (a text variable has none); ``1`` only for a flag, a share or a
ratio, or a state without a physical unit, whose long name says so."""

import warnings

import pytest

from floatover_fmu.models.scenario import Scenario
from orchestrator.scenario.run import run_scenario

#: words a long name of a variable in units of 1 must hold: what kind of number it is
DIMENSIONLESS = ("flag", "share", "ratio", "fraction", "not a physical unit")

CASES = {
    "heave_two_body": dict(system="two_body", wave_height=1.5, wave_period=22, n_periods=3),
    "heave_roll_pitch": dict(
        system="two_body",
        dofs="heave_roll_pitch",
        wave_height=1.5,
        wave_period=10,
        wave_heading=135,
        n_periods=3,
    ),
    "six_dof": dict(
        system="one_body",
        dofs="six_dof",
        wave_height=1.5,
        wave_period=10,
        wave_heading=135,
        n_periods=3,
    ),
    "irregular": dict(
        system="one_body", sea="jonswap", hs=1.5, tp=12, n_components=20, duration=200
    ),
    "mating": dict(
        system="two_body",
        operation="mating",
        wave_height=1.0,
        wave_period=10,
        gap=0.1,
        jacking_rate=0.1,
        hold=50,
        end_clearance=0.1,
        lowering_duration=3600,
    ),
    "andreaus": dict(system="andreaus", force_amplitude=0.5, omega=1.0, n_periods=5),
}


def _check(ds):
    # the file's own attributes are the run's, not a variable's
    assert ds.attrs["Conventions"] == "CF-1.8" and "units" not in ds.attrs
    for name in ds.variables:
        attrs = ds[name].attrs
        assert attrs.get("long_name") and attrs["long_name"] != name, name
        if ds[name].dtype.kind in "US":
            assert "units" not in attrs, name
            continue
        assert attrs.get("units"), name
        if attrs["units"] == "1":
            assert any(w in attrs["long_name"] for w in DIMENSIONLESS), (name, attrs)


@pytest.mark.parametrize("case", sorted(CASES))
def test_every_variable_of_a_run_file_has_units_and_a_long_name(case, tmp_path):
    import xarray as xr

    sc = Scenario(scenario_id=case, **CASES[case])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rec, _ = run_scenario(sc)
    rec.to_netcdf(tmp_path / "run.nc", {"scenario_id": case})
    with xr.open_dataset(tmp_path / "run.nc") as ds:
        _check(ds)
        assert len(ds.variables) > 5


def test_a_coupled_run_file_has_units_and_long_names(tmp_path):
    import xarray as xr

    sc = Scenario("two_body", scenario_id="coupled", wave_height=1.5, wave_period=22, n_periods=3)
    rec, _ = run_scenario(sc, mode="coupled")
    rec.to_netcdf(tmp_path / "run.nc", {"scenario_id": "coupled"})
    with xr.open_dataset(tmp_path / "run.nc") as ds:
        _check(ds)

"""Irregular seas through the FMUs: the coupled run equals the monolithic one, and the
Barge realises the same sea in fmpy."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from floatover_fmu.models.assembly import radiation, sea_state
from floatover_fmu.models.reference import run_reference
from floatover_fmu.models.scenario import Scenario
from orchestrator.scenario.run import run_scenario

SEA = {"sea": "jonswap", "hs": 1.5, "tp": 12.0, "seed": 4, "duration": 1200.0, "transient": 100.0}


def _grazing(events, depth=1e-3):
    """Contacts shallower than ``depth`` [m] (the ones a coupled run may resolve apart)."""
    hits = events[events["kind"] == "penetration"]
    return hits[hits["peak_penetration"] < depth]


@pytest.mark.filterwarnings("ignore:sea=jonswap")
@pytest.mark.parametrize("system", ["one_body", "two_body"])
def test_coupled_equals_monolithic_in_irregular_seas(system):
    """1200 s of one JONSWAP realisation (200 components) at the default tolerance: the
    maximum LMU and DSU forces within 0.5 %, and the impact counts equal up to grazing
    contacts shallower than 1 mm."""
    row = {"scenario_id": system, "system": system, **SEA}
    mono, ms = run_scenario(row)
    coupled, cs = run_scenario(row, mode="coupled")
    assert ms["impact_count"] > 100
    assert cs["max_lmu_force"] == pytest.approx(ms["max_lmu_force"], rel=5e-3)
    if system == "two_body":
        assert cs["max_dsu_force"] == pytest.approx(ms["max_dsu_force"], rel=5e-3)
    difference = abs(cs["impact_count"] - ms["impact_count"])
    assert difference <= max(len(_grazing(mono.events)), len(_grazing(coupled.events)))
    assert cs["heave_std"] == pytest.approx(ms["heave_std"], rel=1e-3)
    # the Barge's own eta output is the realisation's elevation
    t = coupled.series.index.to_numpy()
    db, _ = radiation("barge")
    _, real = sea_state(db, Scenario.from_row(row))
    np.testing.assert_allclose(coupled.series["eta"], real.elevation(t), atol=1e-9)


@pytest.mark.filterwarnings("ignore:sea=jonswap")
def test_barge_fmu_realises_the_same_sea_in_fmpy(fmu_dir):
    """The Barge alone, its sea set by parameters (an Integer seed among them) in fmpy:
    its eta is the monolithic realisation's, and its heave the monolithic linear barge's
    (k_lmu = 0, the same mass) to 1e-6 of its range."""
    mass = 4.59e7 + 2.02e7
    res = simulate_fmu(
        str(fmu_dir / "Barge.fmu"),
        stop_time=600.0,
        step_size=0.1875,
        output_interval=0.1875,
        output=["z", "eta"],
        start_values={"sea": "jonswap", "hs": 1.5, "tp": 12.0, "seed": 4, "mass": mass},
    )
    sc = Scenario("one_body", k_lmu=0.0, **{**SEA, "duration": 600.0, "transient": 0.0})
    rec = run_reference(sc)
    z = np.interp(res["time"], rec.series.index, rec.series["z"])
    eta = rec.series["eta"].to_numpy()
    on_grid = np.isin(np.round(res["time"] / 0.1875), np.round(rec.series.index / 0.1875))
    np.testing.assert_allclose(res["eta"][on_grid], eta[: on_grid.sum()], atol=1e-9)
    np.testing.assert_allclose(res["z"], z, atol=1e-6 * np.ptp(z))

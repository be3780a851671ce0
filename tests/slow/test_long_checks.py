"""Long checks, left out of the default run (``python -m pytest -m slow`` runs them).

They extend the default coupled-against-monolithic checks to whole campaigns: every wave
period of the paper's Fig. 10 sweep with a long transient, the periodic Fig. 14/15 cases at
the default tolerance, and all of them, the undamped DSU included, at a tight coupling
tolerance, where the coupling error is far below the comparison's tolerance.
"""

from pathlib import Path

import numpy as np
import pytest

from orchestrator.scenario.run import run_scenario
from orchestrator.scenario.schema import read_scenarios

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def _both(row, tolerance):
    _, mono = run_scenario(row)
    _, co = run_scenario(row, mode="coupled", tolerance=tolerance)
    return mono, co


@pytest.mark.parametrize(
    "row",
    read_scenarios(ROOT / "scenarios" / "fig10_one_body_period_sweep.csv"),
    ids=lambda r: r["scenario_id"],
)
def test_fig10_sweep_coupled_equals_monolithic(row):
    """Every Fig. 10 wave period with 800 transient and 40 analysed periods, at the default
    tolerance: the coupled label is the monolithic one, with a margin of 10 or more (the
    classifier's 1e-3 over the coupled Poincare points' mismatch), the peak LMU force within
    0.5 % and every penetration instant within 1e-3 T. At T = 25 s the orbit is close to a
    period doubling (a Floquet multiplier near -0.93): the contact tolerance keeps it P1."""
    row = {**row, "transient_periods": 800, "n_periods": 40}
    rm, mono = run_scenario(row)
    rc, co = run_scenario(row, mode="coupled")
    assert co["motion"] == mono["motion"]
    assert co["label_margin"] >= 10
    assert co["max_lmu_force"] == pytest.approx(mono["max_lmu_force"], rel=5e-3)
    tm = rm.events["t"][rm.events["kind"] == "penetration"].to_numpy()
    tc = rc.events["t"][rc.events["kind"] == "penetration"].to_numpy()
    assert len(tm) == len(tc) > 0
    assert np.max(np.abs(tm - tc)) < 1e-3 * row["wave_period"]


@pytest.mark.parametrize(
    "sid", ["fig14", "fig15_soft_dsu", "fig15_stiff_lmu", "fig15_no_dsu_damping"]
)
def test_fig14_15_at_the_default_tolerance(sid):
    """The Fig. 14/15 cases as shipped, at the default tolerance: labels equal, peak LMU
    and DSU forces within 0.5 %. The undamped DSU case is non-periodic and its mode neutral:
    the runner takes it at 1e-5 (``orchestrator.scenario.cosim.coupling_tolerance``). The stiff-LMU
    label is within 10x of the coupling error at 1e-3 (label margin 7.4), so the runner
    confirms it at 1e-5 (``orchestrator.scenario.run.run_scenario``: margin 3e5)."""
    rows = read_scenarios(ROOT / "scenarios" / "fig14_15_two_body.csv")
    row = next(r for r in rows if r["scenario_id"] == sid)
    mono, co = _both(row, 1e-3)
    assert co["motion"] == mono["motion"]
    for key in ("max_lmu_force", "max_dsu_force"):
        assert co[key] == pytest.approx(mono[key], rel=5e-3), key


@pytest.mark.parametrize(
    "sid", ["fig14", "fig15_soft_dsu", "fig15_stiff_lmu", "fig15_no_dsu_damping"]
)
def test_fig14_15_at_a_tight_tolerance(sid):
    """At a coupling tolerance of 1e-5 every Fig. 14/15 case, the undamped DSU included,
    agrees with the exact solver: labels equal, peak LMU and DSU forces within 0.2 %."""
    rows = read_scenarios(ROOT / "scenarios" / "fig14_15_two_body.csv")
    row = next(r for r in rows if r["scenario_id"] == sid)
    mono, co = _both(row, 1e-5)
    assert co["motion"] == mono["motion"]
    for key in ("max_lmu_force", "max_dsu_force"):
        assert co[key] == pytest.approx(mono[key], rel=2e-3), key

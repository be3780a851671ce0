"""Long checks, left out of the default run (``python -m pytest -m slow`` runs them).

They extend the default coupled-against-monolithic checks to whole campaigns: every wave
period of the paper's Fig. 10 sweep as shipped, and the Fig. 15 variants at a tight
coupling tolerance, where the coupling error is far below the comparison's tolerance.
"""

from pathlib import Path

import pytest

from orchestrator.run import run_scenario
from orchestrator.scenarios import read_scenarios

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def _both(row, tolerance):
    _, mono = run_scenario(row)
    _, co = run_scenario(row, mode="coupled", tolerance=tolerance)
    return mono, co


# At T = 25 s the coupled Poincare points alternate between two values from one wave period
# to the next (1e-3 of their range apart), so the period-1 orbit is labelled P2-I8 where the
# exact solver gives P1-I4. A known defect of the master at the default tolerance: strict,
# so the test fails once it is fixed and the mark must go.
KNOWN = {"T25": "coupled Poincare points alternate period to period: P2-I8 for P1-I4"}


@pytest.mark.parametrize(
    "row",
    [
        pytest.param(r, marks=pytest.mark.xfail(reason=KNOWN[r["scenario_id"]], strict=True))
        if r["scenario_id"] in KNOWN
        else r
        for r in read_scenarios(ROOT / "scenarios" / "fig10_one_body_period_sweep.csv")
    ],
    ids=lambda r: r["scenario_id"],
)
def test_fig10_sweep_coupled_equals_monolithic(row):
    """The shipped Fig. 10 campaign (200 transient and 30 analysed periods): the coupled
    label is the monolithic one and the peak LMU force agrees within 0.5 % (the coupling
    error at the default tolerance is ~1e-3 per step on the signals' nominal size)."""
    mono, co = _both(row, 1e-3)
    assert co["motion"] == mono["motion"]
    assert co["max_lmu_force"] == pytest.approx(mono["max_lmu_force"], rel=5e-3)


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

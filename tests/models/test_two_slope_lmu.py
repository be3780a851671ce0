"""A contact law of another shape, added in this one file: an LMU whose elastomer stiffens
past a knee (a second slope), run monolithic and co-simulated with nothing else changed.

The law is written as what every system already solves: compression-only linear springs
at the leg, each on its own switching surface (:class:`~floatover_fmu.models.rigid.Leg`).
A second slope ``k2`` past a depth ``d`` is the first slope's leg plus a second leg at the
same point whose gap is ``gap + d`` and whose stiffness is ``k2 - k1``:

    F(delta) = k1 delta                    for 0 < delta <= d,
             = k1 delta + (k2 - k1)(delta - d) = k1 d + k2 (delta - d)   beyond,

with ``delta`` the penetration below the LMU's top. The legs file of the scenario carries
both rows per leg, so the exact solver (a mode per set of closed surfaces) and the
co-simulation (one LMUContact unit per surface) run the law as they run any layout.
"""

import csv

import numpy as np
import pytest

from floatover_fmu.models.defaults import LEGS, TABLE1
from floatover_fmu.models.scenario import Scenario
from orchestrator.scenario.coupled import run_coupled
from orchestrator.scenario.results import summarize
from orchestrator.scenario.run import run_scenario

#: the knee's depth [m] and the second slope over the first
KNEE, STIFFENING = 0.01, 3.0


def two_slope_rows(legs=LEGS, gap=TABLE1["gap"], knee=KNEE, stiffening=STIFFENING):
    """A legs file's rows (``name, x, y, gap, k_lmu, b_lmu``) of the two-slope LMU at each
    leg: the first slope's row, and the knee's at the same point."""
    rows = []
    for name, x, y, _, k, b in legs:
        rows.append((name, x, y, gap, k, b))
        rows.append((f"{name}_knee", x, y, gap + knee, (stiffening - 1.0) * k, 0.0))
    return rows


def two_slope_force(depth, k1, knee=KNEE, stiffening=STIFFENING):
    """The law itself, written out: the elastic force [N] at a penetration ``depth`` [m]."""
    depth = np.maximum(depth, 0.0)
    return np.where(depth <= knee, k1 * depth, k1 * knee + stiffening * k1 * (depth - knee))


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    path = tmp_path_factory.mktemp("two_slope") / "legs.csv"
    with open(path, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(("name", "x", "y", "gap", "k_lmu", "b_lmu"))
        out.writerows(two_slope_rows())
    return Scenario(
        "one_body",
        dofs="heave_roll_pitch",
        legs_file=str(path),
        wave_height=1.5,
        wave_period=10.0,
        wave_heading=180.0,
        n_periods=10,
        transient_periods=40,
        scenario_id="two_slope",
    )


def test_the_exact_solution_follows_the_two_slope_law(scenario):
    """At every recorded sample, the force of each leg's two surfaces together equals the
    two-slope law of the leg's penetration (to 1e-9 of the largest force: the record's
    round-off), and the knee is passed (the second slope acts) at each of the four legs."""
    mono, _ = run_scenario(scenario)
    series = mono.series
    for name, _, _, _, k1, _ in LEGS:
        depth = series[f"penetration_{name}"].to_numpy()
        total = (series[f"lmu_force_{name}"] + series[f"lmu_force_{name}_knee"]).to_numpy()
        law = two_slope_force(depth, k1)
        assert np.max(np.abs(total - law)) <= 1e-9 * np.max(np.abs(law))
        assert depth.max() > 1.5 * KNEE, name  # well past the knee


def test_the_two_slope_law_coupled_equals_monolithic(scenario, fmu_dir):
    """The same law co-simulated, one LMUContact unit per surface (eight units): the same
    label, and per-surface impact counts and peak forces within 0.5 % of the exact
    solution's (the acceptance of the coupled-equals-monolithic checks, per leg)."""
    mono, sm = run_scenario(scenario)
    co = run_coupled(scenario, directory=fmu_dir)
    sc = summarize(co, scenario.scenario_id)
    assert sc["motion"] == sm["motion"]
    assert len(sm["lmu"]) == 8
    for a, b in zip(sc["lmu"], sm["lmu"], strict=True):
        assert a["name"] == b["name"] and a["impact_count"] == b["impact_count"] > 0
        assert a["max_force"] == pytest.approx(b["max_force"], rel=5e-3)

"""The period-m impact-n classifier: periods 1 to 64 from synthetic Poincare sequences,
what a short record can test, unsettled motions, and the Andreaus sub-harmonic."""

import numpy as np
import pandas as pd
import pytest

from orchestrator.scenario.motion import classify
from orchestrator.scenario.run import run_scenario

NO_EVENTS = pd.DataFrame({"t": [], "kind": [], "z": [], "v": []})


def _sequence(points, period=1.0):
    """A record whose Poincare points at phase 0.75 are ``points`` (grid of T/4)."""
    n = len(points)
    t = np.arange(4 * n + 1) * period / 4
    z = np.zeros(t.size)
    v = np.zeros(t.size)
    z[3::4], v[3::4] = points[:, 0], points[:, 1]
    return pd.DataFrame({"z_impact": z, "v_impact": v}, index=pd.Index(t, name="t"))


@pytest.mark.parametrize("m", range(1, 65))
def test_every_period_up_to_64_is_found(m):
    rng = np.random.default_rng(m)
    cycle = rng.uniform(-1, 1, size=(m, 2))
    points = np.tile(cycle, (200 // m + 1, 1))[:200] + rng.normal(0, 1e-6, (200, 2))
    motion = classify(_sequence(points), NO_EVENTS, 1.0)
    assert motion.period_m == m and motion.label == "non-impacting"
    assert motion.max_tested == 64


def test_a_short_record_says_what_it_tested():
    rng = np.random.default_rng(0)
    points = rng.uniform(-1, 1, size=(60, 2))  # no period: 60 points test up to m = 20
    motion = classify(_sequence(points), NO_EVENTS, 1.0)
    assert motion.label == "non-periodic" and motion.max_tested == 20
    assert "periods up to 20 were tested" in motion.hint and "192" in motion.hint


def test_non_periodic_with_a_negative_exponent_is_unsettled():
    rng = np.random.default_rng(1)
    points = rng.uniform(-1, 1, size=(200, 2))
    assert classify(_sequence(points), NO_EVENTS, 1.0, lyapunov=0.4).label == "non-periodic"
    motion = classify(_sequence(points), NO_EVENTS, 1.0, lyapunov=-0.03)
    assert motion.label == "unsettled" and "record longer" in motion.hint


ROW = {
    "scenario_id": "w2.211",
    "system": "andreaus",
    "force_amplitude": 1.4881,
    "omega": 2.211,
    "n_periods": 200,
}


def test_andreaus_sub_harmonic_at_2_211():
    """From rest at omega = 2.211 the oscillator settles on a period-32 orbit with 16
    impacts per cycle once 150 or more periods of transient are discarded (the shipped
    scenario discards 12000); its Poincare points then repeat to 4e-4 (150), 4e-9 (700).
    With 100 the orbit is not reached: non-periodic, with a positive exponent estimate."""
    _, settled = run_scenario({**ROW, "transient_periods": 700})
    assert settled["motion"] == "P32-I16" and settled["poincare_mismatch"] < 1e-8
    _, early = run_scenario({**ROW, "transient_periods": 150})
    assert early["motion"] == "P32-I16" and early["poincare_mismatch"] < 1e-3
    _, short = run_scenario({**ROW, "transient_periods": 100})
    assert short["motion"] == "non-periodic"


def test_refined_max_is_exact_for_a_parabola_late_in_a_record():
    """refined_max recovers a parabola's vertex from three samples around it to 1e-13
    relative, at t = 1,000 s as at t = 1 s: it fits in the time from the middle sample (in
    absolute time the t^2 terms cancel: 9e-10 of this peak was lost at t = 1,000 s with
    dt = 0.05 s; double precision leaves 1e-13 here)."""
    from orchestrator.scenario.results import refined_max

    for t_peak in (1.0, 1000.0):
        t = t_peak + np.arange(-3, 4) * 0.05 + 0.013  # the vertex between samples
        y = 2.13e8 - 4.0e9 * (t - t_peak) ** 2
        assert refined_max(t, y) == pytest.approx(2.13e8, rel=1e-13)

"""The numbers of every shipped scenario stay what they were when the fixture was recorded
(``tests/fixtures/reference_numbers.json``, with its commit; made by
``tests/fixtures/make_reference_numbers.py``).

Tolerances: a periodic monolithic run keeps its label and its peaks and impact times to
1e-9 relative on the platform that recorded the fixture (a periodic attractor does not
amplify round-off, and the exact solver's arithmetic is deterministic there), and to 1e-7
on another (numpy's SIMD exp, sin and cos and OpenBLAS's kernels round differently per
CPU: between the fixture's machine and an AMD EPYC one, with AVX2 and OpenBLAS's Haswell
kernels, the 121 rows kept their labels and differed by at most 1.8e-8; 1e-7 leaves five
times that); a non-periodic one (the chaotic Andreaus case, Fig. 15 with
mu = 0) keeps its label and its peaks over the record to 1 % (round-off grows there, the
statistics do not move); a coupled run keeps its label and its peaks to 0.05 %, well under
its coupling error at the default tolerance.
"""

import json
import sys
from pathlib import Path

import pytest

from orchestrator.cli import _run_row
from orchestrator.scenario.schema import read_scenarios

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = json.loads((ROOT / "tests" / "fixtures" / "reference_numbers.json").read_text())
sys.path.insert(0, str(ROOT / "tests" / "fixtures"))
from make_reference_numbers import platform_fingerprint  # noqa: E402

#: periodic rows' relative tolerance: this platform's own numbers, or another's
PERIODIC = 1e-9 if REFERENCE.get("platform") == platform_fingerprint() else 1e-7
PEAKS = ("max_lmu_force", "max_dsu_force", "max_penetration")


def _compare(got, want, rel, times=True):
    assert got["motion"] == want["motion"]
    for key in PEAKS:
        if want[key] is None:
            assert got[key] is None, key
        else:
            assert got[key] == pytest.approx(want[key], rel=rel, abs=1e-12), key
    if times:
        assert len(got["impact_times"]) == len(want["impact_times"])
        assert got["impact_times"] == pytest.approx(want["impact_times"], rel=rel, abs=1e-12)


def _numbers(rec, summary):
    ev = rec.events
    times = ev["t"][ev["kind"] == "penetration"].to_numpy()[:10]
    return {**{k: summary[k] for k in ("motion", *PEAKS)}, "impact_times": list(times)}


@pytest.mark.parametrize("csv", sorted(REFERENCE["monolithic"]))
def test_monolithic_numbers_are_kept(csv):
    for row in read_scenarios(ROOT / "scenarios" / csv):
        want = REFERENCE["monolithic"][csv][row["scenario_id"]]
        got = _numbers(*_run_row(row))
        periodic = want["motion"] != "non-periodic"
        _compare(got, want, PERIODIC if periodic else 0.01, times=periodic)


@pytest.mark.slow  # 50-80 s: tests/orchestrator/test_coupled.py runs the same rows against
# the monolithic solver (0.5 %) in the default run; this holds them to 5e-4 of the fixture
def test_coupled_numbers_are_kept():
    for row in read_scenarios(ROOT / "scenarios" / "coupled_checks.csv"):
        want = REFERENCE["coupled"][row["scenario_id"]]
        got = _numbers(*_run_row(row, mode="coupled"))
        _compare(got, want, 5e-4, times=False)
        assert len(got["impact_times"]) == len(want["impact_times"])

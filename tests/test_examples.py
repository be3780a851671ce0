"""The example programs of examples/ run as a user runs them, in a fresh process: their
printed results are the physics they claim."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(name, tmp_path):
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_one_scenario_runs_both_modes_and_plots(tmp_path):
    """The co-simulation equals the exact solver on the Fig. 14 case: the same label, the
    peaks within 0.5 % (the bound of the coupled-against-monolithic tests)."""
    result = _run("one_scenario.py", tmp_path)
    assert result["motion"] == result["motion_coupled"] == "P1-I3"
    assert result["max_lmu_force_difference"] < 5e-3
    assert result["max_dsu_force_difference"] < 5e-3
    assert (tmp_path / "out" / "two_body_T22.nc").stat().st_size > 0
    assert (tmp_path / "out" / "two_body_T22.png").stat().st_size > 10_000


def test_small_study_runs_a_batch_statistics_and_reports(tmp_path):
    """The sweep's peaks grow with the period below the heave resonance, as Fig. 10's; the
    most probable maximum over 3 hours exceeds the mean one-hour maximum of the seeds."""
    import pandas as pd

    result = _run("small_study.py", tmp_path)
    forces = [result["max_lmu_force"][k] for k in ("T08", "T10", "T12")]
    assert forces == sorted(forces) and forces[0] > 0
    summary = pd.read_csv(tmp_path / "out" / "sea" / "summary.csv")
    assert result["sea_lmu_force_mpm_3h"] > summary["max_lmu_force"].mean()
    assert result["sea_lmu_force_mpm_3h"] == pytest.approx(
        pd.read_csv(tmp_path / "out" / "sea" / "stats.csv")["lmu_force_mpm"].iloc[0], rel=1e-12
    )
    for report in result["reports"]:
        assert Path(report).stat().st_size > 10_000

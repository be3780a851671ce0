"""The worked example of docs/hydrodynamics.md, run as written: a box barge from an STL to a
batch run (about a minute: 51 BEM solves)."""

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("capytaine")
pytest.importorskip("meshio")

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow

COMMANDS = [
    "floatover hydro make examples/hulls/box_barge.stl --out box_barge.nc --omega 0.05:2.5:0.05",
    "floatover hydro fit box_barge.nc",
    "floatover batch examples/hulls/box_barge_scenarios.csv --out results/box_barge",
]


def test_the_documented_commands(tmp_path):
    doc = (ROOT / "docs" / "hydrodynamics.md").read_text()
    for command in COMMANDS:
        assert command in doc, command
    shutil.copytree(ROOT / "examples" / "hulls", tmp_path / "examples" / "hulls")
    floatover = str(Path(sys.executable).with_name("floatover"))
    out = []
    for command in COMMANDS:
        args = [floatover, *command.split()[1:]]
        run = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr
        out.append(run)
    made = out[0].stdout
    assert "Heave at 50 frequencies and 1 heading(s) (51 solved, A(inf) included)" in made
    assert "552 wetted panels, displacement 2.3616e+07 kg, recommended cut-off 1.19 rad/s" in made
    # the fit meets its targets at the recommended cut-off (no warning) with order 6
    assert "warning" not in out[1].stderr and "order 6, cut-off 1.19" in out[1].stdout
    with open(tmp_path / "results" / "box_barge" / "summary.csv", newline="") as f:
        labels = {r["scenario_id"]: r["motion"] for r in csv.DictReader(f)}
    assert labels == {
        "box_T06": "P1-I1",
        "box_T08": "P1-I1",
        "box_T10": "P1-I1",
        "box_T12": "P1-I2",
        "box_T14": "P1-I2",
    }
    assert (tmp_path / "results" / "box_barge" / "bifurcation_wave_period.png").exists()

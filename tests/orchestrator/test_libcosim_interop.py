"""The shipped two-body SSP system runs in OSP libcosim, and differs as a fixed-step master must."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "libcosim_two_body.py"


def test_libcosim_runs_the_ssd_and_floatover_is_closer(fmu_dir, monkeypatch):
    """libcosim loads fmus/two_body.ssd and runs it at a fixed 5 ms step with held inputs.
    Held inputs through a 4e9 N/m spring are first order in the step and its contact
    switches land up to a step late, so after 30 s (two impacts) its barge heave is off the
    exact solution by a few per cent of the amplitude (measured 10 %), while floatover's
    event-locating master at tolerance 1e-5 is within 0.5 %; the test asserts the latter
    bound and that libcosim is the less accurate of the two."""
    pytest.importorskip("libcosimpy")
    monkeypatch.setenv("FLOATOVER_FMU_DIR", str(fmu_dir))
    proc = subprocess.run(
        [sys.executable, str(EXAMPLE), "--step", "0.005", "--stop", "30"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout[proc.stdout.index("{") :])
    assert out["floatover_error_rel_amplitude"] < 5e-3
    assert out["libcosim_error_rel_amplitude"] > out["floatover_error_rel_amplitude"]

"""fmus/README.md, "Write your own unit": the guide's deck, taken from the page, built with
pythonfmu's command line as the guide says, swapped into the two-body system and run with
``floatover cosim`` against the shipped Deck."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[2]

#: the guide's connectors of its deck
CONNECTORS = [
    ("z_barge", "input"),
    ("v_barge", "input"),
    ("F_dsu", "output"),
    ("gap_indicator", "output"),
    ("gap_rate", "output"),
]


def _guide_code() -> str:
    text = (ROOT / "fmus" / "README.md").read_text()
    section = text.split("### Write your own unit", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def _cosim(ssd, out):
    done = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "cosim", str(ssd), "--stop-time", "200"]
        + ["--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    steps = int(re.search(r"(\d+) steps accepted", done.stdout + done.stderr).group(1))
    return pd.read_csv(out, index_col="t"), steps, done.stderr


def _swapped_in(folder, source, model, fmu_dir):
    """A vendor's pythonfmu deck (``folder/source``) built with pythonfmu's command line and
    validated by fmpy, and the two-body system with the shipped Deck and with it in the
    Deck's place: the paths of both ``.ssd`` files."""
    from orchestrator.master.system import write_ssd
    from orchestrator.scenario.coupled import system_definition

    pythonfmu = Path(sys.executable).with_name("pythonfmu")
    subprocess.run(
        [str(pythonfmu), "build", "-f", source, "--handle-state"],
        cwd=folder,
        check=True,
        capture_output=True,
    )
    assert validate_fmu(str(folder / f"{model}.fmu")) == []
    for name in ("Barge.fmu", "Deck.fmu"):
        shutil.copy(fmu_dir / name, folder / name)
    comps, conns = system_definition("two_body")
    ours = write_ssd(folder / "ours.ssd", "two_body", comps, conns)
    comps = [
        ("Deck", f"{model}.fmu", CONNECTORS, {}) if n == "Deck" else (n, src, io, p)
        for n, src, io, p in comps
    ]
    conns = [
        ("Barge", "z", "Deck", "z_barge"),
        ("Barge", "v", "Deck", "v_barge"),
        ("Deck", "F_dsu", "Barge", "F_deck"),
    ]
    return ours, write_ssd(folder / "vendor.ssd", "vendor", comps, conns)


def test_the_guides_deck_runs_in_place_of_the_shipped_one(fmu_dir, tmp_path):
    """The guide's deck (pythonfmu, no floatover code) validates, runs in two_body.ssd in
    place of the Deck by editing the .ssd alone, and over 200 s at the master's default
    tolerance follows the shipped Deck within 1 % of the barge's heave and of the DSU force
    (the issue's bound; the guide's table: 0.019 % and 0.095 %), in at most 5 times its
    steps (measured 1.9)."""

    (tmp_path / "vendor_deck.py").write_text(_guide_code())
    ours, vendor = _swapped_in(tmp_path, "vendor_deck.py", "VendorDeck", fmu_dir)
    a, steps_a, said_a = _cosim(ours, tmp_path / "ours.csv")
    b, steps_b, said_b = _cosim(vendor, tmp_path / "vendor.csv")
    # pythonfmu declares no output dependencies: the master says once what that costs
    assert "unit 'Deck' declares no dependencies for its outputs F_dsu" in said_b
    assert "declares no dependencies" not in said_a
    assert np.array_equal(a.index, b.index)
    for column in ("Barge.z", "Deck.F_dsu"):
        x, y = a[column].to_numpy(), b[column].to_numpy()
        assert np.max(np.abs(x - y)) < 1e-2 * np.max(np.abs(x)), column
    assert steps_b <= 5 * steps_a
    assert (b["Deck.gap_indicator"] < 0).any()  # the LMU closed: events were located


def _run(ssd, stop):
    """A system run with the default event master: its record every 0.1 s, each accepted
    step's end, and which units' outputs lag their held inputs."""
    from orchestrator.master.algorithm import EventLocatingAlgorithm
    from orchestrator.master.execution import Execution
    from orchestrator.master.observers import StepRecorder, TimeSeriesRecorder
    from orchestrator.master.system import read_system
    from orchestrator.scenario.cosim import floatover_fmus

    system = read_system(ssd, fmus=floatover_fmus)
    algorithm = EventLocatingAlgorithm(max_step=0.1)
    series, steps = TimeSeriesRecorder(), StepRecorder([("Barge", "z")])
    with Execution(system, algorithm, [series, steps]) as ex:
        ex.simulate_until(stop, 0.1)
        lagging = dict(ex.coupling.lagging)
    return series.frame(), np.diff(steps.frame().index.to_numpy()), lagging, algorithm.min_ns


def test_a_deck_written_the_fmi_default_way_runs_at_normal_steps(fmu_dir, tmp_path):
    """A vendor's deck as pythonfmu writes a unit by default (tests/fmus/vendor/held_deck.py:
    inputs held over each step, the force computed in ``do_step`` from the held values,
    no rate inputs, no dependencies declared) in place of the shipped Deck: over 200 s at
    the master's default tolerance it never sits at the minimum step, stays within 1 % of
    the shipped Deck's run in barge heave and DSU force (measured 0.15 % and 0.79 %), in
    at most 5 times its steps (measured 2.0), and the master finds that its outputs lag its
    inputs. Before the master held each sub-step's mean and probed lagging outputs, this
    unit fell to the 1 us minimum step (406,375 steps for 1 s)."""

    shutil.copy(ROOT / "tests" / "fmus" / "vendor" / "held_deck.py", tmp_path / "held_deck.py")
    ours, vendor = _swapped_in(tmp_path, "held_deck.py", "HeldDeck", fmu_dir)
    a, steps_a, lag_a, _ = _run(ours, 200.0)
    b, steps_b, lag_b, min_ns = _run(vendor, 200.0)
    assert lag_b == {"Deck": True} and lag_a == {}
    assert np.array_equal(a.index, b.index)
    for column in ("Barge.z", "Deck.F_dsu"):
        x, y = a[column].to_numpy(), b[column].to_numpy()
        assert np.max(np.abs(x - y)) < 1e-2 * np.max(np.abs(x)), column
    assert len(steps_b) <= 5 * len(steps_a)
    # never at the minimum step: a located event's step may be short, not 1 us
    assert steps_b.min() > 10 * min_ns * 1e-9
    assert (b["Deck.gap_indicator"] < 0).any()  # the LMU closed: events were located

"""The orchestrator against the monolithic reference, and its transactional guarantees."""

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from floatover_fmu.models.reference import run_reference
from orchestrator.master.algorithm import DEFAULT_TOLERANCE, EventLocatingAlgorithm, _crossed
from orchestrator.master.execution import Execution
from orchestrator.master.observers import EventRecorder, TimeSeriesRecorder
from orchestrator.master.system import read_ssd
from orchestrator.scenario.coupled import (
    run_coupled,
    scenario_parameters,
    system_definition,
    system_files,
    write_systems,
)
from orchestrator.scenario.results import summarize
from orchestrator.scenario.schema import find, read_scenarios

CHECKS = "scenarios/coupled_checks.csv"


@pytest.fixture(scope="module")
def systems(fmu_dir):
    return system_files(fmu_dir)


def _compare(sid, fmu_dir, tolerance=DEFAULT_TOLERANCE):
    row = find(read_scenarios(CHECKS), sid)
    mono = run_reference(row, steps_per_period=512)
    co = run_coupled(row, tolerance=tolerance, directory=fmu_dir)
    return row, mono, co, summarize(mono, sid), summarize(co, sid)


def _check(row, mono, co, sm, sc):
    assert sc["motion"] == sm["motion"]
    assert sc["max_lmu_force"] == pytest.approx(sm["max_lmu_force"], rel=5e-3)
    if sm["max_dsu_force"] is not None:
        assert sc["max_dsu_force"] == pytest.approx(sm["max_dsu_force"], rel=5e-3)
    t_mono = mono.events["t"][mono.events["kind"] == "penetration"].to_numpy()
    t_co = co.events["t"][co.events["kind"] == "penetration"].to_numpy()
    assert len(t_co) == len(t_mono) > 0
    assert np.max(np.abs(t_co - t_mono)) < 1e-3 * row["wave_period"]


@pytest.mark.parametrize("sid", ["one_T5", "one_T13", "one_T22", "two_T22", "two_T22_mooring"])
def test_coupled_equals_monolithic(sid, fmu_dir):
    """The issue's acceptance at the default coupling tolerance (1e-3): the same motion
    label, peak LMU and DSU forces within 0.5 % (the monolithic LMU peaks are exact per
    contact and its DSU peak a parabola-refined sample at T/512; the coupled peaks are
    parabola-refined over every accepted step), penetration instants within 1e-3 of the
    wave period. The mooring case is the two-body system with a third unit, against the
    monolithic model with the same linear mooring spring."""
    _check(*_compare(sid, fmu_dir))


@pytest.mark.parametrize(
    ("sid", "tolerance"),
    [
        ("two_T22_soft_dsu", DEFAULT_TOLERANCE),
        ("two_T22_stiff_lmu", DEFAULT_TOLERANCE),
        ("two_T22_no_dsu_damping", DEFAULT_TOLERANCE),
    ],
)
def test_coupled_equals_monolithic_fig15(sid, tolerance):
    """The three Fig. 15 variants at the default tolerance, as the runner gives them. With
    mu = 0 the DSU mode (~14.6 rad/s) is undamped: a coupling error in its phase is never
    damped out but carried to every later impact, so the runner tightens the tolerance to
    1e-5 by itself (at 1e-3 the DSU peak of this short run differs by 1 %). The stiff-LMU
    case lies near a bifurcation: at 1e-3 its Poincare points repeat to only ~1e-3 of their
    range (label margin 0.87), so the runner confirms its label at CONFIRM_FACTOR times the
    tolerance, where the points repeat to 1e-9 (margin 3.6e6)."""
    import warnings

    from orchestrator.scenario.run import CONFIRM_FACTOR, CONFIRM_FLOOR, run_scenario

    row = find(read_scenarios(CHECKS), sid)
    mono = run_reference(row, steps_per_period=512)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the marginal label, said once
        co, sc = run_scenario(row, mode="coupled", tolerance=tolerance)
    expected = 1e-5 if sid == "two_T22_no_dsu_damping" else tolerance
    if "confirmed" in sc:
        assert sc["confirmed"]["tolerance"] == expected
        assert 0.1 < sc["confirmed"]["label_margin"] < 10
        expected = max(expected * CONFIRM_FACTOR, CONFIRM_FLOOR)
    assert co.meta["tolerance"] == pytest.approx(expected, rel=1e-12)
    _check(row, mono, co, summarize(mono, sid), sc)


def test_convergence_to_monolithic(fmu_dir):
    """One body, T = 22 s: shrinking the coupling tolerance 100x shrinks the heave error
    against the exact solution at least 10x (the scheme is second order, so about 100x is
    expected), down to 1e-5 of the heave amplitude."""
    row = {
        "scenario_id": "conv",
        "system": "one_body",
        "wave_period": 22.0,
        "wave_height": 1.5,
        "n_periods": 2,
        "transient_periods": 0,
    }
    mono = run_reference(row, steps_per_period=128)
    errors = []
    for tol in (1e-3, 1e-5):
        co = run_coupled(row, tolerance=tol, directory=fmu_dir)
        ref = mono.series["z"].reindex(co.series.index)
        errors.append(np.max(np.abs(co.series["z"] - ref)) / np.max(np.abs(ref)))
    assert errors[0] / errors[1] >= 10
    assert errors[1] <= 1e-5


def _run(system, params, algorithm, stop):
    rec, ev = TimeSeriesRecorder(), EventRecorder()
    with Execution(
        system,
        algorithm,
        [rec, ev],
        parameters=params,
        nominal={("Barge", "z"): 0.011, ("Barge", "v"): 0.003, ("Deck", "F_dsu"): 4.3e7},
    ) as ex:
        ex.simulate_until(stop, 22.0 / 128)
    return rec.frame(), ev.frame()


class Replay(EventLocatingAlgorithm):
    """Takes a given list of steps directly: no error control, no event location, no
    rejection (a crossing at the end of a step is an event, as in the run replayed)."""

    def __init__(self, steps, **kw):
        super().__init__(**kw)
        self.plan = list(steps)

    def step(self, limit_ns):
        start, h_ns = self.plan.pop(0)
        assert start == self.t_ns
        states = self._save()
        try:
            u1, pred = self._try(states, h_ns)
            gap = self.c.gap_values()
            crossed = _crossed(gap, self.gap)
            events = self._events(crossed, gap, h_ns) if crossed else []
            self._accept(h_ns, u1, gap, self._error(u1, pred, h_ns), events)
        finally:
            self._free(states)
        return events


def test_rejected_steps_leave_no_trace(systems):
    """Two bodies through the first impacts: the run with its rejected trial steps (error
    and event rejections) and a replay that takes the accepted steps directly give
    bit-identical recordings, and the recording holds one row per recording time."""
    row = {"system": "two_body", "wave_period": 22.0, "wave_height": 1.5}
    name, params = scenario_parameters(row)
    system = read_ssd(systems[name])
    kw = dict(tolerance=1e-4, max_step=22 / 16, min_step=1e-7, initial_step=0.022)
    first = EventLocatingAlgorithm(**kw)
    frame_a, events_a = _run(system, params, first, 16.0)
    assert first.stats.rejected_event > 0 and first.stats.rejected_error > 0
    assert len(events_a) >= 2
    frame_b, events_b = _run(system, params, Replay(first.stats.steps, **kw), 16.0)
    pd.testing.assert_frame_equal(frame_a, frame_b, check_exact=True)
    pd.testing.assert_frame_equal(events_a, events_b, check_exact=True)
    expected = np.r_[np.arange(94) * (22 / 128), 16.0]  # the grid k T/128, then the stop time
    np.testing.assert_array_equal(frame_a.index.to_numpy(), expected)


def test_unit_error_names_unit_time_and_step(tmp_path, fmu_dir):
    """A unit raising at t = 3 s stops the run with an error naming the unit, the time and
    the step; `floatover cosim` exits 1."""
    from pythonfmu import FmuBuilder

    from orchestrator.master.system import write_ssd

    FmuBuilder.build_FMU(
        __file__.replace("test_coupled.py", "faulty_mooring.py"),
        dest=tmp_path / "FaultyMooring.fmu",
        canGetAndSetFMUstate=True,
    )
    for fmu in ("Barge.fmu", "Deck.fmu"):
        (tmp_path / fmu).write_bytes((fmu_dir / fmu).read_bytes())
    comps, conns = system_definition("two_body_mooring")
    comps = [(n, "FaultyMooring.fmu" if n == "Mooring" else src, io, p) for n, src, io, p in comps]
    ssd = write_ssd(tmp_path / "faulty.ssd", "faulty", comps, conns)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "orchestrator.cli",
            "cosim",
            str(ssd),
            "--stop-time",
            "10",
            "--quiet",
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 1, proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    assert "unit 'Mooring': fmi2DoStep failed at t = " in line and "(step " in line
    t = float(line.split("t = ")[1].split(" s")[0])
    assert 2.0 < t <= 3.0 and "Traceback" not in proc.stderr


def test_shipped_system_files_are_current(tmp_path):
    """fmus/*.ssd in the repository are what write_systems() produces."""
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2] / "fmus"
    for name, path in write_systems(tmp_path).items():
        assert (repo / f"{name}.ssd").read_text() == path.read_text(), name


def test_events_are_recorded_with_direction(systems):
    row = {"system": "one_body", "wave_period": 13.0, "wave_height": 1.5}
    name, params = scenario_parameters(row)
    alg = EventLocatingAlgorithm(1e-4, max_step=13 / 16, initial_step=0.013)
    rec, ev = TimeSeriesRecorder(), EventRecorder()
    with Execution(read_ssd(systems[name]), alg, [rec, ev], parameters=params) as ex:
        ex.simulate_until(30.0, 13 / 64)
    table = ev.frame()
    assert list(table["kind"][:2]) == ["penetration", "separation"]
    assert (table["v"][table["direction"] > 0] < 0).all()  # closing: moving down
    assert (table["unit"] == "LMU").all()


def _edited(src, dst, pattern, replacement=b""):
    """A copy of an FMU with ``pattern`` replaced in its model description."""
    import re
    import zipfile

    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = re.sub(pattern, replacement, data)
            zout.writestr(item, data)


def test_the_standard_input_derivatives_couple_as_the_rate_inputs_do(tmp_path, fmu_dir, systems):
    """The master sends floatover's own units their inputs' derivatives through
    ``fmi2SetRealInputDerivatives`` (a unit that declares ``canInterpolateInputs``): each
    Hermite pair's cubic over the step as orders 1 to 3 of the value and 1 and 2 of its
    derivative, and sets none of the rate inputs. The same units declaring no
    interpolation get the rates through the rate inputs instead (what a master without
    input derivatives does). Both routes give the same steps, events and record: the loader
    turns the Taylor coefficients into the rate inputs' mean rates, equal to the rates set
    directly up to rounding, so the records agree to 1e-9 of each column's range over
    16 s of two-body impacts (measured: 2e-13 at most, the DSU force's rate; rounding grows
    through the impacts, and a route that lost a Taylor term would be first-order wrong)."""
    from orchestrator.master.system import write_ssd

    for fmu in ("Barge.fmu", "Deck.fmu"):
        _edited(fmu_dir / fmu, tmp_path / fmu, rb'\s+canInterpolateInputs="true"')
    rated = read_ssd(write_ssd(tmp_path / "rated.ssd", "rated", *system_definition("two_body")))
    runs = _two_body_runs(
        (read_ssd(systems["two_body"]), rated),
        lambda ex, alg: ({n: ex.coupling._writes[n] for n in ("Barge", "Deck")}, alg.stats.steps),
    )
    (a, ev_a, (standard, steps_a)), (b, ev_b, (rates, steps_b)) = runs
    for name in ("Barge", "Deck"):
        assert len(standard[name].rates) == 0 and len(standard[name].derivatives.cubics) == 1
        assert standard[name].derivatives.lines == []
        assert rates[name].derivatives is None and len(rates[name].rates) == 2
    assert steps_a == steps_b and len(ev_a) == len(ev_b) >= 2
    np.testing.assert_allclose(ev_a["t"], ev_b["t"], rtol=0, atol=1e-9)
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for column in a.columns:
        span = float(np.ptp(a[column])) or 1.0
        np.testing.assert_allclose(a[column], b[column], rtol=0, atol=1e-9 * span, err_msg=column)


def _two_body_runs(systems, take):
    """Each system's two-body run, h = 1.5 m, T = 22 s, over 16 s: ``(record, events,
    take(execution, algorithm))`` each."""
    row = {"system": "two_body", "wave_period": 22.0, "wave_height": 1.5}
    _, params = scenario_parameters(row)
    runs = []
    for system in systems:
        alg = EventLocatingAlgorithm(max_step=22 / 16, min_step=1e-7, initial_step=0.022)
        rec, ev = TimeSeriesRecorder(), EventRecorder()
        with Execution(system, alg, [rec, ev], parameters=params) as ex:
            ex.simulate_until(16.0, 22.0 / 128)
            runs.append((rec.frame(), ev.frame(), take(ex, alg)))
    return runs


def _without_dependencies(src, dst):
    """A copy of an FMU whose model description declares no output dependencies (as many
    exporters write it): every output may then depend on every input."""
    _edited(src, dst, rb'\s+dependencies="[^"]*"')


def test_units_without_dependency_information(tmp_path, fmu_dir, systems):
    """Units that do not declare which outputs feed inputs through (the FMI default: all
    may) are handled as such: every unit's inputs are set to the end values before it is
    read, and the setup resolves the resulting loop by passing values until they settle.
    As our outputs do not in fact feed through where they say so, the run is the same to
    the last bit as with the declared dependencies."""
    from orchestrator.master.system import write_ssd

    for fmu in ("Barge.fmu", "Deck.fmu"):
        _without_dependencies(fmu_dir / fmu, tmp_path / fmu)
    comps, conns = system_definition("two_body")
    plain = read_ssd(write_ssd(tmp_path / "plain.ssd", "plain", comps, conns))
    frames = _two_body_runs(
        (read_ssd(systems["two_body"]), plain),
        lambda ex, alg: (ex.coupling._plan, ex.coupling._through),
    )
    (a, ev_a, (plan_a, through_a)), (b, ev_b, (plan_b, through_b)) = frames
    assert through_a == {"Deck"} and plan_a == (["Barge"], ["Deck"])
    assert through_b == {"Barge", "Deck"} and plan_b is None  # a loop: values are passed around
    assert len(ev_a) >= 2
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    pd.testing.assert_frame_equal(ev_a, ev_b, check_exact=True)


@pytest.mark.slow  # 50 s; the Fig. 15 check confirms the same case's label at 1e-3
def test_a_marginal_label_is_confirmed_at_a_tighter_tolerance():
    """The stiff-LMU case (P2-I8) at a tolerance of 3e-4: the coupled Poincare points repeat
    to only ~1e-3 of their range (label margin ~1.3: the coupling error settles the run on
    an orbit near the P2 one), so the runner says so and runs it again at 3e-6, where they
    repeat to ~1e-8 (margin 3e5); that run is returned, with the monolithic label, a margin
    of 10 or more and the first run under ``confirmed``. With ``confirm=False`` the first
    run is returned, with the warning that its label is marginal."""
    from orchestrator.scenario.run import run_scenario

    row = find(read_scenarios(CHECKS), "two_T22_stiff_lmu")
    _, mono = run_scenario(row)
    with pytest.warns(UserWarning, match="run again at 3e-06 to confirm it"):
        rec, co = run_scenario(row, mode="coupled", tolerance=3e-4)
    first = co["confirmed"]
    assert first["tolerance"] == 3e-4 and 0.1 < first["label_margin"] < 10
    assert rec.meta["tolerance"] == pytest.approx(3e-6)
    assert co["motion"] == mono["motion"] == "P2-I8"
    assert co["label_margin"] >= 10
    with pytest.warns(UserWarning, match="within 10x of the coupling error"):
        rec, raw = run_scenario(row, mode="coupled", tolerance=3e-4, confirm=False)
    assert "confirmed" not in raw and rec.meta["tolerance"] == 3e-4
    assert raw["label_margin"] == pytest.approx(first["label_margin"], rel=1e-12)


def test_a_confirmation_restarts_from_the_first_runs_state(fmu_dir, monkeypatch):
    """A run that may be confirmed keeps its units' states RESTART_PERIODS periods before
    the end of its transient; the confirmation starts there, at the tighter tolerance, and
    runs those periods and the analysed ones only (its record, events and peaks from the
    transient's end on, as a whole run's). Forced here on the two-body system at T = 22 s
    with 130 transient periods: the confirmed run restarts at 30 periods and has the exact
    solution's label and peaks within 5e-4, the coupled runs' bound (measured 1.7e-4 on the
    DSU force, whose coupled peak is taken at the accepted steps; a whole run at 1e-5 gives
    the restarted one's peaks to 1e-6: the first run's coupling error and the restart, which
    resets the step controller's history, have decayed over the 100 periods)."""
    from orchestrator.scenario import results, run
    from orchestrator.scenario.cosim import RESTART_PERIODS

    monkeypatch.setenv("FLOATOVER_FMU_DIR", str(fmu_dir))
    row = {
        "scenario_id": "restart",
        "system": "two_body",
        "wave_period": 22.0,
        "wave_height": 1.5,
        "n_periods": 10,
        "transient_periods": 130,
    }
    calls = []
    real = results.marginal
    monkeypatch.setattr(results, "marginal", lambda m: not calls.append(m) and len(calls) == 1)
    with pytest.warns(UserWarning, match="to confirm it"):
        rec, summary = run.run_scenario(row, mode="coupled", tolerance=1e-3)
    monkeypatch.setattr(results, "marginal", real)
    first = summary["confirmed"]
    assert first["restarted_at"] == pytest.approx((130 - RESTART_PERIODS) * 22.0)
    assert rec.meta["restarted_at"] == first["restarted_at"]
    assert rec.meta["tolerance"] == pytest.approx(1e-5)
    _, mono = run.run_scenario(row)
    assert summary["motion"] == mono["motion"]
    assert rec.series.index[0] == pytest.approx(130 * 22.0)
    for key in ("max_lmu_force", "max_dsu_force", "max_penetration"):
        assert summary[key] == pytest.approx(mono[key], rel=5e-4), key


def test_a_unit_that_cannot_serialize_keeps_no_restart(fmu_dir, tmp_path):
    """A system whose deck declares ``canSerializeFMUstate="false"`` (a copy of the shipped
    Deck's model description saying so) runs as it did: no states are kept for a
    confirmation (which then runs whole), rather than the run failing at the keep."""
    import shutil
    import zipfile

    from orchestrator.master.system import write_ssd

    shutil.copy(fmu_dir / "Barge.fmu", tmp_path / "Barge.fmu")
    with (
        zipfile.ZipFile(fmu_dir / "Deck.fmu") as src,
        zipfile.ZipFile(tmp_path / "Deck.fmu", "w") as dst,
    ):
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = data.replace(b'canSerializeFMUstate="true"', b'canSerializeFMUstate="false"')
            dst.writestr(info, data)
    ssd = write_ssd(tmp_path / "plain.ssd", "plain", *system_definition("two_body"))
    row = {
        "system": "two_body",
        "wave_height": 1.5,
        "wave_period": 22.0,
        "n_periods": 1,
        "transient_periods": 101,
    }
    plain = run_coupled({**row, "ssd": str(ssd)}, keep_restart=True, directory=fmu_dir)
    assert plain.restart is None
    ours = run_coupled(row, keep_restart=True, directory=fmu_dir)
    assert ours.restart.time == pytest.approx(1 * 22.0)

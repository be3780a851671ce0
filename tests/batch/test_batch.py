"""Batches: whole-file validation, failures kept apart, interruption, Dask, the summary."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator.cli import main
from orchestrator.scenario.schema import ScenarioError
from orchestrator.study.batch import read_recording, run_batch

HEADER = "scenario_id,system,wave_height,wave_period,n_periods,transient_periods\n"
GOOD = ["a,one_body,1.5,13,3,30", "b,one_body,1.5,22,3,30", "c,two_body,1.5,22,3,20"]
BAD = [
    "d,one_body,1.5,,3,30",  # missing wave_period
    "e,one_body,1.5,-22,3,30",  # negative period
    "f,submarine,1.5,22,3,30",  # unknown system
    "a,one_body,1.0,10,3,30",
]  # duplicate id


@pytest.fixture
def mixed(tmp_path):
    path = tmp_path / "mixed.csv"
    path.write_text(HEADER + "\n".join(GOOD + BAD) + "\n")
    return path


def test_invalid_rows_stop_the_batch(mixed, tmp_path, capsys):
    """All four problems at once, exit 1, nothing run."""
    out = tmp_path / "out"
    assert main(["batch", str(mixed), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "4 problems" in err
    for needle in (
        "row 5 (scenario_id=d), column 'wave_period': required for system=one_body",
        "row 6 (scenario_id=e), column 'wave_period': '-22' must be > 0",
        "row 7 (scenario_id=f), column 'system': 'submarine' is not one of",
        "row 8 (scenario_id=a), column 'scenario_id': duplicate of row 2",
    ):
        assert needle in err
    assert not out.exists()


def test_skip_invalid_runs_the_rest(mixed, tmp_path):
    out = tmp_path / "out"
    summary = run_batch(mixed, out, jobs=2, skip_invalid=True, progress=False)
    assert len(summary) == 7
    ok = summary[summary["status"] == "ok"]
    assert sorted(ok["scenario_id"]) == ["a", "b", "c"]
    assert dict(zip(ok["scenario_id"], ok["motion"], strict=True)) == {
        "a": "P1-I2",
        "b": "P1-I3",
        "c": "P1-I3",
    }
    failed = summary[summary["status"] == "failed"]
    assert len(failed) == 4 and failed["error"].str.startswith("invalid: ").all()
    # the duplicate row keeps its own result under a distinct name only if ids differ: the
    # first 'a' is the valid one
    assert (summary["scenario_id"] == "a").sum() == 2
    # provenance travels with the recording
    rec = read_recording(out / "runs" / "b.nc")
    assert rec.meta["scenario"]["wave_period"] == 22.0 and "floatover_version" in rec.meta
    assert rec.events["kind"].isin(["penetration", "separation"]).all()


def test_failing_unit_is_recorded(tmp_path, fmu_dir, monkeypatch):
    """A co-simulated scenario whose mooring unit raises mid-run is 'failed' with the unit's
    message; the other scenarios are 'ok'."""
    from pythonfmu import FmuBuilder

    from orchestrator.master.system import write_ssd
    from orchestrator.scenario.coupled import system_definition

    monkeypatch.setenv("FLOATOVER_FMU_DIR", str(fmu_dir))
    faulty = Path(__file__).resolve().parents[1] / "orchestrator" / "faulty_mooring.py"
    FmuBuilder.build_FMU(faulty, dest=tmp_path / "FaultyMooring.fmu", canGetAndSetFMUstate=True)
    for fmu in ("Barge.fmu", "Deck.fmu"):
        (tmp_path / fmu).write_bytes((fmu_dir / fmu).read_bytes())
    comps, conns = system_definition("two_body_mooring")
    comps = [(n, "FaultyMooring.fmu" if n == "Mooring" else s, io, p) for n, s, io, p in comps]
    ssd = write_ssd(tmp_path / "faulty.ssd", "faulty", comps, conns)
    csv = tmp_path / "c.csv"
    csv.write_text(
        "scenario_id,system,wave_height,wave_period,n_periods,k_mooring,ssd\n"
        "good1,one_body,1.5,5,2,,\n"
        f"broken,two_body,1.5,5,2,5e6,{ssd}\n"
        "good2,two_body,1.5,5,2,,\n"
    )
    summary = run_batch(csv, tmp_path / "out", mode="coupled", jobs=2, progress=False)
    status = dict(zip(summary["scenario_id"], summary["status"], strict=True))
    assert status == {"good1": "ok", "broken": "failed", "good2": "ok"}
    error = summary.set_index("scenario_id").loc["broken", "error"]
    assert "unit 'Mooring'" in error and "mooring line parted" in error


def test_kill_and_resume(tmp_path):
    """SIGKILL the batch after some scenarios finished, then --resume: every scenario once,
    every file whole."""
    csv = tmp_path / "many.csv"
    csv.write_text(HEADER + "".join(f"s{k},one_body,1.5,{6 + k},3,400\n" for k in range(8)))
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "orchestrator.cli",
        "batch",
        str(csv),
        "--out",
        str(out),
        "--jobs",
        "1",
        "--no-plot",
        "--quiet",
    ]
    proc = subprocess.Popen(
        cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "runs").glob("*.json"))) < 2:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = len(list((out / "runs").glob("*.json")))
    assert 2 <= finished < 8
    assert main(["batch", str(csv), "--out", str(out), "--resume", "--no-plot", "--quiet"]) == 0
    summary = pd.read_csv(out / "summary.csv")
    assert sorted(summary["scenario_id"]) == [f"s{k}" for k in range(8)]
    assert (summary["status"] == "ok").all()
    for k in range(8):
        json.loads((out / "runs" / f"s{k}.json").read_text())
        read_recording(out / "runs" / f"s{k}.nc")
    assert not list(out.rglob("*.tmp"))


def test_dask_cluster_gives_the_same_summary(tmp_path):
    """The same batch through a LocalCluster's address and through local processes: equal
    labels, and forces equal to 1e-9 relative (the same deterministic code runs in both)."""
    distributed = pytest.importorskip("distributed")
    csv = tmp_path / "d.csv"
    csv.write_text(HEADER + "\n".join(GOOD) + "\n")
    local = run_batch(csv, tmp_path / "local", jobs=2, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        remote = run_batch(
            csv, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False
        )
    assert list(local["motion"]) == list(remote["motion"])
    for col in ("max_lmu_force", "max_penetration", "max_impact_velocity"):
        np.testing.assert_allclose(remote[col], local[col], rtol=1e-9)


def test_existing_results_need_resume(tmp_path):
    csv = tmp_path / "one.csv"
    csv.write_text(HEADER + GOOD[0] + "\n")
    run_batch(csv, tmp_path / "out", progress=False)
    with pytest.raises(Exception, match="already holds results; use --resume"):
        run_batch(csv, tmp_path / "out", progress=False)


def test_embedded_campaign_is_the_shipped_one():
    repo = Path(__file__).resolve().parents[2]
    assert (
        repo / "orchestrator" / "study" / "campaigns" / "fig10_one_body_period_sweep.csv"
    ).read_text() == (repo / "scenarios" / "fig10_one_body_period_sweep.csv").read_text()


def test_scenario_error_type():
    assert issubclass(ScenarioError, ValueError)


def test_a_worker_death_is_charged_to_its_scenario_alone(tmp_path, fmu_dir, monkeypatch):
    """A unit that ends its worker process, first of seven coupled rows on two workers: it
    is recorded failed after its second death, and every other row runs (none is charged
    with a death while it waited); the failure is not reused by --resume, which runs it
    again and reuses the rest."""
    from pythonfmu import FmuBuilder

    from orchestrator.master.system import write_ssd
    from orchestrator.scenario.coupled import system_definition

    monkeypatch.setenv("FLOATOVER_FMU_DIR", str(fmu_dir))
    units = Path(__file__).resolve().parents[1] / "orchestrator"
    FmuBuilder.build_FMU(
        units / "crashing_mooring.py",
        dest=tmp_path / "CrashingMooring.fmu",
        project_files=[units / "faulty_mooring.py"],
        canGetAndSetFMUstate=True,
    )
    for fmu in ("Barge.fmu", "Deck.fmu"):
        (tmp_path / fmu).write_bytes((fmu_dir / fmu).read_bytes())
    comps, conns = system_definition("two_body_mooring")
    comps = [(n, "CrashingMooring.fmu" if n == "Mooring" else s, io, p) for n, s, io, p in comps]
    ssd = write_ssd(tmp_path / "crashing.ssd", "crashing", comps, conns)
    csv = tmp_path / "c.csv"
    rows = [f"crash,two_body,1.5,5,2,5e6,{ssd}"]
    rows += [f"good{k},one_body,1.5,{5 + k},2,," for k in range(6)]
    csv.write_text(
        "scenario_id,system,wave_height,wave_period,n_periods,k_mooring,ssd\n"
        + "\n".join(rows)
        + "\n"
    )
    out = tmp_path / "out"
    summary = run_batch(csv, out, mode="coupled", jobs=2, progress=False)
    status = dict(zip(summary["scenario_id"], summary["status"], strict=True))
    assert status == {"crash": "failed", **{f"good{k}": "ok" for k in range(6)}}
    assert "worker process died" in summary.set_index("scenario_id").loc["crash", "error"]
    assert not list((out / "runs").glob(".*"))  # no marker or temporary file left
    again = run_batch(csv, out, mode="coupled", jobs=2, progress=False, resume=True)
    assert again.attrs["resume"]["reused"] == 6 and again.attrs["resume"]["rerun_environment"] == 1


def test_two_batches_on_one_folder_are_refused(tmp_path):
    """While a batch holds its folder's lock, another batch on it is refused in one line."""
    import fcntl

    from orchestrator.study.batch import BatchError

    csv = tmp_path / "s.csv"
    csv.write_text(HEADER + GOOD[0] + "\n")
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    with open(out / ".lock", "w") as held:
        held.write("4242")
        held.flush()
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(BatchError, match=r"another batch is writing here \(pid 4242\)"):
            run_batch(csv, out, progress=False)
    assert (run_batch(csv, out, progress=False)["status"] == "ok").all()


def test_sigterm_stops_a_batch_as_ctrl_c_does(tmp_path):
    """SIGTERM: exit 143 with one line saying what was kept, summary.csv lists every result
    written, and --resume completes the batch."""
    csv = tmp_path / "many.csv"
    csv.write_text(HEADER + "".join(f"s{k},one_body,1.5,{6 + k},3,400\n" for k in range(8)))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "orchestrator.cli", "batch", str(csv), "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--jobs", "2", "--no-plot", "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "runs").glob("*.json"))) < 2:
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("floatover: terminated: kept "), err
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == len(list((out / "runs").glob("*.json"))) >= 2
    assert main(["batch", str(csv), "--out", str(out), "--resume", "--no-plot", "--quiet"]) == 0
    assert (pd.read_csv(out / "summary.csv")["status"] == "ok").sum() == 8

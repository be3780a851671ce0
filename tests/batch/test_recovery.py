"""Batches that recover: two workers killed mid-batch, or a full disk, then ``--resume``,
end with every scenario ok and the results of an undisturbed run, bit for bit.

The runs are deterministic (the same code on the same inputs), so "the same results" is
equality of every summary number and of every recorded array, not a tolerance."""

import os
import resource
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from floatover_fmu.recording import read_recording
from orchestrator.study.batch import RUNNING

HEADER = "scenario_id,system,wave_height,wave_period,n_periods,transient_periods\n"
ROWS = 30


def _batch(csv, out, *extra, preexec_fn=None):
    cmd = [sys.executable, "-m", "orchestrator.cli", "batch", str(csv), "--out", str(out)]
    cmd += ["--jobs", "2", "--no-plot", "--quiet", *extra]
    return subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=preexec_fn,
        start_new_session=True,
    )


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory):
    """Thirty short regular-wave runs (periods 6 to 20.5 s: P1-I1 to P1-I3 and
    non-periodic ones) and their undisturbed results."""
    folder = tmp_path_factory.mktemp("recovery")
    csv = folder / "thirty.csv"
    csv.write_text(
        HEADER + "".join(f"r{k:02d},one_body,1.5,{6 + 0.5 * k},3,40\n" for k in range(ROWS))
    )
    proc = _batch(csv, folder / "reference")
    out, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    return csv, folder / "reference"


def _same_results(out, reference):
    """Every scenario ok, the summary's numbers and every recording's arrays equal."""
    a = pd.read_csv(reference / "summary.csv").drop(columns="wall_time_s")
    b = pd.read_csv(out / "summary.csv").drop(columns="wall_time_s")
    assert (b["status"] == "ok").all(), b.loc[b["status"] != "ok", ["scenario_id", "error"]]
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    for k in range(ROWS):
        ra, rb = (read_recording(d / "runs" / f"r{k:02d}.nc") for d in (reference, out))
        pd.testing.assert_frame_equal(ra.series, rb.series, check_exact=True)
        pd.testing.assert_frame_equal(ra.events, rb.events, check_exact=True)
    assert not list(out.rglob("*.tmp")) and not list(out.rglob(RUNNING.format("*")))


def test_two_workers_killed_then_resume(undisturbed, tmp_path):
    """SIGKILL a worker while it runs a scenario, then the other one about a second later:
    the batch reruns what they held on fresh workers, the queued rows are not failed, and
    ``--resume`` leaves nothing to do but reuse."""
    csv, reference = undisturbed
    out = tmp_path / "out"
    proc = _batch(csv, out)
    killed, scenarios, deadline = set(), set(), time.time() + 300
    while len(killed) < 2 and time.time() < deadline and proc.poll() is None:
        for marker in sorted((out / "runs").glob(RUNNING.format("*"))):
            sid = marker.name.split(".")[1]
            try:
                pid = int(marker.read_text().strip() or 0)
            except (OSError, ValueError):
                continue
            # two workers, each while running another scenario
            if pid and pid not in killed and sid not in scenarios and pid != proc.pid:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    continue
                killed.add(pid)
                scenarios.add(sid)
                time.sleep(1.0)
                break
        time.sleep(0.05)
    _, err = proc.communicate(timeout=600)
    assert len(killed) == 2, "the batch ended before two workers could be killed"
    summary = pd.read_csv(out / "summary.csv")
    # a scenario whose worker died once is rerun: no row is failed by another's death
    assert (summary["status"] == "ok").all(), summary.loc[summary["status"] != "ok", "error"]
    resumed = _batch(csv, out, "--resume")
    stdout, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    assert f"resume: {ROWS} reused" in stdout
    _same_results(out, reference)


def _file_size_limit(limit):
    def apply():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def test_a_full_disk_then_resume(undisturbed, tmp_path):
    """A file size limit (RLIMIT_FSIZE, 40 KiB: the JSON records and the summary fit, no
    60 KB recording does) fails every recording with its file named; with the space back,
    ``--resume`` reruns them all (a failure for want of space is not a result) and gives
    the undisturbed results."""
    csv, reference = undisturbed
    sizes = [p.stat().st_size for p in (reference / "runs").glob("*.nc")]
    limit = 40 * 1024
    assert min(sizes) > limit > (reference / "summary.csv").stat().st_size
    out = tmp_path / "out"
    full = _batch(csv, out, preexec_fn=_file_size_limit(limit))
    stdout, err = full.communicate(timeout=600)
    summary = pd.read_csv(out / "summary.csv")
    assert (summary["status"] == "failed").all()
    for sid, error in zip(summary["scenario_id"], summary["error"], strict=True):
        assert f"runs/{sid}.nc: cannot be written" in error, error
    assert "Traceback" not in err
    resumed = _batch(csv, out, "--resume")
    stdout, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    assert f"{ROWS} rerun (failed by the environment" in stdout, stdout
    _same_results(out, reference)
    assert np.all(pd.read_csv(out / "summary.csv")["status"] == "ok")


def _in_flight(runs, started):
    from orchestrator.study import batch

    batch._one_thread()  # the pool's initializer
    marker = runs / batch.RUNNING.format("waiting")
    marker.write_text(str(os.getpid()))
    batch._IN_FLIGHT.add(marker)
    started.set()
    time.sleep(60)


def test_a_worker_the_pool_stops_is_not_charged(tmp_path):
    """A worker running a scenario (its in-flight marker written) that the pool stops with
    SIGTERM, as it stops the others when one worker dies, takes its marker away and ends
    with SIGTERM's status; so only the dead worker's scenario keeps a marker and is charged,
    even where the pool's process list is not known (a coupled batch spawns a process per
    scenario: one spawned after the list was seen charged the row it was running with
    another's death, and a second death failed it)."""
    import multiprocessing

    from orchestrator.study import batch

    runs = tmp_path / "runs"
    runs.mkdir()
    context = multiprocessing.get_context("fork")
    started = context.Event()
    worker = context.Process(target=_in_flight, args=(runs, started))
    worker.start()
    assert started.wait(30)
    worker.terminate()
    worker.join(30)
    assert worker.exitcode == -signal.SIGTERM
    assert not (runs / batch.RUNNING.format("waiting")).exists()
    (runs / batch.RUNNING.format("crash")).write_text("999999999")  # the dead worker's
    assert batch._culprits(runs, ["waiting", "crash"], {}) == {"crash"}

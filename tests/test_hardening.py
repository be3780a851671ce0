"""Every bad input and interruption ends in one clear line and a non-zero exit; results are
never written outside --out, never stale and never lost.

Each case runs the ``floatover`` command in a fresh working folder with its own HOME, and
checks: the exit status (1 for an error, 2 for a usage error, 130 for Ctrl-C), no
traceback, the message on one line naming the input and what was expected, and no file
created outside ``--out`` and the documented caches.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
HEADER = "scenario_id,system,wave_height,wave_period,n_periods,transient_periods\n"
ROW = "A,one_body,1.5,12,3,0\n"


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """One cache folder for the module (the fits, the FMUs): a documented place to write."""
    return tmp_path_factory.mktemp("cache")


@pytest.fixture
def work(tmp_path, cache, fmu_dir):
    """A fresh working folder (the command's cwd) with a HOME of its own."""
    folder = tmp_path / "work"
    (folder / "home").mkdir(parents=True)
    env = {
        **os.environ,
        "HOME": str(folder / "home"),
        "XDG_CACHE_HOME": str(cache),
        "FLOATOVER_FMU_DIR": str(fmu_dir),
    }
    return folder, env


def _files(folder):
    return {p for p in folder.rglob("*") if p.is_file()}


def floatover(work, *args, rc=1, expect=(), allowed=()):
    """Run the command; check exit status, one-line message, no traceback, no stray file.
    ``allowed`` are the folders (inside the working folder) it may write to."""
    folder, env = work
    before = _files(folder)
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", *map(str, args)],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == rc, (proc.returncode, proc.stderr)
    if rc and expect is not None:  # None: a partial batch (exit 2) has no error message
        _check_message(proc.stderr, expect)
    assert "Traceback" not in proc.stderr, proc.stderr
    new = _files(folder) - before
    stray = [p for p in new if not any(Path(a) in p.parents for a in allowed)]
    assert not stray, stray
    return proc


def _check_message(stderr, expect):
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    first = next(
        i
        for i, line in enumerate(lines)
        if line.startswith("floatover") and (": error:" in line or "interrupted" in line)
    )
    assert len(lines) == first + 1, f"more than one line of message: {lines[first:]}"
    for text in expect:
        assert text in lines[first], (text, lines[first])


def _csv(folder, name, text):
    path = folder / name
    path.write_text(text)
    return path


def test_empty_and_malformed_files(work):
    folder, _ = work
    _csv(folder, "empty.csv", "")
    floatover(work, "batch", "empty.csv", "--out", "o", expect=["empty.csv", "is empty"])
    _csv(folder, "header.csv", HEADER)
    floatover(work, "batch", "header.csv", "--out", "o", expect=["no scenario rows"])
    _csv(folder, "more.csv", HEADER + "A,one_body,1.5,12,3,0,99\n")
    floatover(
        work, "simulate", "more.csv", "--id", "A", expect=["line 2: 7 fields", "has 6 columns"]
    )
    _csv(folder, "fewer.csv", HEADER + "A,one_body,1.5,12\n")
    floatover(work, "batch", "fewer.csv", "--out", "o", expect=["line 2: 4 fields"])
    _csv(folder, "twice.csv", "scenario_id,system,wave_period,wave_period\nA,one_body,12,13\n")
    floatover(
        work,
        "batch",
        "twice.csv",
        "--out",
        "o",
        expect=["'wave_period' appears twice (columns 3 and 4)"],
    )
    (folder / "scenarios").mkdir()
    floatover(work, "batch", "scenarios", "--out", "o", expect=["is a folder"])
    floatover(work, "simulate", "scenarios", "--id", "A", expect=["is a folder"])
    assert not (folder / "o").exists()  # nothing started, nothing written


def test_bad_values_are_named(work):
    folder, _ = work
    cases = {
        "T500": ("A,one_body,1.5,500,3,0\n", ["'wave_period': 500 s is outside", "2.544"]),
        "T3000": ("A,one_body,1.5,3000,3,0\n", ["'wave_period': '3000' must be <= 1000 s"]),
        "T1e-9": ("A,one_body,1.5,1e-9,3,0\n", ["'wave_period': 1e-09 s is outside"]),
        "huge": ("A,one_body,1e300,12,3,0\n", ["'wave_height': '1e300' must be <= 50 m"]),
        "id": ("../../etc/x,one_body,1.5,12,3,0\n", ["'../../etc/x' is not a safe name"]),
        "space": ("a b,one_body,1.5,12,3,0\n", ["'a b' is not a safe name"]),
        "dot": (".hidden,one_body,1.5,12,3,0\n", ["'.hidden' is not a safe name"]),
        "noid": (",one_body,1.5,12,3,0\n", ["row 2 (no scenario_id)", "required"]),
    }
    for name, (row, expect) in cases.items():
        _csv(folder, f"{name}.csv", HEADER + row)
        floatover(work, "batch", f"{name}.csv", "--out", "out", expect=expect)
    assert not (folder / "out").exists() and not (folder.parent / "etc").exists()
    _csv(folder, "big.csv", HEADER + "A,one_body,1.5,22,100000000,0\n")
    floatover(work, "simulate", "big.csv", "--id", "A", expect=["'n_periods'", "must be <= 1e+06"])


def test_a_valid_id_with_dots_runs(work):
    folder, _ = work
    _csv(folder, "h.csv", HEADER + "H1.00,one_body,1.0,12,3,0\n")
    floatover(work, "batch", "h.csv", "--out", "out", "--no-plot", rc=0, allowed=[folder / "out"])
    assert (folder / "out" / "runs" / "H1.00.nc").exists()


def test_outputs_that_cannot_be_written(work):
    folder, _ = work
    _csv(folder, "one.csv", HEADER + ROW)
    (folder / "afile").write_text("x")
    floatover(work, "batch", "one.csv", "--out", "afile", expect=["--out afile", "is a file"])
    floatover(work, "batch", "one.csv", "--out", "afile/sub", expect=["afile is a file"])
    floatover(work, "simulate", "one.csv", "--id", "A", "--plot", "afile", expect=["--plot afile"])
    t0 = time.perf_counter()
    floatover(
        work,
        "cosim",
        ROOT / "fmus" / "one_body.ssd",
        "--stop-time",
        "1000",
        "--out",
        "afile/run.csv",
        expect=["--out afile/run.csv", "is a file"],
    )
    assert time.perf_counter() - t0 < 30  # found before the run, not after it
    floatover(work, "hydro", "fit", "barge", "--plot", "afile/fit.png", expect=["--plot"])
    floatover(work, "batch", "one.csv", "--out", "o", "--scheduler", "bogus", expect=["tcp://"])
    assert not (folder / "o").exists()  # no empty runs/ left by a failed start
    floatover(
        work,
        "cosim",
        ROOT / "fmus" / "one_body.ssd",
        "--stop-time",
        "inf",
        rc=2,
        expect=["--stop-time", "finite"],
    )


def test_nothing_to_plot(work):
    folder, _ = work
    _csv(folder, "bad.csv", HEADER + "A,one_body,1.5,12,3,0\nB,one_body,1.5,12,3,-1\n")
    floatover(
        work, "batch", "bad.csv", "--out", "out", "--skip-invalid", "--no-plot", rc=2,
        expect=None, allowed=[folder / "out"],
    )  # fmt: skip
    summary = pd.read_csv(folder / "out" / "summary.csv")
    # the invalid row keeps its offending value, and integer columns stay integers
    assert summary.loc[1, "transient_periods"] == -1 and summary.loc[1, "status"] == "failed"
    floatover(work, "plot", "out", "--sweep", "nosuchcol", expect=["--sweep nosuchcol"])
    shutil.rmtree(folder / "out" / "runs")
    (folder / "out" / "runs").mkdir()
    floatover(work, "plot", "out", expect=["no successful run to plot"])


def _ssd_with(folder, name, value):
    text = (ROOT / "fmus" / "one_body.ssd").read_text()
    i = text.index('<ssv:Parameter name="mass">')
    j = text.index('value="', i) + len('value="')
    k = text.index('"', j)
    path = folder / name
    path.write_text(text[:j] + value + text[k:])
    return path


def test_bad_ssd_parameters_are_named(work):
    folder, _ = work
    _ssd_with(folder, "abc.ssd", "abc")
    floatover(
        work,
        "cosim",
        "abc.ssd",
        "--stop-time",
        "1",
        expect=["parameter 'mass'", "value='abc' is not a Real"],
    )
    _ssd_with(folder, "negative.ssd", "-5")
    floatover(
        work,
        "cosim",
        "negative.ssd",
        "--stop-time",
        "1",
        expect=["unit 'Barge'", "parameter mass=-5.0 must be > 0"],
    )


def _interrupt(work, args, ready, *, after=0.0):
    """Start the command, wait for ``ready()``, send SIGINT, return (rc, stderr)."""
    folder, env = work
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli", *map(str, args)],
        cwd=folder,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a process started in the background inherits SIGINT ignored (and Python then keeps
        # it ignored): give the command the disposition a terminal gives it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 120
    while time.time() < deadline and not ready() and proc.poll() is None:
        time.sleep(0.02)
    time.sleep(after)
    assert proc.poll() is None, "finished before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, err


def test_ctrl_c_stops_cleanly_and_keeps_the_results(work):
    folder, _ = work
    # each scenario takes about a second, so the batch is still running when Ctrl-C comes
    rows = "".join(f"s{k},one_body,1.5,{8 + k},2500,0\n" for k in range(10))
    _csv(folder, "many.csv", HEADER + rows)
    runs = folder / "out" / "runs"
    rc, err = _interrupt(
        work,
        ["batch", "many.csv", "--out", "out", "--jobs", "2", "--no-plot"],
        lambda: len(list(runs.glob("*.json"))) >= 2,
    )
    assert rc == 130
    _check_message(err, ["interrupted", "kept", "--resume"])
    summary = pd.read_csv(folder / "out" / "summary.csv")
    kept = summary["status"].eq("ok").sum()
    assert 2 <= kept < 10 and len(summary) == kept  # only whole results, each once
    done = floatover(
        work, "batch", "many.csv", "--out", "out", "--resume", "--no-plot", rc=0,
        allowed=[folder / "out"],
    )  # fmt: skip
    assert f"resume: {kept} reused" in done.stdout
    assert pd.read_csv(folder / "out" / "summary.csv")["status"].eq("ok").all()

    _csv(folder, "long.csv", HEADER + "L,one_body,1.5,22,40000,0\n")
    rc, err = _interrupt(work, ["simulate", "long.csv", "--id", "L"], lambda: True, after=3)
    assert rc == 130
    _check_message(err, ["interrupted"])
    rc, err = _interrupt(
        work,
        ["cosim", ROOT / "fmus" / "two_body.ssd", "--stop-time", "20000"],
        lambda: True,
        after=8,  # past loading the FMUs: the run itself is interrupted
    )
    assert rc == 130
    _check_message(err, ["interrupted at t = "])  # between steps, not as a unit's failure


def test_resume_reruns_what_changed_or_broke(work):
    folder, _ = work
    rows = ["a,one_body,1.5,10,3,0", "b,one_body,1.5,12,3,0", "c,one_body,1.5,14,3,0"]
    rows += ["d,one_body,1.5,16,3,0", "e,one_body,1.5,18,3,0"]
    csv = _csv(folder, "r.csv", HEADER + "\n".join(rows) + "\n")
    out = folder / "out"
    args = ["batch", "r.csv", "--out", "out", "--no-plot", "--jobs", "1"]
    floatover(work, *args, rc=0, allowed=[out])
    first = pd.read_csv(out / "summary.csv").set_index("scenario_id")
    csv.write_text(csv.read_text().replace("a,one_body,1.5,10", "a,one_body,3.0,10"))
    (out / "runs" / "b.nc").unlink()
    nc = out / "runs" / "c.nc"
    nc.write_bytes(nc.read_bytes()[: nc.stat().st_size // 2])
    (out / "runs" / "d.json").write_text("{not json")
    done = floatover(work, *args, "--resume", rc=0, allowed=[out])
    assert "resume: 1 reused, 1 rerun (inputs changed), 3 rerun (unreadable)" in done.stdout
    now = pd.read_csv(out / "summary.csv").set_index("scenario_id")
    assert now.loc["a", "wave_height"] == 3.0  # the summary shows the current CSV
    assert now.loc["a", "max_lmu_force"] > 1.5 * first.loc["a", "max_lmu_force"]
    for sid in "bcde":
        xr.open_dataset(out / "runs" / f"{sid}.nc").close()
        assert now.loc[sid, "max_lmu_force"] == pytest.approx(first.loc[sid, "max_lmu_force"])
    text = (out / "summary.csv").read_text().splitlines()
    column = text[0].split(",").index("n_periods")
    assert [line.split(",")[column] for line in text[1:]] == ["3"] * 5  # integers as such


def test_sigkill_while_plotting_then_resume(work):
    """A SIGKILL while the figures are drawn leaves no partial figure under its name, and
    --resume draws the missing ones."""
    folder, env = work
    rows = "".join(f"p{k},one_body,1.5,{6 + k},30,50\n" for k in range(12))
    _csv(folder, "p.csv", HEADER + rows)
    figures = folder / "out" / "figures"
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli", "batch", "p.csv", "--out", "out"],
        cwd=folder,
        env=env,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 180
    while time.time() < deadline and len(list(figures.glob("*.png"))) < 3:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    for png in figures.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    floatover(work, "batch", "p.csv", "--out", "out", "--resume", rc=0, allowed=[folder / "out"])
    pngs = sorted(figures.glob("*.png"))
    assert [p.stem for p in pngs] == sorted(f"p{k}" for k in range(12))
    for png in pngs:
        assert png.stat().st_size > 10_000 and png.stat().st_mode & 0o777 == 0o644
    assert not list((folder / "out").rglob("*.tmp"))
    assert (folder / "out" / "summary.csv").stat().st_mode & 0o777 == 0o644


def test_recordings_follow_the_cf_conventions(work):
    """Every variable has a long_name, and units unless it is text (CF); the file says its
    conventions, the hydro
    database and its hash; both modes write the same names for the same quantities (the
    monolithic file adds the radiation states, documented)."""
    folder, _ = work
    _csv(folder, "cf.csv", HEADER + "m,two_body,1.5,13,3,0\n")
    for mode in ("monolithic", "coupled"):
        floatover(
            work, "batch", "cf.csv", "--out", mode, "--mode", mode, "--no-plot", rc=0,
            allowed=[folder / mode],
        )  # fmt: skip
    names = {}
    for mode in ("monolithic", "coupled"):
        with xr.open_dataset(folder / mode / "runs" / "m.nc") as ds:
            assert ds.attrs["Conventions"] == "CF-1.8"
            assert ds.attrs["hydro_database"].endswith("barge.nc")
            assert len(ds.attrs["hydro_sha256"]) == 64
            for name, var in ds.variables.items():
                assert var.attrs.get("units") or var.dtype.kind in "OUS", (mode, name)
                assert var.attrs.get("long_name"), (mode, name)
            assert ds["t"].attrs["units"] == "s"
            names[mode] = set(ds.variables)
            if mode == "monolithic":
                assert "realization" in ds["xi0"].attrs["comment"]
    extra = names["monolithic"] - names["coupled"]
    assert names["coupled"] <= names["monolithic"]
    assert extra and all(n.startswith("xi") for n in extra)


def test_fit_that_misses_its_targets_warns(work):
    proc = floatover(
        work,
        "hydro",
        "fit",
        "hemisphere",
        "--cutoff",
        "3",
        "--added-mass-inf",
        "9000",
        "--max-order",
        "6",
        rc=0,
    )
    assert "floatover: warning:" in proc.stderr and "misses the 2% target" in proc.stderr
    assert "A error 23" in proc.stderr
    assert "note: misses the 2% target" in proc.stdout


def test_small_command_line_items(work):
    proc = floatover(work, "--version", rc=0)
    assert proc.stdout.startswith("floatover ")
    folder, _ = work
    _csv(folder, "one.csv", HEADER + ROW)
    proc = floatover(work, "simulate", "one.csv", "--id", "A", "--lyapunov", "--mode", "coupled",
                     "--debug", rc=0)  # fmt: skip
    assert "--lyapunov" in proc.stderr and "ignores it" in proc.stderr
    _, env = work
    debug = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "simulate", "nosuch.csv", "--id", "A", "--debug"],
        cwd=folder, env=env, capture_output=True, text=True,
    )  # fmt: skip
    assert debug.returncode == 1 and "Traceback" in debug.stderr  # --debug after the command
    help_text = floatover(work, "--help", rc=0).stdout
    assert "``" not in help_text


def test_interrupted_figure_never_shows_half_a_file(tmp_path):
    """The figure writer renames a whole file into place; a failure mid-write leaves the
    old figure (or none), never a truncated one."""
    from floatover_fmu.files import save_figure
    from orchestrator.study.plotting import _plt

    plt = _plt()
    fig = plt.figure()
    path = tmp_path / "f.png"
    save_figure(fig, path)
    good = path.read_bytes()

    class Boom(Exception):
        pass

    def broken(tmp, **kwargs):
        Path(tmp).write_bytes(b"\x89PNG partial")
        raise Boom

    fig.savefig = broken
    with pytest.raises(Boom):
        save_figure(fig, path)
    assert path.read_bytes() == good and not list(tmp_path.glob(".*.tmp"))
    plt.close(fig)
    assert good[:4] == b"\x89PNG"


def test_a_closed_pipe_stops_quietly(work):
    """``floatover ... | head`` : when the reader goes away, no error line and exit 141."""
    folder, env = work
    _csv(folder, "one.csv", HEADER + ROW)
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli", "simulate", "one.csv", "--id", "A", "--json"],
        cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    proc.stdout.close()  # the reader is gone before the first line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert "error" not in err and "Traceback" not in err, err

"""Bounds and trust: the inputs that once ran without end, filled the memory, gave a
traceback or wrote a spreadsheet formula are each one line, or text, now.

Each case is one the fuzz test (``tests/test_fuzz.py``) may also meet; here each is named,
with the message it must give."""

import re
import resource
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from floatover_fmu.files import plain_text, spreadsheet_text
from floatover_fmu.hydro.database import SHIPPED
from orchestrator.cli import main


def _one_line(capsys, rc, expected):
    err = [
        line
        for line in capsys.readouterr().err.strip().splitlines()
        if not line.startswith("floatover: warning")
    ]
    assert rc == 1 and len(err) == 1 and "Traceback" not in err[0], err
    assert re.search(expected, err[0]), err[0]
    return err[0]


def _simulate(tmp_path, header, row):
    (tmp_path / "s.csv").write_text(f"{header}\n{row}\n")
    return main(["simulate", str(tmp_path / "s.csv"), "--id", "x"])


def test_a_legs_file_stiffness_beyond_its_bound(tmp_path, capsys):
    """k_lmu = 1e300 ran for more than two minutes; the legs file has the column's bound."""
    legs = "name,x,y,gap,k_lmu,b_lmu\nA,30,30,0,1e300,0\nB,-30,30,0,1e8,0\n"
    (tmp_path / "legs.csv").write_text(legs)
    head = "scenario_id,system,dofs,wave_height,wave_period,n_periods,legs_file"
    rc = _simulate(tmp_path, head, "x,one_body,heave_roll_pitch,1.5,10,2,legs.csv")
    _one_line(capsys, rc, r"legs.csv: row 2, column 'k_lmu': 1e300 must be <= 1e\+15")


def test_a_spectrum_in_the_wrong_units(tmp_path, capsys):
    """A spectrum x 1e300 ran and reported an LMU force of 5.5e157 N."""
    w = np.linspace(0.3, 2.0, 50)
    s = 1e300 * np.exp(-((w - 0.6) ** 2) / 0.02)
    (tmp_path / "spec.csv").write_text(
        "omega,S\n" + "".join(f"{a},{b}\n" for a, b in zip(w, s, strict=True))
    )
    head = "scenario_id,system,sea,wave_file,seed,n_components,duration"
    rc = _simulate(tmp_path, head, "x,one_body,spectrum_file,spec.csv,1,50,120")
    _one_line(capsys, rc, r"column 'wave_file'.*significant wave height .* expected at most 30 m")


def test_an_elevation_record_of_too_many_components(tmp_path, capsys):
    """An elevation record long enough to make more than 100,000 components inside the
    database's range (a 9 MB one took 4.9 GB) is refused before any run."""
    t = np.arange(240_000) * 1.5  # 360,000 s at 1.5 s: 111,700 terms in 0.05 to 2 rad/s
    # noise below 2 rad/s: every term of the database's range present, no energy outside
    spectrum = np.fft.rfft(np.random.default_rng(1).standard_normal(t.size))
    omega = 2 * np.pi * np.fft.rfftfreq(t.size, 1.5)
    spectrum[(omega < 0.05) | (omega > 2.0)] = 0.0
    eta = np.fft.irfft(spectrum, t.size)
    pd.DataFrame({"t": t, "eta": eta}).to_csv(tmp_path / "eta.csv", index=False)
    head = "scenario_id,system,sea,wave_file,duration"
    rc = _simulate(tmp_path, head, "x,one_body,elevation_file,eta.csv,120")
    _one_line(capsys, rc, r"eta.csv: [\d,]+ wave components .* more than the 100,000")


@pytest.mark.parametrize(
    "edit, expected",
    [
        (lambda ds: ds.isel(omega=[3]), r"at least 4 finite frequencies"),
        (
            lambda ds: ds.assign_attrs(recommended_cutoff="abc"),
            r"recommended_cutoff='abc' is not a number",
        ),
        (
            lambda ds: ds.assign(radiation_damping=ds["radiation_damping"] * 1e200),
            r"'radiation_damping' reaches 6.67e\+207",
        ),
        (lambda ds: ds.assign_coords(rho=-1.0), r"rho=-1.0: expected 500 to 2000 kg/m\^3"),
    ],
    ids=["one frequency", "cutoff text", "damping x 1e200", "negative rho"],
)
def test_a_bad_hydro_database(tmp_path, capsys, edit, expected):
    """One frequency or a text cut-off gave a traceback; damping x 1e200 ran without end."""
    with xr.open_dataset(SHIPPED["barge"]) as ds:
        edit(ds.load()).to_netcdf(tmp_path / "db.nc")
    head = "scenario_id,system,wave_height,wave_period,n_periods,hydro"
    rc = _simulate(tmp_path, head, f"x,one_body,1.5,10,2,{tmp_path / 'db.nc'}")
    _one_line(capsys, rc, r"column 'hydro': .*db.nc: .*" + expected)


def test_a_study_of_a_hundred_million_seeds(tmp_path, capsys):
    """seeds = 100000000 grew to 3.2 GB with no output."""
    study = tmp_path / "s.toml"
    study.write_text(
        'seeds = 100000000\n[base]\nsystem = "one_body"\nsea = "jonswap"\n'
        "[grid]\ntp = [8.0]\nhs = [1.0]\n[limits]\nlmu_force = 3e7\n"
    )
    rc = main(["operability", str(study), "--out", str(tmp_path / "out")])
    _one_line(capsys, rc, r"s.toml: seeds: 100000000 must be a whole number from 1 to 100,000")


def test_text_cells_are_written_as_text(tmp_path):
    """A hydro cell that is a spreadsheet formula, in a row recorded as failed: summary.csv
    writes it with a leading quote; numbers, negative ones too, are written as numbers."""
    from orchestrator.study.batch import run_batch

    csv = tmp_path / "s.csv"
    formula = '=HYPERLINK("http://example.org")'
    csv.write_text(
        "scenario_id,system,wave_height,wave_period,n_periods,z0,hydro\n"
        "-a,one_body,1.5,10,2,-0.01,barge\n"
        f'b,one_body,1.5,10,2,0,"{formula.replace(chr(34), chr(34) * 2)}"\n'
    )
    run_batch(csv, tmp_path / "out", jobs=1, progress=False, skip_invalid=True, plot=False)
    text = (tmp_path / "out" / "summary.csv").read_text()
    assert "'=HYPERLINK" in text and "\n'-a," in text and ",-0.01," in text
    assert not re.search(r"(^|,)\"?=", text, re.M)  # no cell starts with a formula
    for value in ("=1+1", "+A1", "-A1", "@SUM(A1)", "\tx", "-1.5", "1e3", "plain"):
        assert plain_text(spreadsheet_text(value)) == value
    assert spreadsheet_text("-1.5") == "-1.5" and spreadsheet_text("-A1") == "'-A1"


def test_cosim_out_under_a_full_disk(tmp_path, fmu_dir):
    """A file size limit (RLIMIT_FSIZE) under ``cosim --out``: one line naming the file, and
    no truncated CSV (it was cut mid-row)."""
    from orchestrator.scenario.coupled import system_files

    ssd = system_files(fmu_dir)["two_body"]
    out = tmp_path / "r.csv"
    limit = 512 * 1024  # the units extract (each file is smaller); 400 s of record is not

    def cap():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    cmd = [sys.executable, "-m", "orchestrator.cli", "cosim", str(ssd), "--stop-time", "400"]
    proc = subprocess.run(
        [*cmd, "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        preexec_fn=cap,
        timeout=600,
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1, proc.stderr
    assert f"{out}: cannot be written (File too large)" in lines[0]
    assert not out.exists() and not list(tmp_path.glob(".*.tmp"))

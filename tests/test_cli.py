"""The command line: JSON keys, exit codes and one-line errors."""

import json
import subprocess
import sys

import pytest
import xarray as xr

from floatover_fmu.hydro.database import SHIPPED
from orchestrator.cli import main

REQUIRED = {
    "order",
    "irf_r2",
    "B_max_rel_err",
    "A_max_rel_err",
    "stable",
    "passive",
    "A_inf",
    "hydrostatic_stiffness",
    "poles",
}


def test_fit_json(capsys, tmp_path):
    png = tmp_path / "fit.png"
    assert main(["hydro", "fit", "hemisphere", "--order", "5", "--json", "--plot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert REQUIRED <= set(out)
    assert out["order"] == 5 and len(out["poles"]) == 5
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_fit_heave_roll_pitch_reports_every_entry(capsys):
    """``--dofs heave_roll_pitch``: the 3 x 3 fit of barge_3dof, entry by entry (the
    couplings the hull's symmetry removes flagged zero), within the automatic 2 %."""
    assert main(["hydro", "fit", "barge", "--dofs", "heave_roll_pitch", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dofs"] == ["Heave", "Roll", "Pitch"] and len(out["pairs"]) == 9
    assert out["stable"] and out["passive"]
    live = [p for p in out["pairs"] if not p["zero"]]
    assert len(live) == 5 and max(max(p["B_max_rel_err"], p["A_max_rel_err"]) for p in live) < 0.02
    assert main(["hydro", "fit", "barge", "--dofs", "heave_roll_pitch", "--plot", "x.png"]) == 1
    assert "--plot and --added-mass-inf are for the heave fit" in capsys.readouterr().err


def test_fit_six_dof_reports_the_refit_in_the_band(capsys):
    """``--dofs six_dof``: the 6 x 6 fit of barge_6dof runs use (the fit cache's), its 36
    entries, stable and passive, refitted in the band, and its worst entry the report's."""
    from floatover_fmu.hydro.cache import cached_matrix_fit
    from floatover_fmu.models.rigid import DOF_SETS

    assert main(["hydro", "fit", "barge", "--dofs", "six_dof", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dofs"] == list(DOF_SETS["six_dof"]) and len(out["pairs"]) == 36
    assert out["stable"] and out["passive"] and out["refit_in_band"]
    live = [max(p["B_max_rel_err"], p["A_max_rel_err"]) for p in out["pairs"] if not p["zero"]]
    fit = cached_matrix_fit("barge_6dof", dofs=DOF_SETS["six_dof"])[1]
    assert out["order"] == fit.report.order and max(live) == fit.report.worst


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", *args], capture_output=True, text=True
    )


@pytest.fixture
def bad_files(tmp_path):
    ds = xr.open_dataset(SHIPPED["hemisphere"]).load()
    no_damping = tmp_path / "no_damping.nc"
    ds.drop_vars("radiation_damping").to_netcdf(no_damping)
    shuffled = tmp_path / "shuffled.nc"
    omega = ds.omega.values.copy()
    omega[[1, 2]] = omega[[2, 1]]
    ds.assign_coords(omega=omega).to_netcdf(shuffled)
    truncated = tmp_path / "cut.1"
    truncated.write_text("0.0 3 3 2.0\n6.28 3 3 1.0 0.1\n3.14 3 3 1.0\n")
    return {
        "missing": (tmp_path / "absent.nc", "no such hydrodynamic database"),
        "no_damping": (no_damping, "has no variable 'radiation_damping'"),
        "shuffled": (shuffled, "'omega' must be strictly increasing"),
        "truncated": (truncated, "line 3: expected 5 fields"),
    }


@pytest.mark.parametrize("case", ["missing", "no_damping", "shuffled", "truncated"])
def test_bad_input_is_one_line(bad_files, case):
    """Exit 1, one line on stderr that names the file and the problem, no traceback."""
    path, message = bad_files[case]
    proc = run("hydro", "fit", str(path))
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("floatover: error: ") and str(path) in lines[0]
    assert message in lines[0]
    assert "Traceback" not in proc.stderr


def test_debug_shows_traceback(bad_files):
    proc = run("--debug", "hydro", "fit", str(bad_files["missing"][0]))
    assert proc.returncode == 1 and "Traceback" in proc.stderr and "DatabaseError" in proc.stderr


def test_simulate_imports_only_what_it_runs(tmp_path):
    """With the fit in the cache, ``simulate`` reads it without the fitting code's or the
    writers' libraries: no xarray, netCDF4, matplotlib, scipy.interpolate or FMI host."""
    csv = tmp_path / "one.csv"
    csv.write_text("scenario_id,system,wave_height,wave_period,n_periods\nA,one_body,1.5,12,5\n")
    env = {**__import__("os").environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    code = (
        "import sys; from orchestrator.cli import main; "
        f"rc = main(['simulate', {str(csv)!r}, '--id', 'A', '--json']); "
        "heavy = ['xarray', 'netCDF4', 'matplotlib', 'scipy.interpolate', 'fmpy', 'pythonfmu']; "
        "print(rc, [m for m in heavy if m in sys.modules], file=sys.stderr)"
    )
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    # the first run fits, reading the database with xarray
    assert first.stderr.strip().startswith("0 ") and "xarray" in first.stderr, first.stderr
    warm = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert warm.stderr.strip() == "0 []", warm.stderr
    assert json.loads(warm.stdout)["motion"] == json.loads(first.stdout)["motion"]

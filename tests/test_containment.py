"""Paths, archives and special files stay contained: every case is one line naming the file
and a non-zero exit, nothing written outside the output folder, and nothing read that
could fill the memory or wait for ever."""

import os
import re
import zipfile
from pathlib import Path

import pytest

from orchestrator.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _one_line(capsys, rc, expected):
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1 and "Traceback" not in err[0], err
    assert re.search(expected, err[0]), err[0]
    return err[0]


# -- SSP archives ------------------------------------------------------------------------------
@pytest.fixture
def archive(tmp_path, fmu_dir):
    from orchestrator.scenario.coupled import system_files

    path = tmp_path / "one_body.ssp"
    assert main(["export-ssp", str(system_files(fmu_dir)["one_body"]), "--out", str(path)]) == 0
    return path


def _with_source(archive, tmp_path, source, name="edited.ssp", drop=None):
    """A copy of ``archive`` whose Barge component's source is ``source``."""
    out = tmp_path / name
    with zipfile.ZipFile(archive) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == drop:
                continue
            if info.filename == "SystemStructure.ssd":
                data = data.replace(b'source="resources/Barge.fmu"', f'source="{source}"'.encode())
            dst.writestr(info, data)
    return out


@pytest.mark.parametrize(
    "source, expected",
    [
        ("../../Barge.fmu", "points outside the archive"),
        ("/tmp/Barge.fmu", "is not a file inside the archive"),
        ("https://example.org/Barge.fmu", "is not a file inside the archive"),
    ],
)
def test_an_archive_runs_only_the_units_it_holds(archive, tmp_path, capsys, source, expected):
    edited = _with_source(archive, tmp_path, source)
    rc = main(["cosim", str(edited), "--stop-time", "1", "--quiet"])
    _one_line(capsys, rc, f"component 'Barge': source .*{expected}")


def test_a_unit_missing_from_an_archive_is_not_replaced(archive, tmp_path, capsys):
    """The archive names resources/Barge.fmu but does not hold it: an error, not floatover's
    own Barge in its place."""
    edited = _with_source(archive, tmp_path, "resources/Barge.fmu", drop="resources/Barge.fmu")
    rc = main(["cosim", str(edited), "--stop-time", "1", "--quiet"])
    _one_line(capsys, rc, r"component 'Barge': FMU file .*Barge\.fmu does not exist")


def test_a_zip_bomb_is_refused_before_it_extracts(tmp_path, capsys):
    """50 MB of zeros deflate to 50 kB (1000 times): refused from the archive's directory,
    and no temporary folder is left."""
    import tempfile

    before = set(Path(tempfile.gettempdir()).glob("floatover_ssp_*"))
    bomb = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", b"<x/>")
        z.writestr("resources/Barge.fmu", b"\0" * 50_000_000)
    assert bomb.stat().st_size < 1_000_000
    rc = main(["cosim", str(bomb), "--stop-time", "1", "--quiet"])
    _one_line(capsys, rc, r"entry 'resources/Barge\.fmu' expands 50000000 bytes")
    assert set(Path(tempfile.gettempdir()).glob("floatover_ssp_*")) == before


def test_a_step_size_that_is_not_a_number_is_one_line(tmp_path, capsys):
    text = (ROOT / "fmus" / "one_body.ssd").read_text()
    text = text.replace(
        "</ssd:SystemStructureDescription>",
        '<ssd:DefaultExperiment startTime="0" stepSize="abc" /></ssd:SystemStructureDescription>',
    )
    ssd = tmp_path / "bad.ssd"
    ssd.write_text(text)
    rc = main(["cosim", str(ssd), "--stop-time", "1", "--quiet"])
    _one_line(capsys, rc, r"stepSize='abc': expected a number > 0")


def test_a_device_as_an_fmu_source_is_refused(tmp_path, capsys):
    text = (ROOT / "fmus" / "one_body.ssd").read_text()
    ssd = tmp_path / "dev.ssd"
    ssd.write_text(text.replace('source="Barge.fmu"', 'source="/dev/zero"'))
    rc = main(["cosim", str(ssd), "--stop-time", "1", "--quiet"])
    _one_line(capsys, rc, r"component 'Barge': /dev/zero is not a regular file")


# -- scenario files ------------------------------------------------------------------------------
def _batch(tmp_path, capsys, header, row):
    csv = tmp_path / "s.csv"
    csv.write_text(header + "\n" + row + "\n")
    rc = main(["batch", str(csv), "--out", str(tmp_path / "out"), "--no-plot", "--quiet"])
    return _one_line(capsys, rc, ".")


def test_a_device_as_a_hydro_database_is_refused(tmp_path, capsys):
    line = _batch(
        tmp_path,
        capsys,
        "scenario_id,system,hydro,wave_height,wave_period",
        "a,one_body,/dev/zero,1,10",
    )
    assert "column 'hydro'" in line and "/dev/zero: is not a regular file" in line


def test_a_fifo_as_a_wave_file_does_not_wait(tmp_path, capsys):
    fifo = tmp_path / "waves.csv"
    os.mkfifo(fifo)
    line = _batch(
        tmp_path,
        capsys,
        "scenario_id,system,sea,wave_file,duration",
        f"a,one_body,elevation_file,{fifo},600",
    )
    assert "column 'wave_file'" in line and "is not a regular file" in line


def test_another_files_content_is_not_quoted(tmp_path, capsys):
    secret = tmp_path / "passwd"
    secret.write_text("root:x:0:0:root:/root:/bin/bash\nuser:x:1000:1000::/home/user:/bin/sh\n")
    line = _batch(
        tmp_path,
        capsys,
        "scenario_id,system,sea,wave_file,duration",
        f"a,one_body,elevation_file,{secret},600",
    )
    assert "column 'wave_file'" in line and "no column t, eta" in line
    assert "root" not in line.replace(str(tmp_path), "")


def test_a_huge_field_in_a_legs_file_is_one_line(tmp_path, capsys):
    legs = tmp_path / "legs.csv"
    legs.write_text("name,x,y,gap,k_lmu,b_lmu\n" + '"' + "A" * 200_000 + '",0,0,0,1e8,0\n')
    line = _batch(
        tmp_path,
        capsys,
        "scenario_id,system,dofs,wave_height,wave_period,legs_file",
        f"a,one_body,heave_roll_pitch,1.5,10,{legs}",
    )
    assert "column 'legs_file'" in line and "field larger than field limit" in line


# -- figures ---------------------------------------------------------------------------------------
def test_plot_names_figures_by_their_run_files(tmp_path, capsys):
    """A run file whose embedded scenario_id is '../../../x' is drawn as its file's name,
    inside the folder; a summary.csv edited to name '../x' is refused."""
    import json

    import netCDF4

    csv = tmp_path / "s.csv"
    csv.write_text("scenario_id,system,wave_height,wave_period,n_periods\na,one_body,1.5,13,3\n")
    out = tmp_path / "out"
    assert main(["batch", str(csv), "--out", str(out), "--no-plot", "--quiet"]) == 0
    with netCDF4.Dataset(out / "runs" / "a.nc", "a") as ds:
        scenario = json.loads(ds.getncattr("scenario"))
        scenario["scenario_id"] = "../../../x"
        ds.setncattr("scenario", json.dumps(scenario))
    capsys.readouterr()
    assert main(["plot", str(out)]) == 0
    assert (out / "figures" / "a.png").exists()
    assert not list(tmp_path.parent.glob("x.png")) and not (tmp_path / "x.png").exists()
    summary = (out / "summary.csv").read_text()
    (out / "summary.csv").write_text(summary.replace("\na,", "\n../x,", 1))
    rc = main(["plot", str(out)])
    _one_line(capsys, rc, r"summary\.csv: column 'scenario_id': '\.\./x' is not a safe name")

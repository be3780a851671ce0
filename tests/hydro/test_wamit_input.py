"""WAMIT input as a user gives it: a heave .1 without hydrostatics or without its .3, a
period given twice, and the full precision of the files the package writes."""

import numpy as np
import pytest

from floatover_fmu.errors import DatabaseError
from floatover_fmu.hydro.load import load_database
from floatover_fmu.hydro.wamit import read_wamit, read_wamit_dofs, write_wamit, write_wamit_dofs
from orchestrator.cli import main


@pytest.fixture
def barge_wamit(tmp_path):
    """The shipped heave barge written as WAMIT .1, .3 and .hst."""
    return write_wamit(load_database("barge"), tmp_path / "barge")


def _batch(tmp_path, capsys, hydro, extra=""):
    csv = tmp_path / "s.csv"
    csv.write_text(
        "scenario_id,system,hydro,cutoff,wave_height,wave_period,n_periods" + extra[0] + "\n"
        f"w,one_body,{hydro},1.3,1.5,13,4" + extra[1] + "\n"
        if extra
        else "scenario_id,system,hydro,cutoff,wave_height,wave_period,n_periods\n"
        f"w,one_body,{hydro},1.3,1.5,13,4\n"
    )
    rc = main(["batch", str(csv), "--out", str(tmp_path / "out"), "--no-plot", "--quiet"])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err.strip().splitlines()


def test_written_files_keep_every_digit(barge_wamit):
    """17 significant digits: read back, the coefficients equal the database's to the
    round-off of the period's 2 pi / omega (a few 1e-16), and K33 and A(inf) exactly."""
    db, back = load_database("barge"), read_wamit(barge_wamit[0])
    for name in ("omega", "added_mass", "radiation_damping", "excitation_force"):
        a, b = getattr(db, name), getattr(back, name)
        assert np.max(np.abs(a - b)) <= 1e-15 * np.max(np.abs(a)), name
    assert back.added_mass_inf == db.added_mass_inf
    assert back.hydrostatic_stiffness == pytest.approx(db.hydrostatic_stiffness, rel=1e-15)


def test_a_run_from_the_written_files_equals_the_shipped_one(tmp_path, barge_wamit):
    """The same label, impact count and peak: the peak within 1e-8 relative (the inputs
    differ by round-off, ~1e-16, which the radiation fit's SVD and balanced truncation
    amplify to the 2e-9 measured)."""
    from orchestrator.scenario.run import run_scenario

    common = dict(cutoff=1.3, wave_height=1.5, wave_period=13.0, n_periods=10)
    from floatover_fmu.models.scenario import Scenario

    _, a = run_scenario(Scenario("one_body", hydro=str(barge_wamit[0]), **common))
    _, b = run_scenario(Scenario("one_body", hydro="barge", **common))
    assert a["motion"] == b["motion"] and a["impact_count"] == b["impact_count"] > 0
    assert a["max_lmu_force"] == pytest.approx(b["max_lmu_force"], rel=1e-8)


def test_a_heave_1_without_hydrostatics_names_k_hydrostatic(tmp_path, capsys, barge_wamit):
    barge_wamit[0].with_suffix(".hst").unlink()
    rc, lines = _batch(tmp_path, capsys, barge_wamit[0])
    assert rc == 1 and len(lines) == 1
    assert "column 'k_hydrostatic': required:" in lines[0] and "holds no hydrostatic" in lines[0]
    # with K33 given the row runs
    rc, _ = _batch(tmp_path, capsys, barge_wamit[0], (",k_hydrostatic", ",9.28e7"))
    assert rc == 0


def test_a_missing_3_is_found_in_validation(tmp_path, capsys, barge_wamit):
    barge_wamit[1].unlink()  # the .3
    rc, lines = _batch(tmp_path, capsys, barge_wamit[0])
    assert rc == 1 and len(lines) == 1
    assert "column 'hydro'" in lines[0] and "holds no wave excitation" in lines[0]
    assert not (tmp_path / "out" / "summary.csv").exists()


def test_a_period_given_twice_is_refused(tmp_path, barge_wamit):
    p1 = barge_wamit[0]
    lines = p1.read_text().splitlines()
    p1.write_text("\n".join(lines + [lines[3]]) + "\n")
    with pytest.raises(
        DatabaseError, match=rf"line {len(lines) + 1}: period .* given again \(first on line 4\)"
    ):
        read_wamit(p1)


def test_a_period_given_twice_in_the_3_is_refused(tmp_path, barge_wamit):
    p3 = barge_wamit[1]
    lines = p3.read_text().splitlines()
    p3.write_text("\n".join(lines + [lines[0]]) + "\n")
    with pytest.raises(DatabaseError, match="given again"):
        read_wamit(barge_wamit[0])


def test_heave_roll_pitch_files_refuse_a_repeated_period(tmp_path):
    from floatover_fmu.hydro.multidof import read_multidof

    paths = write_wamit_dofs(read_multidof("barge_3dof"), tmp_path / "b3")
    lines = paths[0].read_text().splitlines()
    paths[0].write_text("\n".join(lines + [lines[20]]) + "\n")
    with pytest.raises(DatabaseError, match="given again"):
        read_wamit_dofs(paths[0])


# -- ULEN, rho and g: floatover hydro convert -----------------------------------------------


def test_convert_applies_wamit_non_dimensionalisation(tmp_path):
    """Files written with ULEN = 1 m, rho = 1025 and g = 9.81, converted with ULEN = 2 m,
    rho = 1000 and g = 9.80665: every coefficient scales as the WAMIT manual's section 4
    says, A and B by rho L^(3+k), X by rho g L^(2+k_i), C by rho g L^(2+k) (k the rotational
    modes among the indices), to the 17 digits the files hold (1e-14 relative)."""
    from floatover_fmu.hydro.convert import wamit_to_netcdf
    from floatover_fmu.hydro.multidof import read_multidof

    db = read_multidof("barge_3dof")
    write_wamit_dofs(db, tmp_path / "b3")
    wamit_to_netcdf(
        tmp_path / "b3.1", tmp_path / "b3.nc", dofs="heave_roll_pitch", ulen=2.0, rho=1000.0,
        g=9.80665,
    )  # fmt: skip
    got = read_multidof(tmp_path / "b3.nc")
    k = np.array([0, 1, 1])  # rotational: heave 0, roll 1, pitch 1
    pair = k[:, None] + k[None, :]
    radiation = 1000.0 / 1025.0 * 2.0 ** (3 + pair)
    force = 1000.0 * 9.80665 / (1025.0 * 9.81) * 2.0 ** (2 + k)
    restoring = 1000.0 * 9.80665 / (1025.0 * 9.81) * 2.0 ** (2 + pair)
    np.testing.assert_allclose(got.omega, db.omega, rtol=1e-14)
    for name, scale in (
        ("added_mass", radiation),
        ("radiation_damping", radiation),
        ("added_mass_inf", radiation),
        ("excitation_force", force),
        ("hydrostatic_stiffness", restoring),
    ):
        a, b = getattr(got, name), scale * getattr(db, name)
        assert np.abs(a - b).max() <= 1e-14 * np.abs(b).max(), name
    assert (got.rho, got.g) == (1000.0, 9.80665)


def test_convert_gives_the_database_back(tmp_path, capsys, barge_wamit):
    """The shipped heave barge written as WAMIT files and converted (CLI) reads back as the
    shipped database to the files' round-off (1e-15 of each coefficient's largest value),
    with the same hydrostatics and, through --cutoff, a recommended cut-off."""
    out = tmp_path / "barge.nc"
    rc = main(["hydro", "convert", str(barge_wamit[0]), "--out", str(out), "--cutoff", "1.3"])
    assert rc == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"{out}: Heave at 50 frequencies") and "ULEN 1 m" in line, line
    db, back = load_database("barge"), load_database(out)
    for name in ("omega", "added_mass", "radiation_damping", "excitation_force"):
        a, b = getattr(back, name), getattr(db, name)
        assert np.abs(a - b).max() <= 1e-15 * np.abs(b).max(), name
    assert back.added_mass_inf == db.added_mass_inf
    assert back.hydrostatic_stiffness == pytest.approx(db.hydrostatic_stiffness, rel=1e-15)
    assert back.recommended_cutoff == 1.3


@pytest.mark.parametrize(
    "remove, extra, expected",
    [
        (".hst", [], "no such WAMIT .hst file (heave need it)"),
        (".3", [], "no such WAMIT .3 file"),
        (None, ["--ulen", "-2"], "argument --ulen: expected a finite number > 0, got -2"),
    ],
)
def test_convert_input_errors_are_one_line(tmp_path, capsys, barge_wamit, remove, extra, expected):
    if remove:
        barge_wamit[0].with_suffix(remove).unlink()
    try:
        rc = main(
            ["hydro", "convert", str(barge_wamit[0]), "--out", str(tmp_path / "x.nc"), *extra]
        )
    except SystemExit as exc:  # a usage error, from argparse
        rc = exc.code
    err = capsys.readouterr().err.strip()
    assert rc in (1, 2) and len(err.splitlines()) == 1 and expected in err, err
    assert not (tmp_path / "x.nc").exists()

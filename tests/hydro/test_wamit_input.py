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

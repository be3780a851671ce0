"""The wave excitation between the database's frequencies against direct capytaine solves
at those frequencies (``tests/fixtures/offgrid_excitation.json``, made by
``tests/fixtures/make_offgrid_excitation.py`` on the shipped barge's mesh and lid: eight
frequencies half-way between the database's, T = 3.5 to 14 s, at 90, 135 and 180 deg).

The bound is the issue's: each DOF within 2 % of the direct value, or within 1 % of that
DOF's largest value over the headings where it is small (roll in head seas is zero by
symmetry). The linear interpolation of magnitude and phase it replaces misses it by up to
a factor 2.7 (shown below, so that the fixture is known to be able to fail).
"""

import json
from pathlib import Path

import numpy as np
import pytest

from floatover_fmu.hydro.load import load_database
from floatover_fmu.hydro.multidof import read_multidof

FIXTURE = json.loads(
    (Path(__file__).resolve().parents[1] / "fixtures" / "offgrid_excitation.json").read_text()
)
OMEGA = np.array(FIXTURE["omega"])
HEADINGS = FIXTURE["headings"]


def _direct():
    """(omega, heading, dof) complex excitation of the direct solves."""
    return np.array(
        [
            np.array(s["excitation_re"]) + 1j * np.array(s["excitation_im"])
            for s in FIXTURE["solutions"]
        ]
    )


def _ratio(got, ref):
    """|got - ref| over the bound: 2 % of |ref|, or 1 % of the DOF's largest |ref|."""
    big = np.abs(ref).max(axis=(0, 1))
    return np.abs(got - ref) / np.maximum(0.02 * np.abs(ref), 0.01 * big)


def test_heave_roll_pitch_excitation_between_frequencies():
    db = read_multidof("barge_3dof")
    assert not np.isin(OMEGA, db.omega).any()  # every one lies between the database's
    ref = _direct()
    got = np.stack([db.excitation(OMEGA, h) for h in HEADINGS], axis=1)
    ratio = _ratio(got, ref)
    assert ratio.max() < 1.0, np.round(ratio, 2)


def test_linear_magnitude_and_phase_missed_it():
    """What the fixture catches: magnitude and unwrapped phase interpolated linearly."""
    db = read_multidof("barge_3dof")
    ref = _direct()
    got = np.empty_like(ref)
    for h, heading in enumerate(HEADINGS):
        x = db.excitation_force[:, list(db.headings).index(heading), :]
        for i in range(3):
            mag = np.interp(OMEGA, db.omega, np.abs(x[:, i]))
            phase = np.interp(OMEGA, db.omega, np.unwrap(np.angle(x[:, i])))
            got[:, h, i] = mag * np.exp(1j * phase)
    assert _ratio(got, ref).max() > 2.0  # 2.73


def test_heave_database_between_frequencies():
    """The heave database (the same barge and grid, head seas): its excitation between
    frequencies within 2 % of the heave-roll-pitch fixture's head-sea heave force (two
    databases of one mesh: on their common grid they agree to 1e-6)."""
    from floatover_fmu.models.excitation import excitation_per_unit_amplitude

    db = load_database("barge")
    ref = _direct()[:, HEADINGS.index(180.0), 0]
    magnitude, phase = excitation_per_unit_amplitude(db, OMEGA)
    got = magnitude * np.exp(1j * phase)
    assert np.abs(got - ref).max() / np.abs(ref).max() < 0.01
    assert np.all(np.abs(got - ref) < np.maximum(0.02 * np.abs(ref), 0.01 * np.abs(ref).max()))


@pytest.mark.parametrize("heading", [90.0, 135.0, 180.0])
def test_the_data_at_the_database_frequencies(heading):
    """On the grid the interpolation returns the database's values exactly."""
    db = read_multidof("barge_3dof")
    x = db.excitation_force[:, list(db.headings).index(heading), :]
    assert np.array_equal(db.excitation(db.omega, heading), x)


def test_the_spline_is_scipys():
    """The spline written in floatover_fmu.hydro.interpolation equals scipy's not-a-knot
    CubicSpline to round-off (1e-12 of the data), on the barge's excitation and on four
    unevenly spaced points (where it is the one cubic through them)."""
    from scipy.interpolate import CubicSpline

    from floatover_fmu.hydro.interpolation import spline

    db = read_multidof("barge_3dof")
    for grid, y in (
        (db.omega, db.excitation_force[:, 3, 0]),
        (np.array([0.1, 0.3, 0.4, 0.9]), np.array([1.0, 2j, -1.0, 3.0])),
    ):
        w = np.linspace(grid[0], grid[-1], 997)
        ref = CubicSpline(grid, y.real)(w) + 1j * CubicSpline(grid, y.imag)(w)
        assert np.abs(spline(grid, y, w) - ref).max() <= 1e-12 * np.abs(y).max()


def _coarse_errors():
    """(actual, estimated) relative errors of the excitation of the barge's database with
    every second frequency (0.1 rad/s apart, each of the two halves) against the direct
    solves, at the fixture's frequencies below 1.5 rad/s, relative to the force or to a
    tenth of the DOF's largest force."""
    from floatover_fmu.hydro.interpolation import interpolate, interpolation_error

    db, ref = read_multidof("barge_3dof"), _direct()
    big = np.abs(ref).max(axis=(0, 1))
    actual, estimated = [], []
    for start in (0, 1):
        w = db.omega[start::2]
        sel = (OMEGA > w[0]) & (OMEGA < w[-1]) & (OMEGA < 1.5)
        for h, heading in enumerate(HEADINGS):
            x = db.excitation_force[start::2, list(db.headings).index(heading), :]
            scale = np.maximum(np.abs(ref[sel, h, :]), 0.1 * big)
            got = interpolate(w, x, OMEGA[sel], db.g)
            actual.append(np.abs(got - ref[sel, h, :]) / scale)
            estimated.append(interpolation_error(w, x, OMEGA[sel], db.g) / scale)
    return np.concatenate(actual).ravel(), np.concatenate(estimated).ravel()


def test_the_resolution_estimate_on_a_coarser_grid():
    """Halve the barge's grid and the interpolation errs by up to ~10 %: the estimate from
    the data alone (the spline through every second frequency at the ones it skips, over
    16) flags most errors above 1 % (34 of 37 measured; 85 % asked) and is neither biased
    low nor high (median estimate over error 0.98 measured where the error is above 0.5 %;
    0.5 to 2 asked: a wrong power of the step, 2^4 -> 2^2 or 2^6, leaves that band)."""
    actual, estimated = _coarse_errors()
    above = actual > 0.01
    assert above.sum() >= 20  # the halved grid does err
    assert np.mean(estimated[above] > 0.01) >= 0.85
    sized = actual > 0.005
    assert 0.5 < np.median(estimated[sized] / actual[sized]) < 2.0


def test_a_coarse_grid_warns_in_one_line(recwarn):
    """The run's check names the database, the period, the heading and the DOF; on the
    shipped grid the same wave is quiet."""
    from floatover_fmu.hydro.interpolation import check_resolution

    db = read_multidof("barge_3dof")
    h = list(db.headings).index(135.0)
    omega = 2 * np.pi / 6.0
    worst = check_resolution(
        "barge_3dof.nc",
        db.omega,
        db.excitation_force[:, h],
        [omega],
        db.g,
        heading=135.0,
        dofs=db.dofs,
    )
    assert worst < 0.01 and not recwarn.list
    worst = check_resolution(
        "coarse.nc",
        db.omega[::2],
        db.excitation_force[::2, h],
        [omega],
        db.g,
        heading=135.0,
        dofs=db.dofs,
    )
    assert worst > 0.01 and len(recwarn.list) == 1
    line = str(recwarn.list[0].message)
    assert (
        "\n" not in line and line.startswith("coarse.nc: ") and "T = 6 s, heading 135 deg" in line
    )


def test_an_irregular_sea_checks_its_energetic_components(recwarn):
    """Components below a tenth of the largest amplitude are not checked: a coarse grid
    that errs at short periods warns for a sea whose energy lies there, not for one whose
    short-period tail is small."""
    from floatover_fmu.hydro.interpolation import check_resolution

    db = read_multidof("barge_3dof")
    h = list(db.headings).index(135.0)
    w, x = db.omega[::2], db.excitation_force[::2, h]
    omega = np.linspace(0.4, 1.1, 40)
    swell = np.exp(-(((omega - 0.45) / 0.03) ** 2))  # energy at 14 s only
    check_resolution("coarse.nc", w, x, omega, db.g, heading=135.0, dofs=db.dofs, amplitude=swell)
    assert not recwarn.list
    check_resolution("coarse.nc", w, x, omega, db.g, heading=135.0, dofs=db.dofs)
    assert len(recwarn.list) == 1

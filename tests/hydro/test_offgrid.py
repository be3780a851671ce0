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

"""The linear barge (no contact) against the frequency-domain RAO (Fig. 9)."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from floatover_fmu.hydro import load_database
from floatover_fmu.models.defaults import TABLE1
from floatover_fmu.models.excitation import excitation_per_unit_amplitude
from floatover_fmu.models.reference import run_reference


@pytest.mark.parametrize("period", [5.0, 10.0, 15.0, 20.0])
def test_steady_amplitude_matches_rao(period):
    """Steady heave amplitude of the Cummins model within 1 % of
    |F| / |K - w^2 (M + A(w)) + i w B(w)| with the BEM A(w), B(w) at the wave frequency (the
    issue's acceptance). The difference is the state-space model's fit error (< 1 % of the
    peaks of A and B) and the cubic interpolation of A and B between the data's 0.05 rad/s
    steps; the force is the run's own (the excitation between frequencies is checked against
    direct solves in tests/hydro/test_offgrid.py). The amplitude is sqrt(2 mean z^2) over
    whole periods, exact for a sampled sinusoid."""
    db = load_database("barge")
    rec = run_reference(
        {
            "system": "one_body",
            "wave_period": period,
            "wave_height": 1.0,
            "k_lmu": 0.0,
            "n_periods": 10,
            "transient_periods": 150,
        }
    )
    z = rec.series["z"].to_numpy()[:-1]
    amplitude = np.sqrt(2 * np.mean(z**2))
    w = 2 * np.pi / period
    a_w = CubicSpline(db.omega, db.added_mass)(w)
    b_w = CubicSpline(db.omega, db.radiation_damping)(w)
    force = excitation_per_unit_amplitude(db, w)[0] * 0.5
    mass = TABLE1["m_barge"] + TABLE1["m_deck"]
    rao = force / abs(db.hydrostatic_stiffness - w**2 * (mass + a_w) + 1j * w * b_w)
    assert amplitude == pytest.approx(rao, rel=0.01)

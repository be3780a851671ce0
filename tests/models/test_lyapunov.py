"""The largest Lyapunov exponent separates chaos from periodic motion (Fig. 7)."""

import numpy as np

from floatover_fmu.models import systems
from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.lyapunov import largest_lyapunov


def _estimate(omega, x0):
    system = systems.andreaus(systems.Andreaus(), WaveExcitation.harmonic_force(1.4881, omega))
    period = 2 * np.pi / omega
    return largest_lyapunov(system, x0, period, period / 64, periods=300, transient=300)


def test_chaotic_andreaus_is_positive():
    """omega = 2.176, the paper's chaotic case: a clearly positive exponent (> 0.02 1/s;
    measured +0.08 to +0.09, while the periodic case below is < -0.03)."""
    assert _estimate(2.176, [0.0, 0.0]) > 0.02


def test_periodic_andreaus_is_negative():
    """omega = 3.75 from x0 = 1.5: a stable P3-I1 orbit, so the exponent is negative."""
    assert _estimate(3.75, [1.5, 0.0]) < -0.02

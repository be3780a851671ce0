"""Extreme statistics with realisations that have no contact (a mixture), the level of a
non-exceedance probability and p_exceed over the exposure, on constructed data with known
answers (DESIGN.md section 7)."""

import math

import numpy as np
import pytest
from scipy.stats import gumbel_r

from orchestrator.study.extremes import fit_mixture, group_statistics, gumbel_mle

HOUR = 3600.0


def _stats(maxima, **kw):
    return group_statistics(
        maxima, [m for m in maxima if m > 0], [HOUR] * len(maxima), 3 * HOUR, **kw
    )


def test_the_mixture_mpm_is_the_mode_of_its_law():
    """Five realisations without contact and 5, 6, 7, 8, 9: the 3-hour MPM is 6.98 (the
    zeros fitted as maxima would give 4.94, below every contact maximum), the mode of
    (p0 + (1 - p0) G)^3 found on a grid of 1e-5 to within its spacing."""
    maxima = [0.0] * 5 + [5.0, 6.0, 7.0, 8.0, 9.0]
    s = _stats(maxima)
    assert s["flag"] == "" and s["p_no_contact"] == 0.5
    assert s["mpm"] == pytest.approx(6.98, abs=5e-3)
    u, b = (float(v[0]) for v in gumbel_mle([5.0, 6.0, 7.0, 8.0, 9.0]))
    x = np.arange(0.5, 20.0, 1e-5)
    cdf = (0.5 + 0.5 * gumbel_r.cdf(x, u, b)) ** 3
    mode = x[np.argmax(np.gradient(cdf, x))]
    assert s["mpm"] == pytest.approx(mode, abs=2e-5)
    assert s["mpm_lo"] < s["mpm"] < s["mpm_hi"]


def test_p_exceed_and_levels_are_over_the_exposure():
    """p_exceed = 1 - (p0 + (1 - p0) G(L))^k and the level q is the x with
    (p0 + (1 - p0) G(x))^k = q, to round-off; a level below the no-contact probability
    p0^k is 0."""
    maxima = [0.0] * 3 + [4.0, 5.5, 6.0, 7.5, 8.0, 9.5, 11.0]
    s = _stats(maxima, limit=8.0, level=0.9)
    fit = fit_mixture(maxima, 3.0)
    h = 0.3 + 0.7 * gumbel_r.cdf(8.0, fit.location, fit.scale)
    assert s["p_exceed"] == pytest.approx(1 - h**3, rel=1e-12)
    back = (0.3 + 0.7 * gumbel_r.cdf(s["level_value"], fit.location, fit.scale)) ** 3
    assert back == pytest.approx(0.9, rel=1e-12)
    assert fit.level(0.3**3 * 0.99) == 0.0


def test_all_in_contact_is_the_plain_gumbel_law():
    """Without zeros the mixture is the Gumbel law: MPM u + b ln k, p_exceed 1 - G^k."""
    maxima = [4.0, 5.5, 6.0, 7.5, 8.0, 9.5, 11.0, 6.5]
    s = _stats(maxima, limit=10.0)
    u, b = (float(v[0]) for v in gumbel_mle(maxima))
    assert s["mpm"] == pytest.approx(u + b * math.log(3.0), rel=1e-12)
    assert s["p_exceed"] == pytest.approx(1 - gumbel_r.cdf(10.0, u, b) ** 3, rel=1e-10)


def test_fewer_than_two_distinct_contact_maxima_are_empirical_and_say_so():
    """Nine realisations without contact and one at 5: no law is fitted (few_contacts),
    the MPM is the largest maximum and p_exceed the empirical probability per hour over
    the three hours: 1 - 0.9^3 = 0.271 for a limit of 4 (where the fraction per hour,
    0.1, was reported before)."""
    s = _stats([0.0] * 9 + [5.0], limit=4.0)
    assert s["flag"] == "few_contacts"
    assert s["mpm"] == 5.0
    assert s["p_exceed"] == pytest.approx(1 - 0.9**3, rel=1e-12)

"""Eq. (5) against a closed form, and the tail fit."""

import numpy as np
import pytest

from floatover_fmu.errors import IdentificationError
from floatover_fmu.hydro.irf import Tail, _filon_cos, impulse_response

A, B = 0.5, 2.0  # K(t) = exp(-A t) cos(B t)


def kernel(t):
    return np.exp(-A * t) * np.cos(B * t)


def cosine_transform(w):
    """B(w) = int_0^inf K(t) cos(w t) dt for the kernel above, in closed form."""
    return 0.5 * (A / (A**2 + (w - B) ** 2) + A / (A**2 + (w + B) ** 2))


def test_closed_form_kernel_recovered():
    """From B(w) sampled every 0.05 rad/s up to a cut-off of 20 rad/s, eq. (5) with its fitted
    tail gives K(t) back to 1e-3 of K(0) (the issue's acceptance). The error budget: the
    tail beyond 20 rad/s carries 2/pi * A/20 = 1.6e-2 of K(0) and the fitted power law is
    within a few per cent of it; PCHIP interpolation of a peak 0.5 rad/s wide on a 0.05 grid
    is good to ~1e-4."""
    w = np.arange(0.0, 20.0 + 1e-9, 0.05)
    t = np.linspace(0.0, 20.0, 401)
    irf = impulse_response(w, cosine_transform(w), t, cutoff=20.0)
    assert np.max(np.abs(irf.h - kernel(t))) < 1e-3
    # the fitted tail is the known asymptote A / w^2
    assert irf.tail.p == pytest.approx(2.0, abs=0.1)


def test_tail_matters():
    """Without the tail (B = 0 beyond a low cut-off of 8 rad/s) K(0) is off by the missing
    area 2/pi * int_8^inf B = 0.04; the fitted tail removes most of it. Not all: at 8 rad/s
    this B is still 4b^2/w^2 = 25 % away from its w^-2 asymptote, so the local power law fitted
    there (p ~ 2.5) under-estimates the far tail; at least a 3x gain is what that leaves."""
    w = np.arange(0.0, 8.0 + 1e-9, 0.05)
    t = np.array([0.0, 0.1, 0.2])
    with_tail = impulse_response(w, cosine_transform(w), t, cutoff=8.0)
    no_tail = impulse_response(
        w,
        cosine_transform(w),
        t,
        cutoff=8.0,
        tail=Tail(cutoff=8.0, beta=0.0, p=2.0, fit_band=(8.0, 8.0)),
    )
    err_with = np.abs(with_tail.h - kernel(t)).max()
    err_without = np.abs(no_tail.h - kernel(t)).max()
    assert err_without > 0.03
    assert err_with < err_without / 3


def test_filon_is_exact_for_fast_oscillation():
    """A triangle B(w) on a coarse grid has a closed-form cosine transform
    (2 cos t - 1 - cos 2t) / t^2, and Filon integration stays exact to round-off even where
    cos(w t) turns many times within one data interval."""
    w = np.array([0.0, 1.0, 2.0, 3.0])
    b = np.array([0.0, 1.0, 0.0, 0.0])
    t = np.array([0.0, 1e-4, 0.5, 7.3, 41.0, 100.0])
    safe = np.where(t == 0, 1.0, t)
    exact = np.where(t == 0, 1.0, (2 * np.cos(t) - 1 - np.cos(2 * t)) / safe**2)
    np.testing.assert_allclose(_filon_cos(w, b, t), exact, rtol=1e-9, atol=1e-13)


def test_cutoff_outside_data():
    w = np.linspace(0.1, 2.0, 20)
    with pytest.raises(IdentificationError, match=r"cutoff=3 rad/s must lie in the data's range"):
        impulse_response(w, cosine_transform(w), np.arange(3.0), cutoff=3.0)

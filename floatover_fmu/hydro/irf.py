"""Radiation impulse response h(t) from the damping B(omega), eq. (5).

    h(t) = 2/pi [ int_0^s B(w) cos(w t) dw + int_s^inf B_a(w) cos(w t) dw ]

The data part uses B interpolated by a shape-preserving cubic (PCHIP) on a fine
grid, with ``B(0) = 0`` prepended, and integrates each linear piece against
``cos(w t)`` exactly (Filon's rule), so the result does not depend on how
finely ``t`` oscillates against the data grid. The tail is the power law
``B_a(w) = beta * w**-p``, fitted (p and beta by least squares in log-log) on
the last part of the data below the cut-off s and made continuous at s; it is
integrated the same way on a geometric grid out to where its remaining
integral is below 1e-9 of the total.

References
----------
Ogilvie, T.F. (1964). Recent progress toward the understanding and prediction
of ship motions. 5th Symposium on Naval Hydrodynamics.
Greenhow, M. (1986). High- and low-frequency asymptotic consequences of the
Kramers-Kronig relations. J. Eng. Math. 20, 293-306.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from floatover_fmu.errors import IdentificationError

#: bounds of the fitted tail exponent: p > 1 keeps h(0) finite
TAIL_EXPONENT_BOUNDS = (1.5, 12.0)


@dataclass(frozen=True)
class Tail:
    """Asymptotic damping ``B_a(w) = beta * w**-p`` beyond the cut-off.

    Attributes
    ----------
    cutoff : float
        s [rad/s].
    beta : float
        [N s/m (rad/s)^p].
    p : float
        Decay exponent [-].
    fit_band : tuple of float
        Frequencies the fit used [rad/s].
    """

    cutoff: float
    beta: float
    p: float
    fit_band: tuple[float, float]

    def __call__(self, omega):
        return self.beta * np.asarray(omega, dtype=float) ** (-self.p)


def fit_tail(omega, damping, cutoff, band_fraction=0.3):
    """Fit the power-law tail on ``[(1 - band_fraction) s, s]`` (at least 3 points).

    Parameters
    ----------
    omega, damping : ndarray
        Frequencies [rad/s] and B [N s/m].
    cutoff : float
        s [rad/s].
    band_fraction : float
        Width of the fit band relative to s.
    """
    omega, damping = np.asarray(omega, float), np.asarray(damping, float)
    inside = omega <= cutoff * (1 + 1e-12)
    lo = (1 - band_fraction) * cutoff
    band = inside & (omega >= lo)
    if band.sum() < 3:
        band = np.zeros_like(inside)
        band[np.flatnonzero(inside)[-3:]] = True
    w, b = omega[band], damping[band]
    if np.any(b <= 0):
        raise IdentificationError(
            f"radiation_damping must be > 0 near the cut-off s={cutoff:g} "
            "rad/s to fit the tail of eq. (5); lower the cut-off"
        )
    slope = np.polyfit(np.log(w), np.log(b), 1)[0]
    p = float(np.clip(-slope, *TAIL_EXPONENT_BOUNDS))
    from scipy.interpolate import PchipInterpolator

    b_s = float(PchipInterpolator(omega, damping)(cutoff))
    return Tail(
        cutoff=float(cutoff), beta=b_s * cutoff**p, p=p, fit_band=(float(w[0]), float(w[-1]))
    )


def _filon_cos(w, f, t):
    """int f(w) cos(w t) dw for f linear on each [w_k, w_k+1], exactly; t is 1-D."""
    t = np.asarray(t, float)[:, None]
    w0, w1 = w[:-1][None, :], w[1:][None, :]
    f0, f1 = f[:-1][None, :], f[1:][None, :]
    dw = w1 - w0
    slope = (f1 - f0) / dw
    small = np.abs(t * dw) < 1e-3
    ts = np.where(small, 1.0, t)
    # int (f0 + slope (w - w0)) cos(w t) dw = [f sin(wt)/t + slope cos(wt)/t^2]
    exact = (f1 * np.sin(w1 * ts) - f0 * np.sin(w0 * ts)) / ts + slope * (
        np.cos(w1 * ts) - np.cos(w0 * ts)
    ) / ts**2
    # small t dw: midpoint expansion to 2nd order keeps full precision
    wm, fm = 0.5 * (w0 + w1), 0.5 * (f0 + f1)
    c, s = np.cos(wm * t), np.sin(wm * t)
    approx = dw * (fm * c * (1 - (t * dw) ** 2 / 24) - slope * s * t * dw**2 / 12)
    return np.where(small, approx, exact).sum(axis=1)


@dataclass(frozen=True)
class ImpulseResponse:
    """Samples of h(t) [N/m] (force per unit velocity per second) with how they were made."""

    t: np.ndarray
    h: np.ndarray
    tail: Tail

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


def impulse_response(
    omega, damping, t, cutoff=None, *, tail: Tail | None = None, points_per_interval=16
):
    """h(t) by eq. (5).

    Parameters
    ----------
    omega : ndarray
        Frequencies of the data [rad/s], increasing.
    damping : ndarray
        B(omega) [N s/m].
    t : ndarray
        Times [s].
    cutoff : float, optional
        s [rad/s]; default the last frequency.
    tail : Tail, optional
        A tail to use instead of fitting one.
    points_per_interval : int
        Refinement of the data grid for the interpolated B.

    Returns
    -------
    ImpulseResponse
    """
    omega, damping = np.asarray(omega, float), np.asarray(damping, float)
    cutoff = float(omega[-1] if cutoff is None else cutoff)
    if not omega[0] < cutoff <= omega[-1] * (1 + 1e-12):
        raise IdentificationError(
            f"cutoff={cutoff:g} rad/s must lie in the data's range "
            f"({omega[0]:g}, {omega[-1]:g}] rad/s"
        )
    tail = tail or fit_tail(omega, damping, cutoff)
    if omega[0] > 0:
        omega, damping = np.r_[0.0, omega], np.r_[0.0, damping]
    from scipy.interpolate import PchipInterpolator

    spline = PchipInterpolator(omega, damping)
    inside = omega[omega < cutoff]
    grid = np.unique(
        np.r_[
            np.linspace(
                inside[:-1], inside[1:], points_per_interval, endpoint=False, axis=1
            ).ravel()
            if inside.size > 1
            else [],
            inside,
            cutoff,
        ]
    )
    h = _filon_cos(grid, spline(grid), t)
    # tail on a geometric grid (Filon is exact for linear pieces whatever t is, so the grid
    # need only follow the power law's curvature) up to where the remainder
    # beta W^(1-p)/(p-1) is below 1e-9 of the whole integral of B
    total = np.trapezoid(spline(grid), grid) + tail.beta * cutoff ** (1 - tail.p) / (tail.p - 1)
    w_end = 2 * cutoff
    while tail.beta * w_end ** (1 - tail.p) / (tail.p - 1) > 1e-9 * total and w_end < 1e6 * cutoff:
        w_end *= 2
    if tail.beta > 0:
        wt = cutoff * (w_end / cutoff) ** np.linspace(0.0, 1.0, 1000)
        h += _filon_cos(wt, tail(wt), t)
    return ImpulseResponse(t=np.asarray(t, float), h=2.0 / np.pi * h, tail=tail)


def default_time_grid(
    omega, damping, cutoff, *, rel_level=2e-3, max_samples=400, nyquist_factor=6.0
):
    """Sampling for h(t): dt resolves the cut-off (pi/dt = 6 s), length covers the decay.

    The length is 1.5 times the last time |h| exceeds ``rel_level`` of its peak,
    found on a coarse trial grid.
    """
    dt = np.pi / (nyquist_factor * cutoff)
    trial = impulse_response(omega, damping, np.arange(0, 500) * dt * 8, cutoff)
    above = np.flatnonzero(np.abs(trial.h) > rel_level * np.abs(trial.h).max())
    t_end = 1.5 * trial.t[above[-1]] if above.size else 100 * dt
    n = int(min(max_samples, max(40, np.ceil(t_end / dt))))
    dt = max(dt, t_end / n)
    return np.arange(n) * dt


def estimate_added_mass_inf(omega, added_mass, irf: ImpulseResponse, cutoff=None):
    """A(inf) [kg] from eq. (3a), averaged over the data below the cut-off.

    ``A(inf) = A(w) + 1/w int_0^T h(t) sin(w t) dt`` (trapezoid on the IRF samples).
    """
    omega, added_mass = np.asarray(omega, float), np.asarray(added_mass, float)
    cutoff = omega[-1] if cutoff is None else cutoff
    use = (omega <= cutoff) & (omega >= 0.2 * cutoff)
    w = omega[use]
    integral = np.trapezoid(irf.h[None, :] * np.sin(w[:, None] * irf.t[None, :]), irf.t, axis=1)
    return float(np.median(added_mass[use] + integral / w))

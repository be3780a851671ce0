"""Extreme statistics of irregular-sea runs (DESIGN.md section 6).

* The maxima of independent realisations of duration D are fitted by a Gumbel law
  (location u, scale b; maximum likelihood, ``scipy.stats.gumbel_r``). The maximum over an
  exposure E = k D is then Gumbel with the same scale and location u + b ln k: its mode,
  the most probable maximum (MPM), is ``u + b ln k``, and the probability that it exceeds a
  limit L is ``1 - F(L)^k``. The MPM's bounds come from a parametric bootstrap (a fixed
  seed): samples of the same size are drawn from the fitted law and fitted again.
* A second estimate fits a two-parameter Weibull law, by maximum likelihood, to the peaks
  above their 80th percentile (the likelihood of a Weibull law truncated at that threshold),
  and takes the level that the expected number of peaks in E exceeds once:
  ``N_E P(X > x) = 1``, with ``P(X > x) = 0.2 S(x) / S(threshold)``.
* When fewer than half of the realisations have any contact, no law is fitted: the
  empirical maximum is reported and the group flagged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the quantities whose extremes are estimated, with their unit
QUANTITIES = {
    "lmu_force": "N",
    "dsu_force": "N",
    "impact_velocity": "m/s",
    "penetration": "m",
}
TAIL_QUANTILE = 0.8


@dataclass(frozen=True)
class GumbelFit:
    """A Gumbel law of per-realisation maxima and its MPM over an exposure of k durations."""

    location: float
    scale: float
    k: float
    mpm: float
    mpm_lo: float
    mpm_hi: float

    def p_exceed(self, limit) -> float:
        """Probability that the maximum over the exposure exceeds ``limit``."""
        if self.scale <= 0:  # equal maxima: a step at the location
            return float(limit < self.location)
        # log F(L) = -exp(-(L - u) / b), so 1 - F^k = -expm1(-k exp(-(L - u) / b)),
        # without the overflow of exp for a limit far below the law
        z = min(-(limit - self.location) / self.scale, 700.0)
        return float(-np.expm1(-self.k * np.exp(z)))


def fit_gumbel(maxima, k, *, confidence=0.9, n_boot=1000, seed=0) -> GumbelFit:
    """The Gumbel fit of ``maxima`` (one per realisation) and the MPM over ``k`` durations,
    with ``confidence`` bounds from a parametric bootstrap of ``n_boot`` samples."""
    from scipy.stats import gumbel_r

    x = np.asarray(maxima, float)
    if x.size < 2 or np.ptp(x) == 0:
        value = float(x.max()) if x.size else math.nan
        return GumbelFit(value, 0.0, k, value, value, value)
    u, b = (float(v[0]) for v in gumbel_mle(x))  # scipy.stats.gumbel_r.fit's MLE, to 1e-13
    mpm = u + b * math.log(k)
    rng = np.random.default_rng(seed)
    ub, bb = gumbel_mle(gumbel_r.rvs(u, b, size=(n_boot, x.size), random_state=rng))
    boot = ub + bb * math.log(k)
    tail = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(boot, [tail, 1.0 - tail])
    return GumbelFit(float(u), float(b), float(k), float(mpm), float(lo), float(hi))


def gumbel_mle(samples):
    """Maximum-likelihood ``(location, scale)`` of a Gumbel law for each row of
    ``samples``, all rows at once: Newton's method on the scale's likelihood equation
    ``b = mean(x) - sum(x w) / sum(w)``, ``w = exp(-x / b)``, then
    ``u = -b ln(mean(w))``. (``scipy.stats.gumbel_r.fit`` gives the same for one sample at
    a time; a bootstrap needs a thousand, so they are solved together.)"""
    x = np.atleast_2d(np.asarray(samples, float))
    shift = x.min(axis=1, keepdims=True)
    y = x - shift
    b = np.sqrt(6.0) / np.pi * np.maximum(y.std(axis=1), 1e-300)
    mean = y.mean(axis=1)
    for _ in range(100):
        w = np.exp(-y / b[:, None])
        s0, s1, s2 = w.sum(axis=1), (y * w).sum(axis=1), (y * y * w).sum(axis=1)
        g = b - mean + s1 / s0
        dg = 1.0 + (s2 * s0 - s1 * s1) / (b * b * s0 * s0)
        step = g / dg
        b = np.maximum(b - step, 0.1 * b)
        if np.all(np.abs(step) <= 1e-13 * b):
            break
    w = np.exp(-y / b[:, None])
    u = -b * np.log(w.mean(axis=1)) + shift[:, 0]
    return u, b


@dataclass(frozen=True)
class WeibullTail:
    """A two-parameter Weibull law fitted to the peaks above ``threshold``, with the
    standard errors of its parameters (from the observed information)."""

    shape: float
    scale: float
    shape_se: float
    scale_se: float
    threshold: float
    fraction: float  # of all peaks above the threshold

    def exceedance(self, x):
        """P(a peak > x), for x above the threshold."""
        x = np.asarray(x, float)
        z = (x / self.scale) ** self.shape - (self.threshold / self.scale) ** self.shape
        return self.fraction * np.exp(-z)

    def level(self, n_peaks) -> float:
        """The level exceeded once by ``n_peaks`` peaks: ``n_peaks P(X > x) = 1``."""
        if n_peaks * self.fraction <= 1.0:
            return self.threshold
        c, s = self.shape, self.scale
        return float(s * ((self.threshold / s) ** c + math.log(n_peaks * self.fraction)) ** (1 / c))


def _tail_nll(params, x, u):
    log_c, log_s = params
    c, s = math.exp(log_c), math.exp(log_s)
    z = x / s
    # log f(x) - log S(u) of a Weibull law: log(c/s) + (c-1) log(x/s) - (x/s)^c + (u/s)^c
    return -float(np.sum(math.log(c / s) + (c - 1.0) * np.log(z) - z**c) + x.size * (u / s) ** c)


def fit_weibull_tail(peaks, quantile=TAIL_QUANTILE) -> WeibullTail | None:
    """Maximum-likelihood Weibull law of the peaks above their ``quantile`` (None with
    fewer than 10 such peaks)."""
    from scipy.optimize import minimize

    peaks = np.asarray(peaks, float)
    peaks = peaks[np.isfinite(peaks) & (peaks > 0)]
    if peaks.size < 10:
        return None
    u = float(np.quantile(peaks, quantile))
    x = peaks[peaks > u]
    if x.size < 10:
        return None
    start = np.array([math.log(2.0), math.log(float(np.mean(x)))])
    res = minimize(
        _tail_nll,
        start,
        args=(x, u),
        method="Nelder-Mead",
        options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000},
    )
    log_c, log_s = res.x
    # the observed information in (log c, log s), by central differences
    eps = 1e-4
    hess = np.empty((2, 2))
    for i in range(2):
        for j in range(2):
            di, dj = np.eye(2)[i] * eps, np.eye(2)[j] * eps
            hess[i, j] = (
                _tail_nll(res.x + di + dj, x, u)
                - _tail_nll(res.x + di - dj, x, u)
                - _tail_nll(res.x - di + dj, x, u)
                + _tail_nll(res.x - di - dj, x, u)
            ) / (4 * eps * eps)
    try:
        cov = np.linalg.inv(hess)
        se_log = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        se_log = np.array([math.nan, math.nan])
    c, s = math.exp(log_c), math.exp(log_s)
    return WeibullTail(c, s, c * se_log[0], s * se_log[1], u, x.size / peaks.size)


def group_statistics(maxima, peaks, durations, exposure, *, limit=None, confidence=0.9):
    """The statistics of one quantity over the realisations of one sea state.

    ``maxima`` (one per realisation; 0 where a realisation has no contact), ``peaks``
    (every contact's peak, all realisations together), ``durations`` [s] of the
    realisations, ``exposure`` [s]. Returns a dict of ``mean_max``, ``std_max``, ``mpm``,
    ``mpm_lo``, ``mpm_hi``, ``mpm_weibull``, ``p_exceed`` (with a limit) and ``flag``
    (``""``, or ``few_contacts`` when fewer than half the realisations have one)."""
    maxima = np.asarray(maxima, float)
    durations = np.asarray(durations, float)
    duration = float(np.mean(durations))
    out = {
        "mean_max": float(np.mean(maxima)),
        "std_max": float(np.std(maxima, ddof=1)) if maxima.size > 1 else math.nan,
        "mpm": math.nan,
        "mpm_lo": math.nan,
        "mpm_hi": math.nan,
        "mpm_weibull": math.nan,
        "flag": "",
    }
    if limit is not None:
        out["p_exceed"] = math.nan
    with_contact = int(np.count_nonzero(maxima > 0))
    if with_contact < maxima.size / 2.0:
        out["flag"] = "few_contacts"
        out["mpm"] = float(np.max(maxima)) if maxima.size else math.nan
        if limit is not None:
            out["p_exceed"] = float(np.mean(maxima > limit))
        return out
    k = exposure / duration
    fit = fit_gumbel(maxima, k, confidence=confidence)
    out.update(mpm=fit.mpm, mpm_lo=fit.mpm_lo, mpm_hi=fit.mpm_hi)
    if limit is not None:
        out["p_exceed"] = fit.p_exceed(limit)
    tail = fit_weibull_tail(peaks)
    if tail is not None:
        n_peaks = len(peaks) / float(np.sum(durations)) * exposure
        out["mpm_weibull"] = tail.level(n_peaks)
    return out


def realisation_peaks(recording) -> dict:
    """The peaks of one record per quantity: every contact's peak LMU force, penetration and
    impact velocity, and the maxima of |DSU force| between its zero crossings."""
    events = recording.events
    hits = events[events["kind"] == "penetration"] if len(events) else events
    out = {
        "lmu_force": np.abs(hits["peak_force"].to_numpy(float))
        if "peak_force" in hits
        else np.array([]),
        "penetration": (
            hits["peak_penetration"].to_numpy(float) if "peak_penetration" in hits else np.array([])
        ),
        "impact_velocity": np.abs(hits["v"].to_numpy(float)) if len(hits) else np.array([]),
        "dsu_force": np.array([]),
    }
    series = recording.series
    if "dsu_force" in series:
        f = series["dsu_force"].to_numpy(float)
        crossings = np.flatnonzero(np.diff(np.signbit(f)))
        peaks = [np.abs(seg).max() for seg in np.split(f, crossings + 1) if seg.size]
        out["dsu_force"] = np.array(peaks)
    return out


def parse_allowable(text) -> tuple[float, str]:
    """``("> 3")`` -> ``(3.0, ">")``; ``"2.41"`` -> ``(2.41, "")``."""
    text = str(text).strip()
    if text[:1] in "<>":
        return float(text[1:]), text[0]
    return float(text), ""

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
* Realisations without any contact are a mixture (DESIGN.md section 7): with p0 the
  fraction of realisations without contact and G the Gumbel law of the contact maxima,
  ``P(max_D <= x) = p0 + (1 - p0) G(x)`` and over k durations
  ``P(max_E <= x) = (p0 + (1 - p0) G(x))^k``. The MPM is the mode of that law, a level
  q the x with that probability q, and ``p_exceed`` is ``1 - P(max_E <= L)``: over the
  exposure in every case. With fewer than two distinct contact maxima no law is fitted:
  the group is flagged ``few_contacts`` and the empirical values are given (the largest
  maximum, and ``1 - (1 - f)^k`` with f the fraction of realisations above the limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: the quantities whose extremes are estimated, with their unit
QUANTITIES = {
    "lmu_force": "N",
    "dsu_force": "N",
    "impact_velocity": "m/s",
    "penetration": "m",
    # six DOFs (dofs = six_dof): a leg's largest horizontal LMU force along x or y, and a
    # fender's force
    "lmu_horizontal_force": "N",
    "fender_force": "N",
}
#: a mating operation's key figures whose statistics ``floatover stats`` gives: summary.csv
#: column and unit
MATING_QUANTITIES = {
    "max_lmu_force": "N",
    "max_dsu_force": "N",
    "v_first_contact": "m/s",
    "max_impact_velocity": "m/s",
    "transfer_duration": "s",
}
#: the criteria of six DOFs only
SIX_DOF_QUANTITIES = ("lmu_horizontal_force", "fender_force")
#: each quantity's figure unit: (factor from SI, name)
PLOT_UNITS = {
    "lmu_force": (1e-6, "MN"),
    "dsu_force": (1e-6, "MN"),
    "impact_velocity": (1.0, "m/s"),
    "penetration": (1e3, "mm"),
    "lmu_horizontal_force": (1e-6, "MN"),
    "fender_force": (1e-6, "MN"),
}
TAIL_QUANTILE = 0.8


@dataclass(frozen=True)
class GumbelFit:
    """A Gumbel law of the contact maxima of realisations, with ``p0`` the fraction of
    realisations without contact, and its MPM over an exposure of k durations (the mode of
    ``(p0 + (1 - p0) G)^k``; ``u + b ln k`` when every realisation has a contact)."""

    location: float
    scale: float
    k: float
    mpm: float
    mpm_lo: float
    mpm_hi: float
    p0: float = 0.0
    #: the bootstrap's (locations, scales), for the bounds of other figures of the law
    boot: tuple = field(default=(), repr=False, compare=False)

    def level_bounds(self, q, confidence=0.9) -> tuple[float, float]:
        """``confidence`` bounds of :meth:`level` from the same parametric bootstrap as
        the MPM's."""
        if not self.boot:
            value = self.level(q)
            return value, value
        values = [
            GumbelFit(u, b, self.k, 0.0, 0.0, 0.0, self.p0).level(q)
            for u, b in zip(*self.boot, strict=True)
        ]
        tail = (1.0 - confidence) / 2.0
        lo, hi = np.quantile(values, [tail, 1.0 - tail])
        return float(lo), float(hi)

    def p_exceed(self, limit) -> float:
        """Probability that the maximum over the exposure exceeds ``limit``."""
        if self.scale <= 0:  # equal maxima: a step at the location
            return float(-np.expm1(self.k * math.log1p(-(1 - self.p0) * (limit < self.location))))
        # log G(L) = -exp(-(L - u) / b); for p0 = 0, 1 - G^k = -expm1(-k exp(-(L - u) / b)),
        # without the overflow of exp for a limit far below the law
        z = min(-(limit - self.location) / self.scale, 700.0)
        if self.p0 == 0.0:
            return float(-np.expm1(-self.k * np.exp(z)))
        h = self.p0 + (1.0 - self.p0) * math.exp(-math.exp(z))
        return float(-np.expm1(self.k * math.log(h))) if h > 0 else 1.0

    def level(self, q) -> float:
        """The x that the maximum over the exposure stays below with probability ``q``
        (0 where the probability of no contact over the exposure, p0^k, is q or more)."""
        h = q ** (1.0 / self.k)
        if h <= self.p0:
            return 0.0
        g = (h - self.p0) / (1.0 - self.p0)
        if self.scale <= 0:
            return self.location
        return float(self.location - self.scale * math.log(-math.log(g)))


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
    return GumbelFit(float(u), float(b), float(k), float(mpm), float(lo), float(hi), boot=(ub, bb))


def mixture_mode(u, b, p0, k) -> float:
    """The mode of ``(p0 + (1 - p0) G(x))^k`` for a Gumbel G (location u, scale b): the
    root of ``(k - 1)(1 - p0) g / H + (e^-z - 1) / b`` in z = (x - u) / b, H = p0 + (1 -
    p0) G, g = G' (``u + b ln k`` for p0 = 0). Where the density falls from the start of
    the law (k (1 - p0) small), the mode is at the smallest z of the bracket, ln k."""
    from scipy.optimize import brentq

    if p0 <= 0.0:
        return u + b * math.log(k)

    def slope(z):
        g_over = math.exp(-z) * math.exp(-math.exp(-z))  # b g(x)
        h = p0 + (1.0 - p0) * math.exp(-math.exp(-z))
        return (k - 1.0) * (1.0 - p0) * g_over / h + math.exp(-z) - 1.0

    lo, hi = -5.0, max(math.log(k), 0.0) + 40.0
    if slope(lo) <= 0:
        return u + b * lo
    return u + b * brentq(slope, lo, hi, xtol=1e-14)


def fit_mixture(maxima, k, *, confidence=0.9, n_boot=1000, seed=0) -> GumbelFit:
    """The Gumbel fit of the contact maxima (those > 0) with ``p0`` the fraction of zeros,
    and the MPM over ``k`` durations as the mode of the mixture; the bounds from a
    parametric bootstrap of the Gumbel part at the estimated p0 (the uncertainty of p0
    itself is left out)."""
    x = np.asarray(maxima, float)
    contact = x[x > 0]
    p0 = 1.0 - contact.size / x.size
    if p0 == 0.0:
        return fit_gumbel(x, k, confidence=confidence, n_boot=n_boot, seed=seed)
    from scipy.stats import gumbel_r

    u, b = (float(v[0]) for v in gumbel_mle(contact))
    rng = np.random.default_rng(seed)
    ub, bb = gumbel_mle(gumbel_r.rvs(u, b, size=(n_boot, contact.size), random_state=rng))
    boot = [mixture_mode(a, c, p0, k) for a, c in zip(ub, bb, strict=True)]
    tail = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(boot, [tail, 1.0 - tail])
    mpm = mixture_mode(u, b, p0, k)
    return GumbelFit(u, b, float(k), float(mpm), float(lo), float(hi), float(p0), boot=(ub, bb))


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


def group_statistics(maxima, peaks, durations, exposure, *, limit=None, confidence=0.9, level=None):
    """The statistics of one quantity over the realisations of one sea state.

    ``maxima`` (one per realisation; 0 where a realisation has no contact), ``peaks``
    (every contact's peak, all realisations together), ``durations`` [s] of the
    realisations, ``exposure`` [s]. Returns a dict of ``mean_max``, ``std_max``, ``mpm``,
    ``mpm_lo``, ``mpm_hi``, ``mpm_weibull``, ``p_no_contact`` (p0), ``p_exceed`` over the
    exposure (with a limit), ``level_value`` (with a non-exceedance probability
    ``level``) and ``flag`` (``""``, or ``few_contacts`` with fewer than two distinct
    contact maxima: then the values are empirical)."""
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
    if level is not None:
        out.update(level_value=math.nan, level_lo=math.nan, level_hi=math.nan)
    k = exposure / duration
    contact = maxima[maxima > 0]
    out["p_no_contact"] = 1.0 - contact.size / maxima.size if maxima.size else math.nan
    if np.unique(contact).size < 2:
        out["flag"] = "few_contacts"
        out["mpm"] = float(np.max(maxima)) if maxima.size else math.nan
        if limit is not None and maxima.size:
            # the empirical probability per duration, over the exposure's k durations
            out["p_exceed"] = float(-np.expm1(k * math.log1p(-float(np.mean(maxima > limit)))))
        if level is not None and maxima.size:
            value = float(np.quantile(maxima, min(level ** (1.0 / k), 1.0)))
            out.update(level_value=value, level_lo=value, level_hi=value)
        return out
    fit = fit_mixture(maxima, k, confidence=confidence)
    out.update(mpm=fit.mpm, mpm_lo=fit.mpm_lo, mpm_hi=fit.mpm_hi)
    if limit is not None:
        out["p_exceed"] = fit.p_exceed(limit)
    if level is not None:
        out["level_value"] = fit.level(level)
        out["level_lo"], out["level_hi"] = fit.level_bounds(level, confidence)
    tail = fit_weibull_tail(peaks)
    if tail is not None:
        n_peaks = len(peaks) / float(np.sum(durations)) * exposure
        out["mpm_weibull"] = tail.level(n_peaks)
    return out


def realisation_peaks(recording) -> dict:
    """The peaks of one record per quantity: every contact's peak LMU force, penetration and
    impact velocity, the maxima of |DSU force| between its zero crossings, and in six DOFs
    every cone side's and fender's closing peak."""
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
    for q, kind in (("lmu_horizontal_force", "cone_contact"), ("fender_force", "fender_contact")):
        mine = events[events["kind"] == kind] if len(events) else events
        out[q] = np.abs(mine["peak_force"].dropna().to_numpy(float)) if len(mine) else np.array([])
    series = recording.series
    if "dsu_force" in series:
        f = series["dsu_force"].to_numpy(float)
        crossings = np.flatnonzero(np.diff(np.signbit(f)))
        peaks = [np.abs(seg).max() for seg in np.split(f, crossings + 1) if seg.size]
        out["dsu_force"] = np.array(peaks)
    return out


def parse_allowable(text) -> tuple[float, str]:
    """``("> 3")`` -> ``(3.0, ">")``; ``"2.41"`` -> ``(2.41, "")``; an empty cell (a bound
    too few contacts leave unknown) -> ``(nan, "")``."""
    text = str(text).strip()
    if not text or text == "nan":
        return math.nan, ""
    if text[0] in "<>":
        return float(text[1:]), text[0]
    return float(text), ""

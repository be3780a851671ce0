"""Poincare sections, impact maps and the period-m impact-n classifier (section 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

#: default relative tolerance for two Poincare points to count as the same
PERIOD_RTOL = 1e-3
#: the longest motion period searched by default [wave periods]
DEFAULT_MAX_PERIOD = 64


def _sample(series: pd.DataFrame, times: np.ndarray, z_col: str, v_col: str) -> np.ndarray:
    """(z, v) at ``times``: grid values where a time is on the grid (to 1e-9 of a step),
    otherwise cubic Hermite interpolation of z (its derivative is v) and linear of v."""
    t = series.index.to_numpy()
    z, v = series[z_col].to_numpy(), series[v_col].to_numpy()
    idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
    h = t[idx + 1] - t[idx]
    s = (times - t[idx]) / h
    on_lo, on_hi = np.abs(s) < 1e-9, np.abs(s - 1) < 1e-9
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    zi = h00 * z[idx] + h10 * h * v[idx] + h01 * z[idx + 1] + h11 * h * v[idx + 1]
    vi = (1 - s) * v[idx] + s * v[idx + 1]
    zi = np.where(on_lo, z[idx], np.where(on_hi, z[idx + 1], zi))
    vi = np.where(on_lo, v[idx], np.where(on_hi, v[idx + 1], vi))
    return np.column_stack([zi, vi])


def poincare(
    series: pd.DataFrame,
    period: float,
    phase: float = 0.75,
    *,
    z_col: str = "z_impact",
    v_col: str = "v_impact",
) -> np.ndarray:
    """Poincare section at phase ``phi = phase * T``: (z [m], v [m/s]) once per period.

    Sections are taken at ``t = (k + phase) T`` for every whole k inside the record.
    """
    t = series.index.to_numpy()
    k0 = math.ceil(t[0] / period - phase - 1e-9)
    k1 = math.floor(t[-1] / period - phase + 1e-9)
    times = (np.arange(k0, k1 + 1) + phase) * period
    return _sample(series, times, z_col, v_col)


def impact_map(events: pd.DataFrame, period: float) -> pd.DataFrame:
    """Phase of each penetration and separation, ``mod(t, T) / T`` [-], and its velocity
    (and its ``leg`` where the events name one)."""
    out = pd.DataFrame(
        {
            "t": events["t"],
            "phase": np.mod(events["t"], period) / period,
            "v": events["v"],
            "kind": events["kind"],
        }
    )
    if "leg" in events:
        out["leg"] = events["leg"]
    return out


@dataclass(frozen=True)
class Motion:
    """A motion label with what it rests on.

    ``label`` is ``P{m}-I{n}`` (period m, n impacts per motion period of m wave
    periods), ``non-impacting`` (periodic, no contact), ``non-periodic``, or ``unsettled``
    (no period found but a negative largest Lyapunov exponent: the motion converges to an
    attractor the record has not reached). ``max_tested`` is the largest m the record
    could test (three m-cycles recorded).
    """

    label: str
    period_m: int | None
    impacts_n: int | None
    mismatch: float
    lyapunov: float | None = None
    max_tested: int = 0

    @property
    def hint(self) -> str | None:
        """What to do about a label that may not be the motion's (None when it is)."""
        if self.label == "unsettled":
            return (
                "no period found but the Lyapunov exponent is negative: record longer "
                "(transient_periods) so the motion reaches its attractor"
            )
        if self.label == "non-periodic" and self.max_tested < DEFAULT_MAX_PERIOD:
            return (
                f"periods up to {self.max_tested} were tested; record at least "
                f"{3 * DEFAULT_MAX_PERIOD} periods (n_periods) to test up to {DEFAULT_MAX_PERIOD}"
            )
        return None


def classify(
    series: pd.DataFrame,
    events: pd.DataFrame,
    period: float,
    *,
    max_period: int = DEFAULT_MAX_PERIOD,
    rtol: float = PERIOD_RTOL,
    phase: float = 0.75,
    lyapunov: float | None = None,
    z_col: str = "z_impact",
    v_col: str = "v_impact",
) -> Motion:
    """Period-m impact-n label of a recorded steady motion.

    The motion is period-m when every Poincare point equals the one m periods later to
    ``rtol`` of the range of z and of v over the record, for the smallest such m up to
    ``max_period`` (64 by default) for which the record holds three m-cycles. n is the
    number of penetrations per m wave periods over the whole number of m-cycles
    recorded, and must be the same in every cycle. Otherwise the motion is
    ``non-periodic`` (with the Lyapunov estimate when one is given), or ``unsettled`` when
    that estimate is negative.
    """
    points = poincare(series, period, phase, z_col=z_col, v_col=v_col)
    z, v = series[z_col].to_numpy(), series[v_col].to_numpy()
    scale = np.array([max(np.ptp(z), 1e-300), max(np.ptp(v), 1e-300)])
    best = np.inf
    tested = min(max_period, len(points) // 3)
    for m in range(1, tested + 1):
        diff = np.max(np.abs(points[m:] - points[:-m]) / scale)
        best = min(best, diff)
        if diff <= rtol:
            found = _label(events, period, m, diff, series.index[0], series.index[-1], lyapunov)
            return _settled(found, tested)
    return _settled(Motion("non-periodic", None, None, float(best), lyapunov), tested)


def _settled(motion, tested):
    label = motion.label
    if label == "non-periodic" and motion.lyapunov is not None and motion.lyapunov < 0:
        label = "unsettled"
    return Motion(
        label, motion.period_m, motion.impacts_n, motion.mismatch, motion.lyapunov, tested
    )


def spread(series, period, m, *, phase=0.75, z_col="z_impact", v_col="v_impact") -> float:
    """The largest difference of Poincare points m periods apart, relative to the range of
    z and of v (what :func:`classify` compares with its tolerance)."""
    points = poincare(series, period, phase, z_col=z_col, v_col=v_col)
    if len(points) <= m:
        return float("nan")
    z, v = series[z_col].to_numpy(), series[v_col].to_numpy()
    scale = np.array([max(np.ptp(z), 1e-300), max(np.ptp(v), 1e-300)])
    return float(np.max(np.abs(points[m:] - points[:-m]) / scale))


def _label(events, period, m, diff, t_start, t_end, lyapunov):
    pen = events["t"][events["kind"] == "penetration"].to_numpy()
    if pen.size == 0:
        return Motion("non-impacting", m, 0, float(diff), lyapunov)
    cycles = int((t_end - t_start) // (m * period))
    edges = t_start + m * period * np.arange(cycles + 1)
    counts = np.histogram(pen, bins=edges)[0]
    if counts.size == 0 or np.any(counts != counts[0]):
        return Motion("non-periodic", None, None, float(diff), lyapunov)
    return Motion(f"P{m}-I{int(counts[0])}", m, int(counts[0]), float(diff), lyapunov)

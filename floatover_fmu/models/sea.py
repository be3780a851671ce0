"""Irregular seas: wave spectra, their band and their random realisation as components.

Conventions (``docs/irregular_seas.md``):

* the elevation at the database's origin is ``eta(t) = sum_k a_k cos(omega_k t + p_k)``;
* spectra are one-sided in angular frequency, S [m^2 s/rad], with zeroth moment
  ``m0 = int S d omega = Hs^2 / 16``;
* Pierson-Moskowitz and JONSWAP follow DNV-RP-C205 3.5.5 (JONSWAP's sigma 0.07 below the
  peak and 0.09 above), JONSWAP normalised numerically so that its m0 is Hs^2 / 16;
* a realisation has ``n_components`` equal bins over the band; component k sits at a
  random frequency inside its bin (so the record does not repeat after 2 pi / d omega), its
  amplitude is ``a_k = sqrt(2 int_bin S d omega)`` (the discretised m0 is the band's m0,
  whatever frequency is drawn) and its phase is uniform on [0, 2 pi). Both come from
  ``numpy.random.default_rng(seed)``: first the ``n_components`` positions in the bins,
  then the ``n_components`` phases.

The band is, by default, the one holding 99.9 % of the energy (0.05 % cut at each end),
clipped to the hydro database's frequency range; ``lost_energy_fraction`` is the part of
m0 outside the realised band. Above 1 % a sea is refused.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from floatover_fmu.errors import ParameterError

SEAS = (
    "regular",
    "jonswap",
    "pierson_moskowitz",
    "spectrum_file",
    "components_file",
    "elevation_file",
)
SPECTRAL = ("jonswap", "pierson_moskowitz", "spectrum_file")
FILE_SEAS = ("spectrum_file", "components_file", "elevation_file")
#: energy kept by the default band
BAND_ENERGY = 0.999
#: largest lost energy fraction accepted
MAX_LOST_ENERGY = 0.01
#: Gauss-Legendre points per bin for the bins' integrals
_GAUSS = np.polynomial.legendre.leggauss(24)


class SeaError(ParameterError):
    """A sea state cannot be realised (the message names the parameter or file; ``column``
    the scenario column: ``sea`` unless another is named)."""

    def __init__(self, message, column="sea", *, detail=None):
        super().__init__(message, column, detail=detail)


# -- spectra -----------------------------------------------------------------------------
def pierson_moskowitz(omega, hs, tp):
    """S_PM(omega) [m^2 s/rad] (DNV-RP-C205 eq. 3.5.5.1) for Hs [m] and Tp [s]."""
    w = np.asarray(omega, float)
    wp = 2 * np.pi / tp
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        s = 5.0 / 16.0 * hs**2 * wp**4 * w**-5.0 * np.exp(-1.25 * (w / wp) ** -4.0)
    return np.where(w > 0, s, 0.0)


def _jonswap_shape(omega, hs, tp, gamma):
    w = np.asarray(omega, float)
    wp = 2 * np.pi / tp
    sigma = np.where(w <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-((w - wp) ** 2) / (2 * sigma**2 * wp**2))
    return pierson_moskowitz(w, hs, tp) * peak


def _moment0(shape, tp) -> float:
    """The integral of a spectrum over (0, inf) [m^2], on a split range around the peak."""
    from scipy.integrate import quad

    wp = 2 * np.pi / tp
    total = 0.0
    for lo, hi in ((0.0, 0.5 * wp), (0.5 * wp, wp), (wp, 1.5 * wp), (1.5 * wp, 4 * wp)):
        total += quad(shape, lo, hi, limit=200, epsabs=0.0, epsrel=1e-12)[0]
    return total + quad(shape, 4 * wp, np.inf, limit=200, epsabs=0.0, epsrel=1e-12)[0]


def jonswap(omega, hs, tp, gamma=3.3):
    """S_J(omega) [m^2 s/rad]: the JONSWAP spectrum normalised so that m0 = Hs^2 / 16
    (the A_gamma = 1 - 0.287 ln(gamma) of DNV-RP-C205 is an approximation of that
    normalisation). ``gamma = 1`` is Pierson-Moskowitz."""
    return _jonswap_shape(omega, hs, tp, gamma) * _jonswap_scale(hs, tp, gamma)


def _jonswap_scale(hs, tp, gamma) -> float:
    """The factor that makes the JONSWAP shape's m0 Hs^2 / 16 (1 for Pierson-Moskowitz)."""
    if gamma == 1.0:
        return 1.0
    return hs**2 / 16.0 / _moment0(lambda w: _jonswap_shape(w, hs, tp, gamma), tp)


@dataclass(frozen=True)
class Spectrum:
    """A wave spectrum as a function, with the frequencies [rad/s] it is known over
    (``(0, inf)`` for a formula; a file's range for a tabulated one) and its m0 [m^2]."""

    density: object
    lo: float
    hi: float
    m0: float
    peak_period: float

    def __call__(self, omega):
        return self.density(omega)

    def band(self, energy=BAND_ENERGY) -> tuple[float, float]:
        """The frequencies [rad/s] cutting ``(1 - energy) / 2`` of m0 at each end."""
        wp = 2 * np.pi / self.peak_period
        lo = self.lo if self.lo > 0 else wp * 1e-2
        hi = self.hi if np.isfinite(self.hi) else wp * 50.0
        w = np.geomspace(lo, hi, 40001)
        s = self(w)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(w))])
        cut = (1.0 - energy) / 2.0 * cum[-1]
        return float(np.interp(cut, cum, w)), float(np.interp(cum[-1] - cut, cum, w))

    def integral(self, lo, hi) -> float:
        """int_lo^hi S d omega [m^2] (Gauss-Legendre on 400 pieces: the spectra here are
        smooth, the error is far below 1e-9 of m0)."""
        edges = np.linspace(lo, hi, 401)
        return float(np.sum(bin_integrals(self, edges)))


def bin_integrals(spectrum, edges) -> np.ndarray:
    """int S d omega over each bin [edges[i], edges[i+1]] [m^2]."""
    x, wts = _GAUSS
    edges = np.asarray(edges, float)
    mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * np.diff(edges)
    points = mid[:, None] + half[:, None] * x[None, :]
    return (spectrum(points) * wts[None, :]).sum(axis=1) * half


def spectral_sea(kind, hs, tp, gamma=3.3, swell=None) -> Spectrum:
    """The spectrum of a ``jonswap`` or ``pierson_moskowitz`` sea, plus an optional swell
    system ``(hs, tp, gamma)`` (a JONSWAP spectrum added to it)."""
    g = 1.0 if kind == "pierson_moskowitz" else float(gamma)
    parts = [(float(hs), float(tp), g)]
    if swell is not None:
        parts.append(tuple(float(x) for x in swell))
    scales = [_jonswap_scale(h, t, gg) for h, t, gg in parts]

    def density(omega):
        return sum(
            _jonswap_shape(omega, h, t, gg) * c for (h, t, gg), c in zip(parts, scales, strict=True)
        )

    m0 = sum(h**2 / 16.0 for h, _, _ in parts)
    return Spectrum(
        density, 0.0, math.inf, m0, float(tp) if swell is None else _peak_of(density, parts)
    )


def _peak_of(density, parts):
    w = np.geomspace(
        min(2 * np.pi / t for _, t, _ in parts) / 3,
        max(2 * np.pi / t for _, t, _ in parts) * 3,
        20001,
    )
    return float(2 * np.pi / w[int(np.argmax(density(w)))])


def tabulated_spectrum(omega, s, source) -> Spectrum:
    """A spectrum given as a table (linear between points, zero outside)."""
    omega, s = np.asarray(omega, float), np.asarray(s, float)
    if omega.size < 2 or np.any(np.diff(omega) <= 0) or omega[0] <= 0:
        raise SeaError(f"{source}: column omega must be > 0 and strictly increasing")
    if np.any(s < 0) or not np.all(np.isfinite(s)):
        raise SeaError(f"{source}: column S must be finite and >= 0")
    m0 = float(np.trapezoid(s, omega))
    if m0 <= 0:
        raise SeaError(f"{source}: the spectrum holds no energy")

    def density(w):
        return np.interp(w, omega, s, left=0.0, right=0.0)

    return Spectrum(
        density, float(omega[0]), float(omega[-1]), m0, float(2 * np.pi / omega[np.argmax(s)])
    )


# -- realisations ------------------------------------------------------------------------
@dataclass(frozen=True)
class Realisation:
    """Wave components of one sea realisation (``eta = sum a cos(omega t + p)``).

    ``m0_target`` is the sea's whole m0 [m^2]; ``lost_energy_fraction`` the part of it
    outside the realised band; ``band`` the band [rad/s]; ``spectrum`` the target spectrum
    (None for components and elevations given directly)."""

    omega: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    m0_target: float
    lost_energy_fraction: float
    band: tuple
    spectrum: Spectrum | None = None

    @property
    def m0(self) -> float:
        """The discretised m0, sum a_k^2 / 2 [m^2]."""
        return float(np.sum(self.amplitude**2) / 2.0)

    @property
    def hs(self) -> float:
        """4 sqrt(m0 of the sea) [m]."""
        return 4.0 * math.sqrt(self.m0_target)

    def elevation(self, t):
        """eta(t) [m] at times t [s]."""
        return elevation(self.omega, self.amplitude, self.phase, t)


def elevation(omega, amplitude, phase, t, *, block=512):
    """``sum_k a_k cos(omega_k t + p_k)`` at times t [s]. On an evenly spaced grid the
    phasors of a block of times are one rotation table times each block's first phasors
    (a matrix product rather than K cosines per time: the cost of a long record)."""
    t = np.asarray(t, float)
    if (
        t.ndim != 1
        or t.size < 2 * block
        or not np.allclose(np.diff(t), t[1] - t[0], rtol=1e-9, atol=0)
    ):
        out = np.zeros(t.shape)
        for lo in range(0, omega.size, 64):  # bounded memory for long records
            sl = slice(lo, lo + 64)
            out += np.cos(np.multiply.outer(t, omega[sl]) + phase[sl]) @ amplitude[sl]
        return out
    dt = (t[-1] - t[0]) / (t.size - 1)
    # the table holds 32 bytes per time of a block and component: past 4,096 components
    # the block shortens so that it stays near 64 MB
    block = int(np.clip((1 << 21) // max(omega.size, 1), 16, block))
    rot = np.exp(1j * np.multiply.outer(np.arange(block) * dt, omega))  # (B, K)
    table = np.hstack([rot.real, -rot.imag])
    out = np.empty(t.size)
    for lo in range(0, t.size, block):
        first = amplitude * np.exp(1j * (omega * t[lo] + phase))
        n = min(block, t.size - lo)
        out[lo : lo + n] = table[:n] @ np.r_[first.real, first.imag]
    return out


def realise(spectrum, n_components, seed, band, limits, name="sea") -> Realisation:
    """Components of a spectrum over ``band`` (None: the 99.9 % band clipped to
    ``limits``, the database's frequency range [rad/s])."""
    n = int(n_components)
    if n < 1:
        raise SeaError(f"n_components={n_components!r} must be >= 1", "n_components")
    lo_db, hi_db = limits
    if band is None:
        lo, hi = spectrum.band()
        lo, hi = max(lo, lo_db), min(hi, hi_db)
        if not lo < hi:
            raise SeaError(
                f"{name}: its energy lies outside the hydro database's range "
                f"{lo_db:g} to {hi_db:g} rad/s"
            )
    else:
        lo, hi = (float(b) for b in band)
        if not 0 < lo < hi:
            raise SeaError(
                f"omega_min={lo!r}, omega_max={hi!r}: expected 0 < omega_min < omega_max",
                "omega_min",
            )
        if lo < lo_db * (1 - 1e-12) or hi > hi_db * (1 + 1e-12):
            raise SeaError(
                f"omega_min={lo:g}, omega_max={hi:g} rad/s: the band must lie inside the hydro "
                f"database's range {lo_db:g} to {hi_db:g} rad/s",
                "omega_min",
            )
    edges = np.linspace(lo, hi, n + 1)
    energy = bin_integrals(spectrum, edges)
    rng = np.random.default_rng(int(seed))
    position = rng.random(n)
    phase = rng.uniform(0.0, 2 * np.pi, n)
    omega = edges[:-1] + position * np.diff(edges)
    amplitude = np.sqrt(2.0 * energy)
    lost = max(0.0, 1.0 - float(np.sum(energy)) / spectrum.m0)
    return Realisation(omega, amplitude, phase, spectrum.m0, lost, (lo, hi), spectrum)


def components_from_elevation(t, eta, limits, source) -> Realisation:
    """Components of a measured or generated elevation record: its discrete Fourier series,
    band-limited to ``limits`` [rad/s] (the terms outside are the lost energy)."""
    t, eta = np.asarray(t, float), np.asarray(eta, float)
    if t.size < 4:
        raise SeaError(f"{source}: an elevation record needs at least 4 samples")
    dt = np.diff(t)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * dt.mean():
        raise SeaError(f"{source}: column t must be evenly spaced and increasing")
    if not np.all(np.isfinite(eta)):
        raise SeaError(f"{source}: column eta must be finite")
    n = t.size
    c = np.fft.rfft(eta - eta.mean()) / n
    omega = 2 * np.pi * np.fft.rfftfreq(n, float(dt.mean()))
    amplitude = 2.0 * np.abs(c)
    if n % 2 == 0:
        amplitude[-1] /= 2.0  # the Nyquist term is not doubled
    phase = np.angle(c) - omega * t[0]
    total = float(np.sum(amplitude[1:] ** 2) / 2.0)
    if total <= 0:
        raise SeaError(f"{source}: the elevation is constant")
    # terms of round-off size (a record made of fewer components) are not components
    keep = (omega >= limits[0]) & (omega <= limits[1]) & (amplitude > 1e-12 * amplitude.max())
    lost = 1.0 - float(np.sum(amplitude[keep] ** 2) / 2.0) / total
    return Realisation(
        omega[keep],
        amplitude[keep],
        np.mod(phase[keep], 2 * np.pi),
        total,
        max(lost, 0.0),
        tuple(limits),
    )


# -- the scenario's sea ------------------------------------------------------------------
def read_table(path, columns, source):
    """The named columns of a CSV file as float arrays; SeaError naming the file, line and
    column otherwise."""
    import csv

    path = Path(path)
    if path.exists() and not path.is_file():
        raise SeaError(f"{source} {path}: is not a regular file (expected a CSV file)")
    try:
        with path.open(newline="") as f:
            rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    except OSError as exc:
        raise SeaError(f"{source} {path}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise SeaError(f"{source} {path}: not a text CSV file") from None
    except csv.Error as exc:  # a field past the csv module's limit (128 KiB), a NUL byte
        raise SeaError(f"{source} {path}: cannot be read as CSV ({exc})") from None
    if not rows:
        raise SeaError(f"{source} {path}: empty; expected columns {', '.join(columns)}")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in columns if c not in header]
    if missing:
        # the header is quoted only where it reads as column names, never a line of
        # some other file's content
        names = all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_ .\-\[\]/]{0,39}", h) for h in header)
        found = f"found {', '.join(header)}; " if names and len(header) <= 20 else ""
        raise SeaError(
            f"{source} {path}: no column {', '.join(missing)} ({found}expected "
            f"{', '.join(columns)} in a header line)"
        )
    index = [header.index(c) for c in columns]
    out = np.empty((len(rows) - 1, len(columns)))
    for i, row in enumerate(rows[1:], 2):
        for j, (c, k) in enumerate(zip(columns, index, strict=True)):
            try:
                out[i - 2, j] = float(row[k])
            except (IndexError, ValueError):
                value = row[k] if k < len(row) else ""
                raise SeaError(
                    f"{source} {path} line {i} column {c}: {value!r} is not a number"
                ) from None
    if not len(out):
        raise SeaError(f"{source} {path}: no data rows")
    return out.T


def realisation(sc, limits) -> Realisation:
    """The realised components of a scenario's irregular sea (``sc.sea`` != regular);
    ``limits`` is the database's frequency range [rad/s]. SeaError with its ``column``: a
    file sea's problem that names no other column is its ``wave_file``'s."""
    try:
        return _realisation(sc, limits)
    except SeaError as exc:
        if exc.column == "sea" and sc.sea in FILE_SEAS:
            exc.column = "wave_file"
        raise


#: the most components a sea may have, and the largest significant wave height of any sea
#: [m]: the parameter table's bounds of n_components and hs, for file seas too
MAX_COMPONENTS = 100_000
MAX_HS = 30.0


def _check_size(real, kind, wave_file) -> None:
    """SeaError when a realisation has more components than a run may hold (an elevation
    record of millions of samples) or a significant wave height no sea has (a file in the
    wrong units): the work and the memory of a run grow with the components."""
    where = f"wave_file {wave_file}" if kind in FILE_SEAS else f"sea={kind}"
    if real.omega.size > MAX_COMPONENTS:
        raise SeaError(
            f"{where}: {real.omega.size:,} wave components inside the database's range, more "
            f"than the {MAX_COMPONENTS:,} a run may hold (shorten or resample the record)"
        )
    hs = 4.0 * math.sqrt(max(real.m0_target, 0.0))
    if not math.isfinite(hs) or hs > MAX_HS:
        raise SeaError(
            f"{where}: significant wave height 4 sqrt(m0) = {hs:.3g} m, expected at most "
            f"{MAX_HS:g} m (are the units m and m^2 s/rad?)"
        )


def _realisation(sc, limits) -> Realisation:
    kind = sc.sea
    band = (
        None
        if sc.omega_min is None and sc.omega_max is None
        else (
            sc.omega_min if sc.omega_min is not None else limits[0],
            sc.omega_max if sc.omega_max is not None else limits[1],
        )
    )
    swell = None
    if sc.hs_swell is not None:
        swell = (sc.hs_swell, sc.tp_swell, sc.gamma_swell)
    if kind in ("jonswap", "pierson_moskowitz"):
        spectrum = spectral_sea(kind, sc.hs, sc.tp, sc.gamma, swell)
        real = realise(spectrum, sc.n_components, sc.seed, band, limits, kind)
    elif kind == "spectrum_file":
        w, s = read_table(sc.wave_file, ("omega", "S"), "wave_file")
        spectrum = tabulated_spectrum(w, s, f"wave_file {sc.wave_file}")
        if swell is not None:
            base, extra = spectrum, spectral_sea("jonswap", *swell)
            spectrum = Spectrum(
                lambda x: base(x) + extra(x), 0.0, math.inf, base.m0 + extra.m0, base.peak_period
            )
        real = realise(spectrum, sc.n_components, sc.seed, band, limits, "spectrum_file")
    elif kind == "components_file":
        w, a, p = read_table(sc.wave_file, ("omega", "amplitude", "phase"), "wave_file")
        outside = w[(w < limits[0] * (1 - 1e-12)) | (w > limits[1] * (1 + 1e-12))]
        if outside.size:
            raise SeaError(
                f"wave_file {sc.wave_file}: component omega = {outside[0]:g} rad/s is outside "
                f"the hydro database's range {limits[0]:g} to {limits[1]:g} rad/s"
            )
        if np.any(a < 0):
            raise SeaError(f"wave_file {sc.wave_file}: column amplitude must be >= 0")
        m0 = float(np.sum(a**2) / 2.0)
        real = Realisation(w, a, p, m0, 0.0, (float(w.min()), float(w.max())))
    elif kind == "elevation_file":
        t, eta = read_table(sc.wave_file, ("t", "eta"), "wave_file")
        real = components_from_elevation(t, eta, limits, f"wave_file {sc.wave_file}")
    else:
        raise SeaError(f"sea={kind!r} is not one of {', '.join(SEAS)}")
    _check_size(real, kind, sc.wave_file)
    clipped = real.lost_energy_fraction > (1.0 - BAND_ENERGY) * 1.05
    if clipped and real.lost_energy_fraction <= MAX_LOST_ENERGY:
        import warnings

        warnings.warn(
            f"sea={kind}: {100 * real.lost_energy_fraction:.3g} % of the wave energy lies outside "
            f"the realised band {real.band[0]:.4g} to {real.band[1]:.4g} rad/s (the hydro "
            "database's range clips it); lost_energy_fraction reports it",
            stacklevel=2,
        )
    if real.lost_energy_fraction > MAX_LOST_ENERGY:
        raise SeaError(
            f"sea={kind}: {100 * real.lost_energy_fraction:.3g} % of the wave energy lies outside "
            f"the band {real.band[0]:.4g} to {real.band[1]:.4g} rad/s (the hydro database covers "
            f"{limits[0]:g} to {limits[1]:g} rad/s; at most {100 * MAX_LOST_ENERGY:g} % may be lost)"
        )
    return real


def target_spectrum(sc):
    """The target spectrum of a scenario's sea (a Spectrum), or None (components or an
    elevation give no spectrum)."""
    if sc.sea in ("jonswap", "pierson_moskowitz"):
        swell = None if sc.hs_swell is None else (sc.hs_swell, sc.tp_swell, sc.gamma_swell)
        return spectral_sea(sc.sea, sc.hs, sc.tp, sc.gamma, swell)
    if sc.sea == "spectrum_file":
        w, s = read_table(sc.wave_file, ("omega", "S"), "wave_file")
        return tabulated_spectrum(w, s, sc.wave_file)
    return None


def dnv_gamma(hs, tp) -> float:
    """The JONSWAP peak enhancement of DNV-RP-C205, 3.5.5.5, from ``Tp / sqrt(Hs)`` (Tp in
    s, Hs in m): 5 up to 3.6, ``exp(5.75 - 1.15 Tp / sqrt(Hs))`` between 3.6 and 5, 1 from
    5 on."""
    ratio = float(tp) / math.sqrt(float(hs))
    if ratio <= 3.6:
        return 5.0
    if ratio >= 5.0:
        return 1.0
    return math.exp(5.75 - 1.15 * ratio)

"""The superposed contact solver's inner loops, compiled with numba when it is installed.

:class:`~floatover_fmu.models.superposed.SuperposedContactSystem` steps the grid and
locates its events in numpy; per step that is a few small products, so Python's own cost
per call dominates a three-hour sea (some 58,000 steps and 12,000 event steps). The two
loops here do the same arithmetic element by element, compiled: :func:`advance` steps
the grid in one contact set until a gap's probe goes negative, :func:`segment` finds the
first crossing of a step's rest in one contact set (or its end state). Without numba
(``pip install floatover[fast]`` brings it) the solver keeps its numpy path, which gives
the same numbers to round-off (``tests/models/test_superposed_contacts.py``);
``FLOATOVER_NO_NUMBA=1`` chooses the numpy path with numba installed.
"""

from __future__ import annotations

import os
from types import SimpleNamespace

import numpy as np

_QUARTERS = np.array([0.25, 0.5, 0.75, 1.0])
_COMPILED = None


def compiled():
    """The compiled loops (``advance``, ``segment``), or None without numba or with
    ``FLOATOVER_NO_NUMBA`` set. numba is imported on the first call, not with the package
    (an FMU that never runs this solver does not load it); the machine code is cached
    beside this file, so a later process compiles nothing."""
    global _COMPILED
    if _COMPILED is None:
        try:
            if os.environ.get("FLOATOVER_NO_NUMBA"):
                raise ImportError
            import numba
        except ImportError:
            _COMPILED = False
        else:
            here = globals()  # the loops call each other through these names
            for name in ("_gap", "_root", "_particular", "advance", "segment"):
                here[name] = numba.njit(cache=True, nogil=True)(here[name])
            _COMPILED = SimpleNamespace(advance=here["advance"], segment=here["segment"])
    return _COMPILED or None


def advance(step, z, z_at, x, i0, i1, y, xs, modes, mode, lo, first, every, n_rec):
    """Steps ``i0`` to ``i1`` of a block (its grid points from ``lo``) in one contact set:
    ``y = step @ x + z[i - z_at]`` (the next state, then the signed gaps at the quarters),
    recording each accepted state at ``(lo + i + 1 - first) / every``. Returns the step
    whose probes left the set (``y`` holds them), or ``i1``; ``x`` is the state there."""
    n = x.size
    rows = step.shape[0]
    for i in range(i0, i1):
        zi = z[i - z_at]
        inside = True
        for r in range(rows):
            acc = zi[r]
            for c in range(n):
                acc += step[r, c] * x[c]
            y[r] = acc
            if r >= n and acc < 0.0:
                inside = False
        if not inside:
            return i
        for c in range(n):
            x[c] = y[c]
        q = lo + i + 1 - first
        if q >= 0 and q % every == 0 and q // every < n_rec:
            for c in range(n):
                xs[q // every, c] = x[c]
            modes[q // every] = mode
    return i1


def _gap(tau, coef, lam, gk, iw, c0):
    """A signed gap and its rate at tau: ``Re sum coef exp(lam tau) + Re sum gk exp(i w
    tau) + c0``."""
    value, rate = c0, 0.0
    for j in range(lam.size):
        e = coef[j] * np.exp(lam[j] * tau)
        value += e.real
        rate += (e * lam[j]).real
    for k in range(iw.size):
        e = gk[k] * np.exp(iw[k] * tau)
        value += e.real
        rate += (e * iw[k]).real
    return value, rate


def _root(coef, lam, gk, iw, c0, lo, f_lo, hi, f_hi, tol):
    """:func:`~floatover_fmu.models.piecewise._find_root_of` on :func:`_gap`."""
    x = hi - f_hi * (hi - lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
    for _ in range(100):
        f_x, rate = _gap(x, coef, lam, gk, iw, c0)
        if f_x < 0:
            hi = x
        else:
            lo = x
        if f_x == 0.0 or hi - lo <= tol:
            return x if f_x == 0.0 else hi
        step = f_x / rate if rate != 0 else np.inf
        x_new = x - step
        if not lo < x_new < hi:
            x_new = 0.5 * (lo + hi)
        elif abs(step) < 0.5 * tol:
            return min(hi, x_new + 0.5 * tol) if f_x >= 0 else x_new
        x = x_new
    return hi


def _particular(rotor, y_part, const, out):
    """``out = Re(rotor @ Y) + const``."""
    n = const.size
    for c in range(n):
        out[c] = const[c]
    for k in range(rotor.size):
        r = rotor[k]
        for c in range(n):
            out[c] += (r * y_part[k, c]).real


def segment(
    x,
    rotor,
    rotor_end,
    remaining,
    time_tol,
    probes,
    have_probes,
    lam,
    vec,
    vinv,
    y_part,
    const,
    g_part,
    g_const,
    left,
    omega,
    switched,
    x_out,
    rotor_out,
):
    """The rest of a step (``remaining`` [s]) from ``x`` in one contact set, its rotors
    ``exp(i w t)`` at the start ``rotor`` and at the step's end ``rotor_end``. The signed
    gaps at the quarters of the rest (``probes``, quarter by quarter, if ``have_probes``),
    the first quarter where one leaves, each leaving gap's crossing there, and the gaps
    switching within the time tolerance of the earliest, at the latest of theirs.
    Returns that instant (``x_out`` the state, ``rotor_out`` the rotors there, ``switched``
    the gaps), or -1.0 with ``x_out`` the state at the step's end."""
    n, m_modes, n_gaps = x.size, lam.size, g_const.size
    iw = 1j * omega
    xp = np.empty(n)
    _particular(rotor, y_part, const, xp)
    u = np.zeros(m_modes, dtype=np.complex128)
    for j in range(m_modes):
        acc = 0j
        for c in range(n):
            acc += vinv[j, c] * (x[c] - xp[c])
        u[j] = acc
    found = False
    tau = -1.0
    if remaining > time_tol:
        coef = np.empty((n_gaps, m_modes), dtype=np.complex128)
        for i in range(n_gaps):
            for j in range(m_modes):
                coef[i, j] = left[i, j] * u[j]
        gk = np.empty((n_gaps, omega.size), dtype=np.complex128)
        for i in range(n_gaps):
            for k in range(omega.size):
                gk[i, k] = g_part[k, i] * rotor[k]
        values = np.empty((n_gaps, 4))
        e_lam = np.empty(m_modes, dtype=np.complex128)
        e_w = np.empty(omega.size, dtype=np.complex128)
        for q in range(4):
            if have_probes:
                for i in range(n_gaps):
                    values[i, q] = probes[q * n_gaps + i]
                continue
            t_q = remaining * _QUARTERS[q]  # the exponentials once for every gap
            for j in range(m_modes):
                e_lam[j] = np.exp(lam[j] * t_q)
            for k in range(omega.size):
                e_w[k] = np.exp(iw[k] * t_q)
            for i in range(n_gaps):
                acc = g_const[i]
                for j in range(m_modes):
                    acc += (coef[i, j] * e_lam[j]).real
                for k in range(omega.size):
                    acc += (gk[i, k] * e_w[k]).real
                values[i, q] = acc
        first_q = 4
        for i in range(n_gaps):
            for j in range(min(first_q, 4)):
                if values[i, j] < 0.0:
                    first_q = j
                    break
        if first_q < 4:
            found = True
            hi = remaining * _QUARTERS[first_q]
            lo = remaining * _QUARTERS[first_q - 1] if first_q > 0 else 0.0
            roots = np.full(n_gaps, np.inf)
            for i in range(n_gaps):
                if values[i, first_q] >= 0.0:
                    continue
                if first_q > 0:
                    f_lo = values[i, first_q - 1]
                else:
                    f_lo = abs(_gap(0.0, coef[i], lam, gk[i], iw, g_const[i])[0])
                roots[i] = _root(
                    coef[i], lam, gk[i], iw, g_const[i], lo, f_lo, hi, values[i, first_q], time_tol
                )
            earliest = roots.min()
            tau = 0.0
            for i in range(n_gaps):
                switched[i] = roots[i] <= earliest + time_tol
                if switched[i] and roots[i] > tau:
                    tau = roots[i]
    if found:
        for k in range(omega.size):
            rotor_out[k] = rotor[k] * np.exp(iw[k] * tau)
        at = tau
    else:
        for k in range(omega.size):
            rotor_out[k] = rotor_end[k]
        at = remaining
    _particular(rotor_out, y_part, const, x_out)
    for j in range(m_modes):
        u[j] *= np.exp(lam[j] * at)
    for c in range(n):
        acc = 0j
        for j in range(m_modes):
            acc += vec[c, j] * u[j]
        x_out[c] += acc.real
    return tau

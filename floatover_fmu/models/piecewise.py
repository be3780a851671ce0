"""Exact solver for piecewise-linear systems under wave forcing.

Between contact events every system of the paper is linear and time-invariant
with a force made of harmonic components (:class:`~floatover_fmu.models.excitation.WaveExcitation`).
With the state augmented by the excitation's forcing states (``c_k = cos(w_k t + p_k)``,
``s_k = sin(w_k t + p_k)`` for each component and a constant 1), each contact mode ``k``
is ``X' = M_k X`` and the transition over a time ``tau`` is ``expm(M_k tau)``:
exact, whatever the step and whatever the number of components. Contact starts and ends where a linear gap function
``g(X) = L . X`` changes sign (contact while ``g < 0``). Crossings are found on
that exact solution:

* every step of length h is checked at h/4, h/2, 3h/4 and h (one 4 x n
  product with precomputed ``L expm(M_k tau_i)``), which also catches a short
  contact that starts and ends inside one step when it spans a quarter step;
* the crossing is bracketed there and refined by safeguarded Newton steps on
  the modal form ``g(tau) = Re sum_j a_j exp(lambda_j tau)`` to a time
  tolerance (1e-9 s by default); the state at the crossing is propagated in
  the same modal form (the generator's eigenvector matrix is required to be
  well conditioned, cond < 1e6, so this costs ~1e-10 relative at most).

The time grid is ``t_n = t0 + n h`` with integer n.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm

from floatover_fmu.errors import FloatoverError
from floatover_fmu.models import kernels

FREE, CONTACT = 0, 1
#: the exact solvers report their progress about every this many steps
PROGRESS_STEPS = 1 << 16


def first_negative_quarter(values) -> int:
    """The first quarter (0 to 3) of a step at which any gap's signed value, ``values[i]``
    its four quarters, is below zero; 4 when none is."""
    q = 4
    for row in values:
        for j in range(min(q, 4)):
            if row[j] < 0.0:
                q = j
                break
    return q


def record_grid(t0, t_end, h, record_from, record_every, width, mode_dtype):
    """A run's grid and its record: ``(n_steps, first, every, n_rec, xs, modes)``, the
    steps of ``h`` from ``t0`` to ``t_end``, the first recorded step (the first at or
    after ``record_from``), the record's stride and length, and its empty arrays of
    states (``width`` each) and modes."""
    n_steps = int(round((t_end - t0) / h))
    first = 0 if record_from is None else max(0, int(np.ceil((record_from - t0) / h - 1e-9)))
    every = int(record_every)
    n_rec = max((n_steps - first) // every + 1 if n_steps >= first else 0, 0)
    return n_steps, first, every, n_rec, np.empty((n_rec, width)), np.empty(n_rec, mode_dtype)


_QUARTERS = np.array([0.25, 0.5, 0.75, 1.0])
_add = np.add.reduce  # ndarray.sum without its Python-level wrapper (the same reduction)


#: sampled local maxima refined per interval: the best sample's neighbourhood need not hold
#: the maximum when two peaks are close in value (a stiff contact mode's oscillation on a
#: closure: the best of 64 samples led Newton to a peak 1.4e-4 below the highest)
_CANDIDATES = 3


def _candidates(values):
    """(N, C) sample indices to refine from in each row of ``values`` (N, S, -inf where a
    row has no sample): the best sample first (its inner neighbour when it is an end
    sample: a maximum just inside the end lies between them), then the best sampled local
    maxima; rows with fewer repeat the first."""
    best = np.argmax(values, axis=1)
    last = np.sum(values > -np.inf, axis=1) - 1
    best = np.clip(best, 1, np.maximum(last - 1, 1))
    inner = np.full(values.shape, -np.inf)
    peak = (values[:, 1:-1] >= values[:, :-2]) & (values[:, 1:-1] >= values[:, 2:])
    inner[:, 1:-1] = np.where(peak, values[:, 1:-1], -np.inf)
    count = min(_CANDIDATES, values.shape[1])
    order = np.argsort(-inner, axis=1)[:, :count]
    found = np.take_along_axis(inner, order, axis=1) > -np.inf
    order = np.where(found, order, best[:, None])
    order[:, 0] = best
    return order


def _newton_maxima(tau, lo, hi, scale, derivatives):
    """Newton's method on f' = 0 for many maxima at once, from their best samples ``tau``,
    kept inside ``[lo, hi]`` (the neighbouring samples); ``derivatives(a, tau_a)`` gives
    f' and f'' of the intervals ``a`` at ``tau_a``. A point stops where f is not concave,
    where its step falls below ``scale``, where it no longer moves (held at a bound: the
    maximum lies beyond the neighbouring sample) and where its step, already below 1e-8 of
    its bracket, stops shrinking (the round-off of f' reached: Newton's steps shrink
    quadratically until then). ``tau`` is
    refined in place and returned."""
    active = np.ones(tau.size, bool)
    previous = np.full(tau.size, np.inf)
    for _ in range(20):
        if not active.any():
            break
        a = np.flatnonzero(active)
        d1, d2 = derivatives(a, tau[a])
        concave = d2 < 0
        active[a[~concave]] = False
        a, d1, d2 = a[concave], d1[concave], d2[concave]
        step = d1 / d2
        old = tau[a]
        tau[a] = np.minimum(np.maximum(old - step, lo[a]), hi[a])
        size = np.abs(step)
        stalled = (size >= previous[a]) & (size < 1e-8 * (hi[a] - lo[a]))
        done = (size < scale[a]) | (tau[a] == old) | stalled
        previous[a] = size
        active[a[done]] = False
    return tau


class SolverError(FloatoverError, RuntimeError):
    """The exact solver cannot proceed (for example, too many events in one step)."""


class Event(NamedTuple):
    """A contact entry (``direction = +1``) or exit (``-1``) at time ``t`` [s]; with several
    contacts, ``contact`` is which one and ``mode`` the set of active contacts after it
    (a bit mask)."""

    t: float
    direction: int
    state: np.ndarray
    contact: int = 0
    mode: int = -1


@dataclass
class Trajectory:
    """States on the grid and the events between them.

    ``t`` [s] has one entry per recorded step, ``x`` the physical states
    (without the forcing and constant states), ``mode`` the contact mode at
    each recorded time.
    """

    t: np.ndarray
    x: np.ndarray
    mode: np.ndarray
    events: list = field(default_factory=list)


def augment(a, b_const, e_force, excitation):
    """The augmented generator ``[[A, e F, b], [0, W, 0]]`` of one contact mode.

    Parameters
    ----------
    a : (n, n) ndarray
        State matrix of the mode.
    b_const : (n,) ndarray
        Constant term of the mode (for example ``-k_lmu * gap / m``).
    e_force : (n,) ndarray
        Where the wave force enters (``1/m`` at the velocity row).
    excitation : WaveExcitation
        The wave: its force is ``coefficients() . states``, its states evolve by
        ``generator()`` (W); the last forcing state is the constant 1.
    """
    n, k = a.shape[0], excitation.n_states
    m = np.zeros((n + k, n + k))
    m[:n, :n] = a
    m[:n, n:] = np.multiply.outer(np.asarray(e_force, float), excitation.coefficients())
    m[:n, -1] = b_const
    m[n:, n:] = excitation.generator()
    return m


def conjugate_half(lam):
    """``(half, weight)``: the modes to sum over, one of each conjugate pair, and their
    weights (2 for a pair's, 1 for a real one). A real generator's eigenvalues come in
    exact conjugate pairs, so a sum over the modes of real data is a sum over one mode of
    each pair, doubled; when they do not pair exactly, every mode with weight 1."""
    upper, lower = lam[lam.imag > 0], lam[lam.imag < 0]
    if np.array_equal(np.sort_complex(upper), np.sort_complex(lower.conj())):
        half = np.flatnonzero(lam.imag >= 0)
        return half, np.where(lam[half].imag > 0, 2.0, 1.0)
    return np.arange(lam.size), np.ones(lam.size)


class _Mode:
    """Precomputed transitions and modal form of one contact mode."""

    def __init__(self, m, gap_row, h, sign):
        self.m = m
        n = m.shape[0]
        taus = h * np.array([0.25, 0.5, 0.75, 1.0])
        self.phi_h = expm(m * h)
        # one product gives the next state and the signed gap at the four probe times
        # (>= 0 while the state stays in this mode)
        probes = np.array([sign * gap_row @ expm(m * tau) for tau in taus])
        self.step = np.vstack([self.phi_h, probes])
        self.n = n
        lam, vec = np.linalg.eig(m)
        self.modal = np.linalg.cond(vec) < 1e6
        if self.modal:
            self.lam, self.vec, self.vinv = lam, vec, np.linalg.inv(vec)
            self.left = gap_row @ vec
            # exp(lambda tau) at the quarter probes of a whole step, for an event step's
            # first pass (it starts at the step's start)
            self.quarter_exp = np.exp(np.multiply.outer(h * _QUARTERS, lam))
            self.h = h
            self.half, self.weight = conjugate_half(lam)

    def gap_and_rate(self, coef, tau):
        e = coef * np.exp(self.lam * tau)
        return _add(e).real, (e @ self.lam).real

    def propagate(self, x0, tau):
        if self.modal:
            return (self.vec @ (np.exp(self.lam * tau) * (self.vinv @ x0))).real
        return expm(self.m * tau) @ x0


class PiecewiseLinearSystem:
    """A two-mode (free / contact) linear system under wave forcing, solved exactly.

    Parameters
    ----------
    free, contact : (n+k, n+k) ndarray
        Augmented generators (see :func:`augment`) without and with contact; k is the
        excitation's number of forcing states.
    gap_row : (n+k,) ndarray
        ``g(X) = gap_row . X``; contact while ``g < 0``.
    excitation : WaveExcitation
        The wave whose forcing states augment the state.
    names : list of str
        Names of the n physical states.
    """

    #: the record's mode type (a contact set as a bit mask in the several-contact systems)
    mode_dtype = np.int8
    #: one switching surface
    n_contacts = 1

    def __init__(self, free, contact, gap_row, excitation, names=None):
        self.generators = (np.asarray(free, float), np.asarray(contact, float))
        self.gap_row = np.asarray(gap_row, float)
        self.excitation = excitation
        self.n = self.generators[0].shape[0] - excitation.n_states
        self.names = list(names) if names is not None else [f"x{i}" for i in range(self.n)]
        self._modes, self._h = None, None

    def physical(self, mode) -> np.ndarray:
        """The (n, n) state matrix of a mode, without the forcing states."""
        return self.generators[mode][: self.n, : self.n]

    def augmented(self, x, t):
        return np.r_[np.asarray(x, float), self.excitation.states(t)]

    def mode_of(self, state):
        g = float(self.gap_row @ state)
        if g < 0:
            return CONTACT
        if g > 0:
            return FREE
        rate = float(self.gap_row @ self.generators[FREE] @ state)
        return CONTACT if rate < 0 else FREE

    def simulate(
        self,
        x0,
        t_end,
        h,
        *,
        t0=0.0,
        record_from=None,
        time_tol=1e-9,
        max_events_per_step=50,
        progress=None,
        record_every=1,
    ):
        """Integrate from ``x0`` at ``t0`` to ``t_end`` on the grid ``t0 + n h``.

        Parameters
        ----------
        x0 : (n,) ndarray
            Initial physical state.
        t_end : float
            End time [s]; rounded to a whole number of steps.
        h : float
            Grid step [s]; accuracy does not depend on it, event detection does
            (a contact shorter than about h/4 may be missed).
        record_from : float, optional
            Record states and events from this time on (default ``t0``).
        time_tol : float
            Event time tolerance [s].
        progress : callable, optional
            Called with the simulated time [s] every 2**16 steps and at the end.
        record_every : int
            Keep every ``record_every``-th grid point of the record (a long record held in
            less memory; the integration and the events are unchanged).
        """
        self._prepare(h)
        # whole augmented states are recorded (a row copy without slicing, 150 ns a step
        # less), cut to n at the end; with many forcing states (more than the physical
        # ones) the record holds the physical states only, each block of steps recorded
        # whole into a small buffer first (the record was 10 times the physical states
        # with 200 wave components)
        full = self._modes[0].n
        width = full if full <= 2 * self.n else self.n
        n_steps, first, d, n_rec, xs, modes = record_grid(
            t0, t_end, h, record_from, record_every, width, self.mode_dtype
        )
        events = []
        state = self.augmented(x0, t0)
        mode = self.mode_of(state)
        if first == 0 and n_rec:
            xs[0], modes[0] = state[:width], mode
        run = (t0, h, time_tol, max_events_per_step)
        chunk = PROGRESS_STEPS  # progress is reported between chunks of steps
        # the transient: no record, no events; its last step ends on the record's first point
        quiet = min(max(first - 1, 0), n_steps)
        for lo in range(0, quiet, chunk):
            hi = min(lo + chunk, quiet)
            state, mode = self._advance(state, mode, lo, hi, None, run)
            if progress is not None:
                progress(t0 + hi * h)
        if first > 0 and n_rec:
            state, mode = self._advance(state, mode, first - 1, first, None, run)
            xs[0], modes[0] = state[:width], mode
        start = first
        if d == 1 and width == full:
            for lo in range(start, n_steps, chunk):
                hi = min(lo + chunk, n_steps)
                state, mode = self._record(state, mode, lo, hi, events, run, xs, modes, first)
                if progress is not None:
                    progress(t0 + hi * h)
        elif d == 1:  # whole states into a buffer of 1,024 steps, their physical part kept
            block = np.empty((1024, full))
            for lo in range(start, n_steps, 1024):
                hi = min(lo + 1024, n_steps)
                k = lo + 1 - first
                state, mode = self._record(
                    state, mode, lo, hi, events, run, block, modes[k : k + hi - lo], lo + 1
                )
                xs[k : k + hi - lo] = block[: hi - lo, :width]
                if progress is not None and (hi - start) % chunk < 1024:
                    progress(t0 + hi * h)
        else:
            for q in range(1, n_rec):
                lo = start + (q - 1) * d
                state, mode = self._advance(state, mode, lo, lo + d, events, run)
                xs[q], modes[q] = state[:width], mode
                if progress is not None and not q % max(1, chunk // d):
                    progress(t0 + (lo + d) * h)
            if n_rec:
                lo = start + (n_rec - 1) * d
                state, mode = self._advance(state, mode, lo, n_steps, events, run)
        if progress is not None:
            progress(t0 + n_steps * h)
        t = t0 + h * np.arange(first, n_steps + 1, d)
        return Trajectory(t=t, x=xs[:, : self.n], mode=modes, events=events)

    def _prepare(self, h):
        """The modes' transitions for the step h (once per step length)."""
        if self._h != h:
            self._modes = [
                _Mode(m, self.gap_row, h, s)
                for m, s in zip(self.generators, (1.0, -1.0), strict=True)
            ]
            self._h = h

    def _advance(self, state, mode, lo, hi, events, run):
        """Steps ``lo`` to ``hi`` (grid indices) without recording; events go to ``events``
        unless it is None."""
        t0, h, time_tol, max_events = run
        modes_, full, with_events = self._modes, self._modes[0].n, self._step_with_events
        for step in range(lo, hi):
            y = modes_[mode].step @ state
            probes = y[full:].tolist()
            if min(probes) >= 0.0:
                state = y[:full]
            else:
                state, mode = with_events(
                    state, mode, t0 + step * h, h, time_tol, events, max_events, probes
                )
        return state, mode

    def _record(self, state, mode, lo, hi, events, run, xs, modes, first):
        """:meth:`_advance`, recording the state after every step at ``step + 1 - first``.
        The same loop written twice on purpose: this is the solver's innermost loop, and a
        test of whether to record would cost every step."""
        t0, h, time_tol, max_events = run
        modes_, full, with_events = self._modes, self._modes[0].n, self._step_with_events
        for step in range(lo, hi):
            y = modes_[mode].step @ state
            probes = y[full:].tolist()
            if min(probes) >= 0.0:
                state = y[:full]
            else:
                state, mode = with_events(
                    state, mode, t0 + step * h, h, time_tol, events, max_events, probes
                )
            xs[step + 1 - first] = state
            modes[step + 1 - first] = mode
        return state, mode

    def maximum(self, x_start, t_start, duration, mode, row, *, samples=64):
        """Exact maximum of ``row . x(t)`` over ``[t_start, t_start + duration]`` in one mode.

        ``row`` acts on the physical state. The mode's modal form gives
        ``f(tau) = Re sum c_j exp(lambda_j tau)``; the best of ``samples`` points
        is refined by Newton's method on ``f'``. Returns ``(value, time)``.
        """
        if self._modes is None:
            raise SolverError("maximum() needs a simulate() call first")
        m = self._modes[mode]
        x0 = self.augmented(x_start, t_start)
        full = np.zeros(m.n)
        full[: self.n] = row
        c = (full @ m.vec) * (m.vinv @ x0)
        taus = np.linspace(0.0, duration, samples)
        values = (np.exp(np.multiply.outer(taus, m.lam)) @ c).real
        i = int(np.argmax(values))
        best, best_tau = values[i], taus[i]
        if 0 < i < samples - 1:
            tau = taus[i]
            for _ in range(20):
                e = c * np.exp(m.lam * tau)
                d1, d2 = (e @ m.lam).real, (e @ m.lam**2).real
                if d2 >= 0:
                    break
                step = d1 / d2
                tau = min(max(tau - step, taus[i - 1]), taus[i + 1])
                if abs(step) < 1e-12 * max(duration, 1.0):
                    break
            value = (c @ np.exp(m.lam * tau)).real
            if value > best:
                best, best_tau = value, tau
        return float(best), float(t_start + best_tau)

    def maxima(self, x_starts, t_starts, durations, mode, rows, *, samples=64, chunk=256):
        """:meth:`maximum` of several linear functions over many intervals at once.

        ``x_starts`` (N, n) and ``t_starts``, ``durations`` (N,) give the intervals, all in
        ``mode``; ``rows`` (R, n) the functions of the physical state, or (R, n + k) of the
        augmented one (a constant in the last column). Returns the (N, R) maxima. The same samples
        and Newton steps as :meth:`maximum`, for all intervals together (an array operation
        over the intervals rather than a Python call per interval).
        """
        if self._modes is None:
            raise SolverError("maxima() needs a simulate() call first")
        m = self._modes[mode]
        if not m.modal:
            raise SolverError("maxima() needs a mode with a modal form")
        x_starts = np.atleast_2d(np.asarray(x_starts, float))
        t_starts = np.asarray(t_starts, float)
        durations = np.asarray(durations, float)
        rows = np.atleast_2d(np.asarray(rows, float))
        exc = self.excitation
        if rows.shape[1] == self.n:  # rows over the physical state, else the augmented one
            full = np.zeros((rows.shape[0], self.n + exc.n_states))
            full[:, : self.n] = rows
        else:
            full = rows
        # a ramp's particular solution a + b tau (rows . (a + b tau) added to the modal sum)
        ramped = getattr(m, "keep", None) is not None
        if ramped:
            kept = full[:, m.keep]
            left = kept @ m.vec  # (R, n_modes)
            row_a, row_b = kept @ m.poly_a, kept @ m.poly_b + full[:, m.ramp]
        else:
            left = full @ m.vec  # (R, n_modes)
        out = np.empty((len(t_starts), rows.shape[0]))
        for lo in range(0, len(t_starts), chunk):
            sl = slice(lo, lo + chunk)
            x0 = np.hstack([x_starts[sl], exc.states_many(t_starts[sl])])
            dur = durations[sl]
            if ramped:
                tau0 = x0[:, m.ramp]
                x0 = m.reduced(x0)
                alpha = row_a + np.multiply.outer(tau0, row_b)  # (N, R)
            w = x0 @ m.vinv.T  # (N, n_modes)
            taus = np.linspace(0.0, dur, samples, axis=1)  # as np.linspace per interval
            # exp(lambda tau_s) on the evenly spaced samples as powers of one step's factor,
            # for one mode of each complex-conjugate pair (the sum is real: twice its real
            # part stands for the pair)
            half, weight = m.half, m.weight
            expo = np.empty((len(dur), samples, half.size), complex)
            expo[:, 0] = 1.0
            expo[:, 1:] = np.exp(np.multiply.outer(taus[:, 1], m.lam[half]))[:, None, :]
            np.cumprod(expo, axis=1, out=expo)
            coefs = left[:, None, :] * w  # (R, N, n_modes)
            sampled = coefs[:, :, half] * weight
            all_values = np.matmul(expo, sampled.transpose(1, 2, 0)).real  # (N, S, R)
            if ramped:
                all_values += alpha[:, None, :] + np.multiply.outer(taus, row_b)
            lam_h = m.lam[half]
            lam_h2 = lam_h**2
            for r in range(rows.shape[0]):
                # one mode of each conjugate pair, weighted, as the samples above: the sums
                # are real, and the exponentials half as many
                c = sampled[r]
                values = all_values[:, :, r]
                beta = float(row_b[r]) if ramped else 0.0
                cands = _candidates(values)
                best = values.max(axis=1)
                for i in cands.T:  # Newton from each of the best sampled peaks
                    inner = (i > 0) & (i < samples - 1)
                    if not inner.any():
                        continue
                    k = np.flatnonzero(inner)
                    ck, ik = c[k], i[k]
                    tau = taus[k, ik]
                    lo_b, hi_b = taus[k, ik - 1], taus[k, ik + 1]
                    scale = 1e-12 * np.maximum(dur[k], 1.0)

                    def derivatives(a, t, ck=ck, lam_h=lam_h, lam_h2=lam_h2, beta=beta):
                        e = ck[a] * np.exp(np.multiply.outer(t, lam_h))
                        return (e @ lam_h).real + beta, (e @ lam_h2).real

                    tau = _newton_maxima(tau, lo_b, hi_b, scale, derivatives)
                    value = (ck * np.exp(np.multiply.outer(tau, lam_h))).sum(axis=1).real
                    if ramped:
                        value = value + alpha[k, r] + beta * tau
                    best[k] = np.where(value > best[k], value, best[k])
                out[sl, r] = best
        return out

    def _step_with_events(self, state, mode, t_start, h, time_tol, events, max_events, probes=None):
        # the solver's hot path: the same arithmetic as the modal formulas in _Mode, with
        # Python floats for the scalars (numpy scalars cost more per operation)
        elapsed = 0.0
        modes, n, exp, outer = self._modes, self.n, np.exp, np.multiply.outer
        for _ in range(max_events):
            remaining = h - elapsed
            m = modes[mode]
            if remaining <= time_tol:
                return m.propagate(state, remaining), mode
            if not m.modal:
                raise SolverError("the exact solver needs a diagonalizable generator")
            w = m.vinv @ state
            coef = m.left * w
            if elapsed == 0.0 and remaining == m.h:
                quarters = m.quarter_exp
            else:
                quarters = exp(outer(remaining * _QUARTERS, m.lam))
            sign = 1.0 if mode == FREE else -1.0
            values = ((quarters @ coef).real * sign).tolist()
            first_out = -1
            for i in range(4):
                if values[i] < 0:
                    first_out = i
                    break
            if first_out < 0:  # the last quarter is exp(lambda remaining)
                return (m.vec @ (quarters[3] * w)).real, mode
            hi, f_hi = float(remaining * _QUARTERS[first_out]), values[first_out]
            if first_out > 0:
                lo, f_lo = float(remaining * _QUARTERS[first_out - 1]), values[first_out - 1]
            else:
                lo, f_lo = 0.0, abs(float(_add(coef).real))
            tau = self._find_root(m, coef, lo, f_lo, hi, f_hi, sign, time_tol)
            state = (m.vec @ (exp(m.lam * tau) * w)).real
            elapsed += tau
            mode = 1 - mode
            if events is not None:
                events.append(
                    Event(
                        t=t_start + elapsed,
                        direction=+1 if mode == CONTACT else -1,
                        state=state[:n].copy(),
                        mode=mode,
                    )
                )
        raise SolverError(
            f"more than {max_events} contact events in one step at "
            f"t = {t_start:.6g} s; reduce the step"
        )

    @staticmethod
    def _find_root(m, coef, lo, f_lo, hi, f_hi, s, tol):
        """Crossing of g on [lo, hi]: g is inside the mode (s g >= 0) at lo, outside at hi.

        ``f_lo``, ``f_hi`` are ``s g`` there. Newton steps from a secant guess, kept
        inside the bracket (which shrinks with every evaluation); bisection when
        Newton leaves it.
        """
        lam, exp = m.lam, np.exp

        def g(x):
            e = coef * exp(lam * x)
            return float(_add(e).real) * s, float((e @ lam).real) * s

        return _find_root_of(g, lo, f_lo, hi, f_hi, tol)


# -- many components: the particular solutions superposed ------------------------------
class _SuperposedMode:
    """One contact mode ``x' = A x + b + e F(t)`` with ``F = Re sum_k phi_k exp(i w_k t)``:
    its modal form, its particular solution ``x_p(t) = Re sum_k Y_k exp(i w_k t) + c`` and
    the gap's ``g_p(t) = L . x_p(t) + offset``."""

    def __init__(self, a, b, e, gap_row, offset, phasors, omega):
        self.a = np.asarray(a, float)
        lam, vec = np.linalg.eig(self.a)
        if np.linalg.cond(vec) >= 1e6:
            raise SolverError("the exact solver needs a diagonalizable generator")
        self.lam, self.vec, self.vinv = lam, vec, np.linalg.inv(vec)
        self.const = -np.linalg.solve(self.a, np.asarray(b, float))
        # (i w_k I - A)^-1 e phi_k in the modal basis: one division per mode and component
        ve = self.vinv @ np.asarray(e, float)
        resolvent = ve[None, :] / (1j * omega[:, None] - lam[None, :])
        self.Y = (phasors[:, None] * resolvent) @ vec.T  # (K, n)
        self.G = self.Y @ gap_row  # (K,)
        self.g_const = float(gap_row @ self.const + offset)
        self.left = gap_row @ vec
        self.omega = omega

    def particular(self, rotor):
        """x_p at the times whose phasors ``exp(i w_k t)`` are the rows of ``rotor``."""
        return (rotor @ self.Y).real + self.const


class SuperposedSystem:
    """A two-mode linear system under a wave of many components, solved exactly.

    The same solution and event location as :class:`PiecewiseLinearSystem`, written as
    the homogeneous solution (the modal form of each mode's A) plus the superposed
    particular solution of each component (DESIGN.md section 6), so the state keeps its
    physical size and a step costs ``O(n^2 + n K)`` rather than ``O((n + 2K)^2)``. The
    particular solutions on the grid are computed a block of steps at a time, as one
    real matrix product with precomputed rotations ``exp(i w_k m h)``.

    Parameters
    ----------
    modes : [(A, b), (A_c, b_c)]
        The free and the contact mode: state matrices and constant terms.
    e_force : (n,) ndarray
        Where the wave force enters.
    gap_row, gap_offset
        ``g(x) = gap_row . x + gap_offset``; contact while ``g < 0``.
    excitation : WaveExcitation
    names : list of str
    """

    block = 256
    n_contacts = 1
    #: the grid and event loops compiled (:mod:`~floatover_fmu.models.kernels`) when numba
    #: is installed; False keeps them in numpy
    compiled = True

    def __init__(self, modes, e_force, gap_row, gap_offset, excitation, names=None):
        self.excitation = excitation
        # the rotation tables hold about 160 bytes per step of a block and component: past
        # 8,192 components the block shortens so that they stay near 330 MB (a block only
        # groups the steps: the solution is the same)
        self.block = int(np.clip((1 << 21) // max(excitation.omega.size, 1), 16, 256))
        self.gap_row = np.asarray(gap_row, float)
        self.gap_offset = float(gap_offset)
        self.e_force = np.asarray(e_force, float)
        # F(t) = sum a (Re X cos + Im X sin) = Re sum a conj(X) exp(i p) exp(i w t)
        self.phasors = excitation.phasors()
        self.omega = excitation.omega
        self.modes = [
            _SuperposedMode(a, b, e_force, self.gap_row, self.gap_offset, self.phasors, self.omega)
            for a, b in modes
        ]
        self.n = self.gap_row.size
        self.names = list(names) if names is not None else [f"x{i}" for i in range(self.n)]
        self._h = None
        # [Y_j, Y_other] by starting mode j: both particular solutions in one product
        ys = [m.Y for m in self.modes]
        self._pair = [np.hstack([ys[0], ys[1]]), np.hstack([ys[1], ys[0]])]

    def physical(self, mode) -> np.ndarray:
        return self.modes[mode].a

    def gap(self, x) -> float:
        return float(self.gap_row @ x + self.gap_offset)

    def mode_of(self, x, t):
        g = self.gap(x)
        if g < 0:
            return CONTACT
        if g > 0:
            return FREE
        m = self.modes[FREE]
        force = float((self.phasors * self._rotor(t)).real.sum())
        rate = self.gap_row @ (m.a @ x - m.a @ m.const + self.e_force * force)
        return CONTACT if rate < 0 else FREE

    def _arrays(self, mode):
        """Mode ``mode``'s arrays for :func:`~floatover_fmu.models.kernels.segment`: its
        modal form, particular solution and gap, signed to be >= 0 inside the mode."""
        m = self.modes[mode]
        sign = 1.0 if mode == FREE else -1.0
        if getattr(m, "signed", None) is None:
            m.signed = (m.lam, m.vec, m.vinv, m.Y, m.const, sign * m.G[:, None],
                        np.array([sign * m.g_const]), sign * m.left[None, :])  # fmt: skip
        return m.signed

    def _prepare(self, h):
        if self._h == h:
            return
        b = self.block
        k = np.arange(b + 1)
        # rotations over a block: whole steps, and the quarter probes of each step
        self._rot = np.exp(1j * np.multiply.outer(k * h, self.omega))  # (B+1, K)
        quarters = (np.arange(b)[:, None] + _QUARTERS[None, :]).ravel() * h
        self._rot_q = np.exp(1j * np.multiply.outer(quarters, self.omega))  # (4B, K)
        self._rot_real = np.hstack([self._rot.real, -self._rot.imag])
        self._rot_q_real = np.hstack([self._rot_q.real, -self._rot_q.imag])
        taus = h * _QUARTERS
        self._step = []
        for j, m in enumerate(self.modes):
            sign = 1.0 if j == FREE else -1.0
            phi = (m.vec @ (np.exp(m.lam * h)[:, None] * m.vinv)).real
            probes = np.array([sign * (m.left * np.exp(m.lam * tau)) @ m.vinv for tau in taus]).real
            self._step.append(np.vstack([phi, probes]))
        self._h = h

    def _blocks(self, t_start):
        """For both modes and the block of steps from ``t_start``: the particular solution
        at its grid points (B+1, n) and the step offsets Z (B, n+4) such that a step from
        grid point i is ``step @ x + Z[i]`` (next state, then the four signed gaps). Both
        modes in one product each: the rotation tables are read once per block."""
        n = self.n
        phase = self._rotor(t_start)
        w = np.hstack([phase[:, None] * m.Y for m in self.modes])  # (K, 2n)
        xp_both = self._rot_real @ np.vstack([w.real, w.imag])  # (B+1, 2n)
        g = np.column_stack([phase * m.G for m in self.modes])  # (K, 2)
        gp_both = self._rot_q_real @ np.vstack([g.real, g.imag])  # (4B, 2)
        out = []
        for j, m in enumerate(self.modes):
            xp = xp_both[:, j * n : (j + 1) * n] + m.const
            gp = (gp_both[:, j] + m.g_const).reshape(-1, 4)
            sign = 1.0 if j == FREE else -1.0
            z = np.empty((self.block, n + 4))
            z[:, :n] = xp[1:]
            z[:, n:] = sign * gp
            z -= xp[:-1] @ self._step[j].T
            out.append((xp, z))
        return out

    def simulate(
        self,
        x0,
        t_end,
        h,
        *,
        t0=0.0,
        record_from=None,
        time_tol=1e-9,
        max_events_per_step=50,
        progress=None,
        record_every=1,
    ):
        """As :meth:`PiecewiseLinearSystem.simulate`."""
        self._prepare(h)
        n_steps, first, d, n_rec, xs, modes = record_grid(
            t0, t_end, h, record_from, record_every, self.n, np.int8
        )
        events = []
        x = np.asarray(x0, float).copy()
        mode = self.mode_of(x, t0)
        if first == 0 and n_rec:
            xs[0], modes[0] = x, mode
        n = self.n
        steps = self._step
        loops = kernels.compiled() if self.compiled else None
        y = np.empty(n + 4)
        report = max(1, PROGRESS_STEPS // self.block)
        for blk, lo in enumerate(range(0, n_steps, self.block)):
            hi = min(lo + self.block, n_steps)
            t_blk = t0 + lo * h
            cache = self._blocks(t_blk)
            rotor_blk = self._rotor(t_blk)

            def xp_at(j, k, cache=cache):
                # the particular solution of mode j at the block's grid point k
                return cache[j][0][k]

            i = 0
            while loops is not None and i < hi - lo:  # the compiled loops
                stop = loops.advance(
                    steps[mode], cache[mode][1], 0, x, i, hi - lo, y, xs, modes, mode, lo,
                    first, d, n_rec,
                )  # fmt: skip
                if stop == hi - lo:
                    break
                step = lo + stop
                x, mode = compiled_event_step(
                    loops.segment, self._arrays, self.omega, x, mode, t0 + step * h, h,
                    time_tol, events if step >= first else None, max_events_per_step,
                    y[n:].copy(), rotor_blk * self._rot[stop], rotor_blk * self._rot[stop + 1],
                )  # fmt: skip
                q = step + 1 - first
                if q >= 0 and q % d == 0 and q // d < n_rec:
                    xs[q // d], modes[q // d] = x, mode
                i = stop + 1
            for i in range(0 if loops is None else hi - lo, hi - lo):  # the numpy loops
                step = lo + i
                c = cache[mode]
                y = steps[mode] @ x + c[1][i]
                if min(y[n:].tolist()) >= 0.0:
                    x = y[:n]
                else:
                    x, mode = self._step_with_events(
                        x,
                        mode,
                        t0 + step * h,
                        h,
                        time_tol,
                        events if step >= first else None,
                        max_events_per_step,
                        y[n:].tolist(),
                        rotor_blk * self._rot[i],
                        c[0][i],
                        lambda j, k=i + 1, xp_at=xp_at: xp_at(j, k),
                    )
                q = step + 1 - first
                if q >= 0 and q % d == 0 and q // d < n_rec:
                    xs[q // d], modes[q // d] = x, mode
            if progress is not None and not (blk + 1) % report:
                progress(t0 + hi * h)
        if progress is not None:
            progress(t0 + n_steps * h)
        t = t0 + h * np.arange(first, n_steps + 1, d)
        return Trajectory(t=t, x=xs, mode=modes, events=events)

    # -- one step with events --------------------------------------------------------------
    def _rotor(self, t):
        return np.exp(1j * self.omega * t)

    def _step_with_events(
        self, x, mode, t_start, h, time_tol, events, max_events, probes, rotor, xp_start, xp_end
    ):
        """One step from ``x`` at ``t_start`` through its events. From the caller: the
        signed gaps at the step's quarters (``probes``), the phasors ``exp(i w t_start)``
        (``rotor``), the particular solution of the starting mode there (``xp_start``) and
        ``xp_end(mode)``, that of a mode at the step's end."""
        elapsed = 0.0
        iw = 1j * self.omega
        exp, outer = np.exp, np.multiply.outer
        m = self.modes[mode]
        u = m.vinv @ (x - xp_start)
        values = probes
        for _ in range(max_events):
            remaining = h - elapsed
            if remaining <= time_tol:
                break
            coef = m.left * u
            gk = m.G * rotor
            sign = 1.0 if mode == FREE else -1.0
            if values is None:  # the quarters of what is left of the step
                taus = remaining * _QUARTERS
                quarter = exp(iw * taus[0])
                q1 = gk * quarter  # gk rotated by a quarter, a half, ... of the rest
                q2 = q1 * quarter
                q3 = q2 * quarter
                particular = [_add(q1).real, _add(q2).real, _add(q3).real]
                particular.append(_add(q3 * quarter).real)
                homogeneous = (exp(outer(taus, m.lam)) @ coef).real.tolist()
                values = [
                    sign * (hv + pv + m.g_const)
                    for hv, pv in zip(homogeneous, particular, strict=True)
                ]
            first_out = -1
            for i in range(4):
                if values[i] < 0:
                    first_out = i
                    break
            if first_out < 0:
                break

            def g(tau, coef=coef, gk=gk, m=m, sign=sign):
                e = coef * exp(m.lam * tau)
                r = gk * exp(iw * tau)
                value = _add(e).real + _add(r).real + m.g_const
                rate = (e @ m.lam).real + (r @ iw).real
                return sign * float(value), sign * float(rate)

            hi_, f_hi = float(remaining * _QUARTERS[first_out]), values[first_out]
            if first_out > 0:
                lo_, f_lo = float(remaining * _QUARTERS[first_out - 1]), values[first_out - 1]
            else:
                lo_, f_lo = 0.0, abs(g(0.0)[0])
            tau = _find_root_of(g, lo_, f_lo, hi_, f_hi, time_tol)
            rotor = rotor * exp(iw * tau)
            nxt = self.modes[1 - mode]
            both = (rotor @ self._pair[mode]).real  # both modes' particular solutions
            n = self.n
            x = (m.vec @ (exp(m.lam * tau) * u)).real + both[:n] + m.const
            u = nxt.vinv @ (x - both[n:] - nxt.const)
            elapsed += tau
            mode, m, values = 1 - mode, nxt, None
            if events is not None:
                events.append(
                    Event(
                        t=t_start + elapsed,
                        direction=+1 if mode == CONTACT else -1,
                        state=x.copy(),
                        mode=mode,
                    )
                )
        else:
            raise SolverError(
                f"more than {max_events} contact events in one step at "
                f"t = {t_start:.6g} s; reduce the step"
            )
        return (m.vec @ (exp(m.lam * remaining) * u)).real + xp_end(mode), mode

    # -- exact maxima over contacts ----------------------------------------------------------
    def maxima(self, x_starts, t_starts, durations, mode, rows, *, chunk=64):
        """As :meth:`PiecewiseLinearSystem.maxima`: the (N, R) maxima of ``rows . x(t)``
        over each interval, from the mode's exact solution.

        Each interval in pieces of at most two of the mode's fastest oscillations, 64
        samples over each, the best refined by Newton's method on the exact derivative
        (:func:`piece_maxima`)."""
        return piece_maxima(self.modes[mode], self.omega, x_starts, t_starts, durations, rows)


def piece_maxima(m, omega, x_starts, t_starts, durations, rows):
    """The (N, R) maxima of ``rows . x(t)`` over each interval in the contact set ``m`` of
    a superposed solver (its modal form ``lam``, ``vec``, ``vinv``, its particular solution
    ``Y``, ``const`` and ``particular(rotor)``, the rotors ``exp(i w t)``): each interval
    in pieces, each piece sampled and refined by :func:`_maxima`."""
    # a long interval is sampled in pieces, each from its exact start state, so that
    # every oscillation of the contact set gets 32 samples or more however long the
    # closure (a closure held to the run's end holds many of its cycles; 64 samples
    # over the whole missed a peak by 3.5e-4). The pieces overlap by two samples, so
    # that a peak near a piece's end is inside the next piece too and is refined
    # there (Newton starts from interior samples only). They are also short enough
    # for the waves' Taylor polynomials (:func:`_maxima`).
    x_starts = np.atleast_2d(np.asarray(x_starts, float))
    t_starts = np.asarray(t_starts, float)
    durations = np.asarray(durations, float)
    fastest = float(np.abs(m.lam.imag).max())
    longest = 0.9 * _TAYLOR_SPAN / float(omega.max()) if omega.size else np.inf
    if fastest > 0:
        longest = min(longest, 63 * 2 * np.pi / (32 * fastest))
    pieces = np.maximum(np.ceil(durations / longest - 1e-9), 1).astype(np.int64)
    owner = np.repeat(np.arange(len(durations)), pieces)
    first = np.r_[0, np.cumsum(pieces)[:-1]]
    k = np.arange(owner.size) - np.repeat(first, pieces)  # the piece's index in its interval
    share = np.repeat(durations / pieces, pieces)
    lap = np.where(np.repeat(pieces, pieces) > 1, share * (2 / 63), 0.0)
    tau = np.maximum(k * share - lap, 0.0)
    length = np.minimum((k + 1) * share + lap, np.repeat(durations, pieces)) - tau
    starts = x_starts[owner]
    later = np.flatnonzero(k > 0)
    if later.size:
        iw = 1j * omega
        rotor = np.exp(np.multiply.outer(t_starts[owner[later]], iw))
        u = (starts[later] - m.particular(rotor)) @ m.vinv.T
        rotor *= np.exp(np.multiply.outer(tau[later], iw))
        homogeneous = (u * np.exp(np.multiply.outer(tau[later], m.lam))) @ m.vec.T
        starts[later] = homogeneous.real + m.particular(rotor)
    out = _maxima(m, omega, starts, t_starts[owner] + tau, length, rows)
    return np.maximum.reduceat(out, first, axis=0) if len(first) else out


#: the largest ``w_max tau`` over which a piece's particular part is summed as its Taylor
#: polynomial (its terms stay below e^4 = 55 of the amplitudes' sum, so the cancellation
#: costs 55 ulps at most); :func:`piece_maxima` cuts longer intervals
_TAYLOR_SPAN = 4.0


def _taylor_degree(span) -> int:
    """The least degree D whose remainder of ``exp(i y)``, ``|y|^(D+1) / (D+1)!``, is
    below 1e-17 for ``|y| <= span``."""
    degree, bound = 0, span
    while bound > 1e-17:
        degree += 1
        bound *= span / (degree + 1)
    return degree


def _maxima(m, omega, x_starts, t_starts, durations, rows, *, samples=64, chunk=256):
    """The (N, R) maxima of ``rows . x(t)`` over each interval in the contact set ``m``:
    64 samples over each, refined by Newton's method from the best (as
    :meth:`PiecewiseLinearSystem.maxima`). Over an interval the particular part of each
    row, ``Re sum_k c_k exp(i w_k tau)``, is its Taylor polynomial in tau, summed to a
    remainder below 1e-17 of the amplitudes (:func:`_taylor_degree`): a polynomial of
    degree about 15 instead of an exponential per component and sample, the same values
    to round-off. The homogeneous part is the modal form's, on one mode of each
    conjugate pair."""
    n_rows = rows.shape[0]
    out = np.empty((len(t_starts), n_rows))
    if not len(t_starts):
        return out
    span = float(np.abs(omega).max() * durations.max()) if omega.size else 0.0
    degree = _taylor_degree(span)
    powers = np.arange(degree + 1)
    # (i w)^j / j! for each component and power j
    taylor = np.cumprod(
        np.hstack([np.ones((omega.size, 1)), np.multiply.outer(1j * omega, 1.0 / powers[1:])]),
        axis=1,
    )
    py = m.Y @ rows.T  # (K, R)
    weights = (py[:, :, None] * taylor[:, None, :]).reshape(omega.size, -1)  # (K, R (D+1))
    pc = rows @ m.const
    half, weight = conjugate_half(m.lam)
    lam_h = m.lam[half]
    lam_h2 = lam_h**2
    left = (rows @ m.vec)[:, half] * weight  # (R, modes of one per pair)
    d1_rows = powers[1:].astype(float)
    d2_rows = (powers[2:] * (powers[2:] - 1)).astype(float)
    for lo in range(0, len(t_starts), chunk):
        sl = slice(lo, lo + chunk)
        dur = durations[sl]
        rotor = np.exp(np.multiply.outer(t_starts[sl], 1j * omega))  # (N, K)
        u = (x_starts[sl] - m.particular(rotor)) @ m.vinv[half].T  # (N, modes)
        poly = (rotor @ weights).real.reshape(len(dur), n_rows, degree + 1)  # (N, R, D+1)
        taus = np.linspace(0.0, dur, samples, axis=1)  # (N, S)
        expo = np.empty((len(dur), samples, half.size), complex)
        expo[:, 0] = 1.0
        expo[:, 1:] = np.exp(np.multiply.outer(taus[:, 1], lam_h))[:, None, :]
        np.cumprod(expo, axis=1, out=expo)
        coefs = left[:, None, :] * u  # (R, N, modes)
        values = np.matmul(expo, coefs.transpose(1, 2, 0)).real  # (N, S, R)
        vander = taus[:, :, None] ** powers  # (N, S, D+1)
        values += np.matmul(vander, poly.transpose(0, 2, 1))
        for r in range(n_rows):
            c, a_r = coefs[r], poly[:, r, :]
            vals = values[:, :, r]
            cands = _candidates(vals)
            best = vals.max(axis=1)
            for i in cands.T:  # Newton from each of the best sampled peaks
                inner = (i > 0) & (i < samples - 1)
                if not inner.any():
                    continue
                k = np.flatnonzero(inner)
                ck, ak, ik = c[k], a_r[k], i[k]
                tau = taus[k, ik]
                lo_b, hi_b = taus[k, ik - 1], taus[k, ik + 1]
                scale = 1e-12 * np.maximum(dur[k], 1.0)

                def derivatives(a, t, ck=ck, ak=ak):
                    e = ck[a] * np.exp(np.multiply.outer(t, lam_h))
                    tp = t[:, None] ** powers[:-1]
                    d1 = (e @ lam_h).real + np.einsum("ij,ij->i", ak[a, 1:] * d1_rows, tp)
                    d2 = (e @ lam_h2).real + np.einsum(
                        "ij,ij->i", ak[a, 2:] * d2_rows, tp[:, : degree - 1]
                    )
                    return d1, d2

                tau = _newton_maxima(tau, lo_b, hi_b, scale, derivatives)
                value = (ck * np.exp(np.multiply.outer(tau, lam_h))).sum(axis=1).real
                value += np.einsum("ij,ij->i", ak, tau[:, None] ** powers)
                best[k] = np.where(value > best[k], value, best[k])
            out[sl.start + np.arange(len(dur)), r] = best + pc[r]
    return out


def compiled_event_step(
    segment, arrays, omega, x, mode, t_start, h, time_tol, events, max_events, probes, rotor,
    rotor_end,
):  # fmt: skip
    """One step of a superposed solver from ``x`` at ``t_start`` through its events, on the
    compiled :func:`~floatover_fmu.models.kernels.segment` (the numpy event steps'
    arithmetic). ``arrays(mode)``: the contact set's modal form, particular solution and
    signed gaps (``lam, vec, vinv, Y, const, G, g_const, left``), ``omega`` the waves'
    frequencies; ``probes``: the signed
    gaps at the step's quarters; ``rotor``, ``rotor_end``: ``exp(i w t)`` at the step's
    start and end. Returns the state at the step's end and its mode."""
    elapsed, count, have = 0.0, 0, True
    lam, vec, vinv, y_part, const, g_part, g_const, left = arrays(mode)
    switched = np.zeros(g_const.size, bool)
    x_out, rotor_out = np.empty(x.size), np.empty(rotor.size, complex)
    while count < max_events:
        tau = segment(
            x, rotor, rotor_end, h - elapsed, time_tol, probes, have, lam, vec, vinv, y_part,
            const, g_part, g_const, left, omega, switched, x_out, rotor_out,
        )  # fmt: skip
        if tau < 0:
            return x_out.copy(), mode
        x, rotor, have = x_out.copy(), rotor_out.copy(), False
        elapsed += tau
        which = np.flatnonzero(switched).tolist()
        for i in which:
            mode ^= 1 << i
        if events is not None:
            t_event = t_start + elapsed
            for i in which:
                direction = +1 if mode >> i & 1 else -1
                events.append(Event(t_event, direction, x.copy(), contact=i, mode=mode))
        count += len(which)
        lam, vec, vinv, y_part, const, g_part, g_const, left = arrays(mode)
    raise SolverError(
        f"more than {max_events} contact events in one step at t = {t_start:.6g} s; reduce the step"
    )


def _find_root_of(g, lo, f_lo, hi, f_hi, tol):
    """The crossing of a gap function ``g(tau) -> (s g, s g')`` on [lo, hi]: inside the mode
    (s g >= 0) at lo, outside at hi, ``f_lo``, ``f_hi`` the values there. Newton steps from a
    secant guess, kept inside the bracket (which shrinks with every evaluation); bisection
    when Newton leaves it. Converged, it lands just outside the mode, so the next mode
    starts consistent."""
    x = hi - f_hi * (hi - lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
    for _ in range(100):
        f_x, rate = g(x)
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


def contact_peaks(system, traj, rows, offsets, t_end, engaged=None):
    """Exact peaks of each contact's linear functions over each of its closures, for every
    exact solver (two modes or a mode per contact set: ``system.maxima`` over a mode).

    ``rows[i]`` (R, n) and ``offsets[i]`` (R,) are contact i's functions (its force and
    penetration); the result has one (R,) array per event, the maxima over the closure
    that event opens (NaN for openings). A closure spans the segments between all
    events until its own opening; each segment is one mode, solved exactly.
    ``engaged(mask)``, if given, says which closed contacts act in a contact set (a cone
    stop acts only while its leg is closed): a closure's maxima are over the segments it
    acts in, NaN if none.
    """
    events = traj.events
    n_rows = np.asarray(rows[0]).shape[0]
    peaks = np.full((len(events), n_rows), np.nan)
    if not events:
        return peaks
    # segments: from each distinct event time to the next (or t_end), in the mode after
    times = np.array([e.t for e in events])
    seg_start = np.flatnonzero(np.r_[times[1:] != times[:-1], True])
    seg_t = times[seg_start]
    seg_end = np.r_[seg_t[1:], t_end]
    seg_mode = np.array([events[k].mode for k in seg_start.tolist()])
    seg_state = np.array([events[k].state for k in seg_start.tolist()])
    all_rows = np.vstack([np.asarray(r, float) for r in rows])  # (N R, n)
    seg_max = np.full((len(seg_start), all_rows.shape[0]), -np.inf)
    for mask in np.unique(seg_mode).tolist():
        sel = np.flatnonzero((seg_mode == mask) & (seg_end > seg_t))
        if mask == 0 or not sel.size:
            continue
        on = engaged(mask) if engaged is not None else None
        active = [
            i for i in range(system.n_contacts) if (on[i] if on is not None else mask >> i & 1)
        ]
        if not active:
            continue
        cols = np.concatenate([np.arange(i * n_rows, (i + 1) * n_rows) for i in active])
        seg_max[np.ix_(sel, cols)] = system.maxima(
            seg_state[sel], seg_t[sel], seg_end[sel] - seg_t[sel], mask, all_rows[cols]
        )
    # each closure: from the segment of its event to that of its contact's next event (its
    # opening), or to the end; the maxima over those segments, contact by contact
    seg_of_event = np.searchsorted(seg_t, times)
    contact = np.array([e.contact for e in events])
    opens = np.array([e.direction > 0 for e in events])
    seg_max = np.vstack([seg_max, np.full(seg_max.shape[1], -np.inf)])  # the end's
    for c in np.unique(contact[opens]).tolist():
        mine = np.flatnonzero(contact == c)
        first = mine[opens[mine]]
        later = np.searchsorted(mine, first, side="right")  # the contact's next event
        s0 = seg_of_event[first]
        s1 = np.where(
            later < mine.size, seg_of_event[mine[np.minimum(later, mine.size - 1)]], len(seg_t)
        )
        cols = slice(c * n_rows, (c + 1) * n_rows)
        keep = s1 > s0
        if not keep.any():
            continue
        # the maxima over [s0, s1) of each closure: one reduceat over the bounds in turn
        bounds = np.ravel(np.column_stack([s0[keep], s1[keep]]))
        reduced = np.maximum.reduceat(seg_max[:, cols], bounds, axis=0)[::2]
        peaks[first[keep]] = reduced + np.asarray(offsets[c])
    peaks[np.isneginf(peaks)] = np.nan  # a closure that never acted (``engaged``)
    return peaks

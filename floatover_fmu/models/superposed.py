"""The exact solver of several contacts under a wave of many components, on the physical
state alone.

:class:`~floatover_fmu.models.multicontact.MultiContactSystem` carries the wave's forcing
states (two per component) in its state, so a step of a 200-component sea is a product
over some 440 states. Its contact sets' generators have the blocks ``[[A_S, E], [0, W]]``
(:func:`~floatover_fmu.models.multicontact._structured`), and their solution is, exactly,
each set's homogeneous solution (the modal form of ``A_S``) plus the superposed particular
solution of each component, ``x_p(t) = Re sum_k Y_k exp(i w_k t) + c`` (DESIGN.md section
6, as :class:`~floatover_fmu.models.piecewise.SuperposedSystem` for one contact). A step
then costs ``O(n^2)`` on the physical states, and the particular solutions on the grid are
matrix products over a block of steps: the same solution, the same events (the quarter
probes, the crossings refined on the exact gap, gaps switching together within the
time tolerance), and the same record, in different arithmetic.
"""

from __future__ import annotations

import copy
import hashlib

import numpy as np
from scipy.linalg import expm, matrix_balance

from floatover_fmu.models import kernels, piecewise
from floatover_fmu.models.multicontact import MultiContactSystem
from floatover_fmu.models.piecewise import (
    _QUARTERS,
    Event,
    SolverError,
    Trajectory,
    _find_root_of,
    compiled_event_step,
    first_negative_quarter,
    piece_maxima,
)


class _NotSuperposable(Exception):
    """A contact set without the blocks, a regular A or a modal form: the augmented
    solver takes the run."""


class _SuperposedContactMode:
    """One contact set ``x' = A x + E w(t)`` (``w`` the forcing states): the transition
    and the signed probe rows over the physical states, the modal form of A, and the
    particular solution ``x_p(t) = Re sum_k Y_k exp(i w_k t) + const`` with its gaps'
    ``G`` and ``g_const`` (every gap signed to be >= 0 inside the set)."""

    def __init__(self, m, gap_rows, h, mask, p, excitation, waves):
        forcing = m.shape[0] - p
        k = excitation.n_components
        if forcing != 2 * k + 1 or np.any(m[p:, :p]) or np.any(gap_rows[:, p:-1]):
            raise _NotSuperposable
        if not np.array_equal(m[p:, p:], waves):
            raise _NotSuperposable
        a, e = m[:p, :p], m[:p, p:]
        if np.linalg.cond(a) > 1e12:
            raise _NotSuperposable
        rows, offset = gap_rows[:, :p], gap_rows[:, -1]
        balanced, (scale, _) = matrix_balance(a, permute=False, separate=True)
        quarter = scale[:, None] * expm(balanced * (h / 4)) / scale[None, :]
        powers = [quarter]
        for _ in range(3):
            powers.append(powers[-1] @ quarter)
        lam, vec_b = np.linalg.eig(balanced)
        try:
            inv_b = np.linalg.inv(vec_b)
        except np.linalg.LinAlgError:
            raise _NotSuperposable from None
        if np.linalg.norm(vec_b, 1) * np.linalg.norm(inv_b, 1) >= 1e6:
            raise _NotSuperposable
        self.lam, self.vec, self.vinv = lam, scale[:, None] * vec_b, inv_b / scale[None, :]
        # each component's particular solution: (i w I - A) u = E_c - i E_s for the states
        # c + i s = exp(i (w t + phase)), its phase folded into Y so that the rotors are
        # exp(i w t), solved directly as _structured does (on the modal form, one division
        # per mode and component, even refined once on its residual, the round-off of
        # the eigenvectors' conditioning reached the run: a six-DOF run with cones and
        # fenders parted from the augmented solver's 3,000 times sooner)
        omega = excitation.omega
        forcing_c = (e[:, 0 : 2 * k : 2] - 1j * e[:, 1 : 2 * k : 2]).T  # (K, p)
        shifted = np.broadcast_to(-a.astype(complex), (k, p, p)).copy()
        diagonal = np.arange(p)
        shifted[:, diagonal, diagonal] += 1j * omega[:, None]
        u = np.linalg.solve(shifted, forcing_c[:, :, None])[:, :, 0]
        self.Y = u * np.exp(1j * excitation.phase)[:, None]  # (K, p)
        self.const = -np.linalg.solve(a, e[:, -1])
        self.n = p
        # unsigned: the gaps' rows after h/4 .. h, their particular parts and modal rows
        self._gaps = (np.vstack([rows @ q for q in powers]), self.Y @ rows.T)
        self._gaps += (rows @ self.const + offset, rows @ self.vec)
        self._phi = powers[3]
        self._sign(mask)

    def _sign(self, mask):
        """The gaps signed to be >= 0 inside the contact set ``mask``: the step's rows (the
        next state, then the N gaps at h/4, h/2, 3h/4 and h), ``G``, ``g_const``, ``left``."""
        probes, g, g_const, left = self._gaps
        n_gaps = len(g_const)
        self.signs = np.array([-1.0 if mask >> i & 1 else 1.0 for i in range(n_gaps)])
        self.step = np.vstack([self._phi, np.tile(self.signs, 4)[:, None] * probes])
        self.G = g * self.signs  # (K, N)
        self.g_const = g_const * self.signs
        self.left = left * self.signs[:, None]  # (N, modes)

    def with_signs(self, mask) -> _SuperposedContactMode:
        """This contact set for another with the same generator (a cone closed but not
        engaged adds no force): everything shared but the gaps' signs."""
        new = copy.copy(self)
        new._sign(mask)
        return new

    def particular(self, rotor):
        """x_p at the times whose rotors ``exp(i w_k t)`` are the rows of ``rotor``."""
        return (rotor @ self.Y).real + self.const


class SuperposedContactSystem(MultiContactSystem):
    """:class:`~floatover_fmu.models.multicontact.MultiContactSystem` for a wave of many
    components, solved on the physical states (the module's docstring): the same
    parameters, the same :meth:`simulate` and :meth:`maxima`. A contact set without the
    blocks (a ramp, a singular A, no modal form) hands the whole run to the augmented
    solver."""

    #: steps whose particular solutions are tabulated together: the whole block for the
    #: contact set it starts in, ``window`` steps for a set entered in it (a closure lasts
    #: a few steps)
    block, window = 128, 8
    #: the grid and event loops compiled (:mod:`~floatover_fmu.models.kernels`) when numba
    #: is installed; False keeps them in numpy
    compiled = True

    def __init__(self, generator, gap_rows, excitation, names, contact_names):
        super().__init__(generator, gap_rows, excitation, names, contact_names)
        self._sup, self._sup_h, self._by_generator = {}, None, {}
        self._augmented_run = False  # the last run fell back on the augmented solver
        self._waves = excitation.generator()  # the forcing states' own block
        self.omega = excitation.omega

    # -- modes -----------------------------------------------------------------------------
    def _mode(self, mask):
        found = self._sup.get(mask)
        if found is None:
            m = self.generator(mask)
            # the physical states' rows differ between contact sets (the waves' are
            # checked once per set); a twin is compared whole
            digest = hashlib.sha1(np.ascontiguousarray(m[: self.n]).view(np.uint8)).digest()
            twin = self._by_generator.get(digest)
            if twin is not None and np.array_equal(twin[0], m):
                found = twin[1].with_signs(mask)
            else:
                found = _SuperposedContactMode(
                    m, self.gap_rows, self._sup_h, mask, self.n, self.excitation, self._waves
                )
                self._by_generator[digest] = (m, found)
            self._sup[mask] = found
        return found

    def _arrays(self, mask):
        """Contact set ``mask``'s arrays for :func:`~floatover_fmu.models.kernels.segment`."""
        m = self._mode(mask)
        return m.lam, m.vec, m.vinv, m.Y, m.const, m.G, m.g_const, m.left

    def _prepare_superposed(self, h):
        if self._sup_h == h:
            return
        self._sup, self._sup_h, self._by_generator = {}, h, {}
        b, w = self.block, self.omega
        # rotations over a block: its grid points, and the quarter probes of each step
        rot = np.exp(1j * np.multiply.outer(np.arange(b + 1) * h, w))  # (B+1, K)
        quarters = (np.arange(b)[:, None] + _QUARTERS[None, :]).ravel() * h
        rot_q = np.exp(1j * np.multiply.outer(quarters, w))  # (4B, K)
        self._rot = rot
        self._rot_real = np.hstack([rot.real, -rot.imag])
        self._rot_q_real = np.hstack([rot_q.real, -rot_q.imag])
        self._quarter_rot = np.exp(1j * np.multiply.outer(h * _QUARTERS, w))  # (4, K)

    def _table(self, m, phase, lo, hi):
        """The step offsets Z (hi-lo, n+4N) of the block's steps lo to hi: a step from the
        block's grid point i is ``step @ x + Z[i - lo]`` (next state, then the signed gaps
        at its quarters)."""
        n, n_gaps = self.n, len(m.g_const)
        w = phase[:, None] * m.Y  # (K, n)
        xp = self._rot_real[lo : hi + 1] @ np.vstack([w.real, w.imag]) + m.const
        g = phase[:, None] * m.G  # (K, N)
        gp = self._rot_q_real[4 * lo : 4 * hi] @ np.vstack([g.real, g.imag]) + m.g_const
        z = np.empty((hi - lo, n + 4 * n_gaps))
        z[:, :n] = xp[1:]
        z[:, n:] = gp.reshape(-1, 4 * n_gaps)
        z -= xp[:-1] @ m.step.T
        return z

    # -- the run ---------------------------------------------------------------------------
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
        """As :meth:`PiecewiseLinearSystem.simulate`. A run handed to the augmented solver
        starts again from ``t0``; ``progress`` hears only times past the furthest it heard,
        so a bar holds until the new run passes it."""
        reached = [-np.inf]

        def report(t):
            if t > reached[0]:
                reached[0] = t
                progress(t)

        run = dict(
            t0=t0,
            record_from=record_from,
            time_tol=time_tol,
            max_events_per_step=max_events_per_step,
            progress=None if progress is None else report,
            record_every=record_every,
        )
        self._augmented_run = False
        try:
            self._prepare_superposed(h)
            loops = kernels.compiled() if self.compiled else None
            if loops is not None:
                return self._simulate_compiled(loops, x0, t_end, h, **run)
            return self._simulate(x0, t_end, h, **run)
        except _NotSuperposable:
            self._augmented_run = True
            return super().simulate(x0, t_end, h, **run)

    def _simulate(
        self,
        x0,
        t_end,
        h,
        *,
        t0,
        record_from,
        time_tol,
        max_events_per_step,
        progress,
        record_every,
    ):
        n_steps, first, d, n_rec, xs, modes = piecewise.record_grid(
            t0, t_end, h, record_from, record_every, self.n, self.mode_dtype
        )
        events = []
        x = np.asarray(x0, float).copy()
        mode = self.mode_of(self.augmented(x, t0))
        if first == 0 and n_rec:
            xs[0], modes[0] = x, mode
        n, b, w = self.n, self.block, self.omega
        report = max(1, piecewise.PROGRESS_STEPS // b)
        for blk, lo in enumerate(range(0, n_steps, b)):
            hi = min(lo + b, n_steps)
            t_blk = t0 + lo * h
            phase = np.exp(1j * w * t_blk)
            # by contact set: (its mode, Z, the steps Z holds)
            tables = {mode: (m := self._mode(mode), self._table(m, phase, 0, hi - lo), 0, hi - lo)}
            for i in range(hi - lo):
                step = lo + i
                m, z, at, to = tables.get(mode) or (None, None, 0, 0)
                if not at <= i < to:  # a set entered here: a window, then the rest
                    span = self.window if mode not in tables else hi - lo
                    m, to = self._mode(mode), min(i + span, hi - lo)
                    z, at = self._table(m, phase, i, to), i
                    tables[mode] = (m, z, at, to)
                y = m.step @ x + z[i - at]
                if min(y[n:].tolist()) >= 0.0:
                    x = y[:n]
                else:
                    x, mode = self._events(
                        x,
                        mode,
                        t0 + step * h,
                        h,
                        time_tol,
                        events if step >= first else None,
                        max_events_per_step,
                        y[n:].tolist(),
                        phase * self._rot[i],
                        phase * self._rot[i + 1],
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

    def _simulate_compiled(
        self,
        loops,
        x0,
        t_end,
        h,
        *,
        t0,
        record_from,
        time_tol,
        max_events_per_step,
        progress,
        record_every,
    ):
        """:meth:`_simulate` with its loops compiled (:mod:`~floatover_fmu.models.kernels`)."""
        n_steps, first, d, n_rec, xs, modes = piecewise.record_grid(
            t0, t_end, h, record_from, record_every, self.n, self.mode_dtype
        )
        events = []
        x = np.array(x0, float)
        mode = self.mode_of(self.augmented(x, t0))
        if first == 0 and n_rec:
            xs[0], modes[0] = x, mode
        n, b, w = self.n, self.block, self.omega
        y = np.empty(n + 4 * self.n_contacts)
        report = max(1, piecewise.PROGRESS_STEPS // b)
        for blk, lo in enumerate(range(0, n_steps, b)):
            size = min(lo + b, n_steps) - lo
            phase = np.exp(1j * w * (t0 + lo * h))
            m = self._mode(mode)
            tables = {mode: (m, self._table(m, phase, 0, size), 0, size)}
            i = 0
            while i < size:
                entry = tables.get(mode)
                if entry is None or not entry[2] <= i < entry[3]:
                    span = self.window if entry is None else size
                    m, to = self._mode(mode), min(i + span, size)
                    entry = tables[mode] = (m, self._table(m, phase, i, to), i, to)
                m, z, at, to = entry
                stop = loops.advance(
                    m.step, z, at, x, i, to, y, xs, modes, mode, lo, first, d, n_rec
                )
                if stop == to:
                    i = to
                    continue
                step = lo + stop
                x, mode = compiled_event_step(
                    loops.segment,
                    self._arrays,
                    self.omega,
                    x,
                    mode,
                    t0 + step * h,
                    h,
                    time_tol,
                    events if step >= first else None,
                    max_events_per_step,
                    y[n:].copy(),
                    phase * self._rot[stop],
                    phase * self._rot[stop + 1],
                )
                q = step + 1 - first
                if q >= 0 and q % d == 0 and q // d < n_rec:
                    xs[q // d], modes[q // d] = x, mode
                i = stop + 1
            if progress is not None and not (blk + 1) % report:
                progress(t0 + (lo + size) * h)
        if progress is not None:
            progress(t0 + n_steps * h)
        t = t0 + h * np.arange(first, n_steps + 1, d)
        return Trajectory(t=t, x=xs, mode=modes, events=events)

    def _events(self, x, mode, t_start, h, time_tol, events, max_events, probes, rotor, rotor_end):
        """One step from ``x`` at ``t_start`` through its events (as
        :meth:`MultiContactSystem._step_with_events`). ``probes``: the signed gaps at the
        step's quarters (quarter by quarter); ``rotor``, ``rotor_end``: ``exp(i w t)`` at
        the step's start and end."""
        elapsed, count = 0.0, 0
        exp, outer, iw = np.exp, np.multiply.outer, 1j * self.omega
        m = self._mode(mode)
        u = m.vinv @ (x - m.particular(rotor))
        n_gaps = self.n_contacts
        values = [probes[i::n_gaps] for i in range(n_gaps)]
        while count < max_events:
            remaining = h - elapsed
            if remaining <= time_tol:
                break
            coef = m.left * u  # (N, modes)
            gk = m.G * rotor[:, None]  # (K, N)
            if values is None:  # the quarters of what is left of the step
                taus = remaining * _QUARTERS
                homogeneous = (exp(outer(taus, m.lam)) @ coef.T).real  # (4, N)
                particular = (exp(outer(taus, iw)) @ gk).real
                values = (homogeneous + particular + m.g_const).T.tolist()
            q = first_negative_quarter(values)
            if q == 4:
                break
            hi = float(remaining * _QUARTERS[q])
            lo = float(remaining * _QUARTERS[q - 1]) if q > 0 else 0.0
            roots = {}
            for i, row in enumerate(values):
                if row[q] >= 0.0:
                    continue
                ci, pi, c0 = coef[i], gk[:, i], float(m.g_const[i])

                def g(tau, ci=ci, pi=pi, c0=c0, lam=m.lam):
                    e = ci * exp(lam * tau)
                    r = pi * exp(iw * tau)
                    value = e.sum().real + r.sum().real + c0
                    return float(value), float((e @ lam).real + (r @ iw).real)

                f_lo = row[q - 1] if q > 0 else abs(g(0.0)[0])
                roots[i] = _find_root_of(g, lo, f_lo, hi, row[q], time_tol)
            first = min(roots.values())
            switched = sorted(i for i, tau in roots.items() if tau <= first + time_tol)
            tau = max(roots[i] for i in switched)
            rotor = rotor * exp(iw * tau)
            x = (m.vec @ (exp(m.lam * tau) * u)).real + m.particular(rotor)
            elapsed += tau
            for i in switched:
                mode ^= 1 << i
            if events is not None:
                t_event = t_start + elapsed
                for i in switched:
                    events.append(
                        Event(
                            t=t_event,
                            direction=+1 if mode >> i & 1 else -1,
                            state=x.copy(),
                            contact=i,
                            mode=mode,
                        )
                    )
            count += len(switched)
            m = self._mode(mode)
            u = m.vinv @ (x - m.particular(rotor))
            values = None
        else:
            raise SolverError(
                f"more than {max_events} contact events in one step at "
                f"t = {t_start:.6g} s; reduce the step"
            )
        return (m.vec @ (exp(m.lam * remaining) * u)).real + m.particular(rotor_end), mode

    # -- exact maxima over contacts ------------------------------------------------------------
    def maxima(self, x_starts, t_starts, durations, mode, rows):
        """As :meth:`PiecewiseLinearSystem.maxima`, rows over the physical state (or over
        the augmented one, a constant in the last column and nothing on the waves'
        states)."""
        if self._augmented_run:
            return super().maxima(x_starts, t_starts, durations, mode, rows)
        rows = np.atleast_2d(np.asarray(rows, float))
        offset = 0.0
        if rows.shape[1] != self.n:
            if rows.shape[1] != self.n + self.excitation.n_states or np.any(rows[:, self.n : -1]):
                raise SolverError("maxima() of a superposed system takes rows of the states")
            rows, offset = rows[:, : self.n], rows[:, -1]
        if self._sup_h is None:
            raise SolverError("maxima() needs a simulate() call first")
        try:
            m = self._mode(mode)
        except _NotSuperposable:
            raise SolverError("maxima() needs a mode with a modal form") from None
        return piece_maxima(m, self.omega, x_starts, t_starts, durations, rows) + offset

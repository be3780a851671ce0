"""Exact solver for linear systems with several contacts, each on its own switching surface.

A system with N unilateral contacts (the LMUs on the jacket legs) has a contact mode for
every set of active contacts: the mode is a bit mask, bit i set while contact i is
closed. Each mode is linear and time-invariant, ``X' = M_S X`` in the state augmented
by the wave's forcing states (:func:`~floatover_fmu.models.piecewise.augment`), so its
transition over a step is ``expm(M_S h)``, exact. Contact i starts and ends where its
gap ``g_i(X) = L_i . X`` changes sign (closed while ``g_i < 0``).

A step is accepted when every gap keeps its sign at the quarter probes ``h/4 .. h``
(one product of the mode's stacked transition and probe rows). Otherwise the first
quarter where a gap leaves is bracketed, the crossing of every gap leaving there is
refined on the modal form (as in :class:`~floatover_fmu.models.piecewise.PiecewiseLinearSystem`),
and the earliest is taken. Gaps whose crossings lie within the time tolerance of it
switch together (two legs touching at once: a layout symmetric about the centreline in
head seas does so exactly), at the latest of those crossings, so that every switched gap
starts its new mode on the new side. Modes are built when first entered: at most
2**N, usually far fewer.
"""

from __future__ import annotations

import copy
import hashlib

import numpy as np
from scipy.linalg import expm, matrix_balance

from floatover_fmu.errors import ParameterError
from floatover_fmu.models.piecewise import (
    _QUARTERS,
    Event,
    PiecewiseLinearSystem,
    SolverError,
    _find_root_of,
    conjugate_half,
)


class _ContactMode:
    """One contact set: transition, probe rows of every gap (signed to be >= 0 inside the
    mode) and the modal form (the attributes :meth:`PiecewiseLinearSystem.maxima` reads).

    With a ramp state (``ramp``: its index, ``tau' = 1``, just before the constant), the
    generator has a Jordan block on (tau, 1), which the modal form cannot hold. The state
    is then split as ``X[keep] = Z_h + a + b tau``: ``a + b tau`` is the ramp's particular
    solution in closed form (``A b = -e``, ``A a = b``, A the mode's generator over the
    physical and wave states, e the ramp's column) and ``Z_h`` follows the modal form of
    the generator without the ramp. Every gap is then ``sum c_j exp(lambda_j s) + alpha +
    beta s`` over a time s from the step's start. A mode whose A is singular (a body
    with no restoring: the deck in free flight, neither on its DSUs nor on the LMUs) has
    no modal form; its events are found on ``expm`` (:meth:`MultiContactSystem._step_with_events`)."""

    def __init__(self, m, gap_rows, h, mask, ramp=None):
        self.m = m
        self.n = m.shape[0]
        n_gaps = gap_rows.shape[0]
        self.signs = np.array([-1.0 if mask >> i & 1 else 1.0 for i in range(n_gaps)])
        self.gap_rows = gap_rows
        self.ramp, self.keep = ramp, None
        # the generator balanced by a diagonal similarity (states of very different units:
        # metres, radians, radiation states): its exponential needs far fewer squarings
        # (1-norm 0.4 instead of 2e4 over a quarter step of the barge in heave, roll and
        # pitch), and its eigenvectors' conditioning is the one that bounds the modal
        # form's round-off
        balanced, (scale, _) = matrix_balance(m, permute=False, separate=True)
        # the transitions over h/4, h/2, 3h/4 and h: one exponential and its powers
        quarter = scale[:, None] * expm(balanced * (h / 4)) / scale[None, :]
        half_step = quarter @ quarter
        powers = [quarter, half_step, half_step @ quarter, half_step @ half_step]
        self.phi_h = powers[3]
        signed = self.signs[:, None] * gap_rows
        probes = [signed @ p for p in powers]  # 4 x (N, n)
        # rows: the next state, then the N gaps at h/4, then at h/2, ...
        self.step = np.vstack([self.phi_h, *probes])
        self.h = h
        rows = gap_rows
        self._powers = powers  # for :meth:`with_signs`
        if ramp is not None:
            if not self._particular(m, ramp):
                self.modal = False
                return
            keep = self.keep
            balanced, (scale, _) = matrix_balance(
                m[np.ix_(keep, keep)], permute=False, separate=True
            )
            rows = gap_rows[:, keep]
            # each gap's polynomial part at tau = 0 and its slope: alpha + beta tau
            self.gap_a = rows @ self.poly_a
            self.gap_b = rows @ self.poly_b + gap_rows[:, ramp]
        lam, vec_b = np.linalg.eig(balanced)
        try:
            inv_b = np.linalg.inv(vec_b)
            cond = np.linalg.norm(vec_b, 1) * np.linalg.norm(inv_b, 1)  # the 1-norm's
        except np.linalg.LinAlgError:
            inv_b, cond = None, np.inf
        self.modal = cond < 1e6
        if self.modal:
            vec = scale[:, None] * vec_b
            vinv = inv_b / scale[None, :]
            self.lam, self.vec, self.vinv = lam, vec, vinv
            self.left = rows @ vec  # (N, n_modes)
            self.quarter_exp = np.exp(np.multiply.outer(h * _QUARTERS, lam))
            self.half, self.weight = conjugate_half(lam)
            # the event step's arithmetic on one mode of each conjugate pair (a real
            # state's sum over a pair is twice the real part of one), gaps signed to be
            # >= 0 inside the mode
            half = self.half
            self.lam_h = lam[half]
            self.vinv_h = self.vinv[half]
            self.vec_h = self.vec[:, half] * self.weight
            self.left_h = (self.signs[:, None] * self.left)[:, half] * self.weight
            self.quarter_h = self.quarter_exp[:, half]
            if self.keep is not None:
                self.signed_a, self.signed_b = self.signs * self.gap_a, self.signs * self.gap_b

    def with_signs(self, mask) -> _ContactMode:
        """This mode for another contact set with the same generator (a cone closed but not
        engaged adds no force): the exponential and the modal form shared, the gaps signed
        anew (a sign flip is exact, so each is the mode :meth:`__init__` would build)."""
        new = copy.copy(self)
        new.signs = np.array([-1.0 if mask >> i & 1 else 1.0 for i in range(len(self.signs))])
        signed = new.signs[:, None] * self.gap_rows
        new.step = np.vstack([self.phi_h, *(signed @ p for p in self._powers)])
        if self.modal:
            new.left_h = (new.signs[:, None] * self.left)[:, self.half] * self.weight
            if self.keep is not None:
                new.signed_a, new.signed_b = new.signs * self.gap_a, new.signs * self.gap_b
        new.core = getattr(self, "core", self)
        return new

    def _particular(self, m, ramp) -> bool:
        """The ramp's particular solution ``a + b tau`` (False when the mode's generator
        over the physical and wave states is singular)."""
        keep = np.r_[0:ramp, ramp + 1 : m.shape[0]]
        a_z = m[np.ix_(keep[:-1], keep[:-1])]  # without the ramp and the constant
        e = m[keep[:-1], ramp]
        if np.linalg.cond(a_z) > 1e12:
            return False
        b = np.linalg.solve(a_z, -e)
        a = np.linalg.solve(a_z, b)
        self.keep = keep
        self.poly_a, self.poly_b = np.r_[a, 0.0], np.r_[b, 0.0]
        return True

    def reduced(self, x):
        """The modal form's share of the state ``x`` (..., n): ``x`` itself, or with a ramp
        ``Z_h = x[keep] - a - b tau``."""
        if self.keep is None:
            return x
        return x[..., self.keep] - self.poly_a - np.multiply.outer(x[..., self.ramp], self.poly_b)

    def state(self, modal_part, tau0, tau):
        """The whole state from the modal form's part after a time tau from a state whose
        ramp state was tau0."""
        if self.keep is None:
            return modal_part
        out = np.empty(self.n)
        out[self.keep] = modal_part + self.poly_a + self.poly_b * (tau0 + tau)
        out[self.ramp] = tau0 + tau
        return out

    def propagate(self, x0, tau):
        if self.modal:
            part = (self.vec @ (np.exp(self.lam * tau) * (self.vinv @ self.reduced(x0)))).real
            return self.state(part, x0[self.ramp] if self.keep is not None else 0.0, tau)
        return expm(self.m * tau) @ x0

    def gaps_expm(self, x0, tau):
        """Every gap, signed to be >= 0 inside the mode, and its rate at a time tau from
        ``x0``, on the exponential (a mode without a modal form)."""
        x = expm(self.m * tau) @ x0
        signed = self.signs[:, None] * self.gap_rows
        return signed @ x, signed @ (self.m @ x), x


#: bytes a contact mode holds per squared entry of the augmented state (its transition,
#: probe rows and complex modal form, with expm's work; measured: 7.3 GB for 5,000 wave
#: components, a state of 10,018, one-body heave-roll-pitch), and the modes a run builds
#: at least (free and one contact)
_BYTES_PER_ENTRY = 73
_MIN_MODES = 2


def _check_size(size, excitation) -> None:
    """ParameterError naming n_components, before anything is built, when the modes of the
    augmented state (2 states per wave component) cannot fit in the available memory."""
    from floatover_fmu.recording import _size, available_memory

    need = _BYTES_PER_ENTRY * _MIN_MODES * size**2 / 2
    have = available_memory()
    if have is not None and need > 0.8 * have:
        k = excitation.n_states // 2
        raise ParameterError.of(
            "n_components",
            f"{k}: with several LMUs the exact solver carries 2 states per wave component "
            f"({size:,} in all) and would need about {_size(need)}, more than the "
            f"{_size(have)} available; use fewer components",
        )


class _Modes(dict):
    """The modes by contact mask, each built on first use."""

    def __init__(self, system, h):
        super().__init__()
        self.system, self.h = system, h
        self._by_generator = {}  # a digest of each generator built: its mode

    def __missing__(self, mask):
        system = self.system
        m = system.generator(mask)
        digest = hashlib.sha1(np.ascontiguousarray(m).view(np.uint8)).digest()
        twin = self._by_generator.get(digest)
        if twin is not None and np.array_equal(twin.m, m):
            mode = twin.with_signs(mask)
        else:
            mode = _ContactMode(m, system.gap_rows, self.h, mask, system.ramp)
            self._by_generator[digest] = mode
        self[mask] = mode
        return mode


class MultiContactSystem(PiecewiseLinearSystem):
    """A linear system with N contacts under wave forcing, solved exactly.

    Parameters
    ----------
    generator : callable
        ``generator(mask)`` -> the augmented (n+k, n+k) generator of the contact set
        ``mask`` (bit i: contact i closed).
    gap_rows : (N, n+k) ndarray
        ``g_i(X) = gap_rows[i] . X``; contact i is closed while ``g_i < 0``.
    excitation : WaveExcitation
    names : list of str
        The n physical states.
    contact_names : list of str
        The N contacts.
    """

    mode_dtype = np.int32

    def __init__(self, generator, gap_rows, excitation, names, contact_names):
        self.generator = generator
        self.gap_rows = np.atleast_2d(np.asarray(gap_rows, float))
        self.excitation = excitation
        self.n = self.gap_rows.shape[1] - excitation.n_states
        self.names = list(names)
        self.contact_names = list(contact_names)
        if len(self.contact_names) != self.gap_rows.shape[0]:
            raise ValueError("one contact name per gap row")
        if self.gap_rows.shape[0] > 62:
            raise SolverError(f"{self.gap_rows.shape[0]} contacts: at most 62 are supported")
        if self.gap_rows.shape[0] > 30:  # the recorded contact sets need 64 bits
            self.mode_dtype = np.int64
        _check_size(self.gap_rows.shape[1], excitation)
        #: the ramp state's index in the augmented state (an excitation with a ramp), or None
        ramp = getattr(excitation, "ramp_index", None)
        self.ramp = None if ramp is None else self.n + ramp
        self._modes, self._h = _Modes(self, None), None
        free = generator(0)
        self.generators = (free,)  # the free mode, for physical(0) and transfer functions

    @property
    def n_contacts(self) -> int:
        return self.gap_rows.shape[0]

    def physical(self, mode) -> np.ndarray:
        return self.generator(int(mode))[: self.n, : self.n]

    def all_closed(self) -> int:
        """The mask of every contact closed (for the fastest dynamics)."""
        return (1 << self.n_contacts) - 1

    def mode_of(self, state):
        g = self.gap_rows @ state
        rate = self.gap_rows @ (self.generator(0) @ state)
        mask = 0
        for i, (gi, ri) in enumerate(zip(g, rate, strict=True)):
            if gi < 0 or (gi == 0 and ri < 0):
                mask |= 1 << i
        return mask

    def _prepare(self, h):
        if self._h != h:
            self._modes = _Modes(self, h)
            self._h = h

    def _step_with_events(self, state, mode, t_start, h, time_tol, events, max_events, probes=None):
        elapsed = 0.0
        modes, n, exp, outer = self._modes, self.n, np.exp, np.multiply.outer
        count = 0
        while count < max_events:
            remaining = h - elapsed
            m = modes[mode]
            if remaining <= time_tol:
                return m.propagate(state, remaining), mode
            if not m.modal:
                found = self._crossings_expm(m, state, remaining, time_tol)
                if found is None:
                    return m.propagate(state, remaining), mode
                roots, end = found
            else:
                ramped = m.keep is not None
                tau0 = float(state[m.ramp]) if ramped else 0.0
                w = m.vinv_h @ (m.reduced(state) if ramped else state)
                coef = m.left_h * w  # (N, modes of one per pair): signed gaps
                lam = m.lam_h
                if elapsed == 0.0 and remaining == m.h:
                    quarters = m.quarter_h
                    if probes is not None:  # the step's own probes: the gaps at its quarters
                        n_gaps = len(coef)
                        values = [probes[i::n_gaps] for i in range(n_gaps)]
                    else:
                        values = self._quarter_values(m, coef, quarters, tau0, remaining)
                else:
                    quarters = exp(outer(remaining * _QUARTERS, lam))
                    values = self._quarter_values(m, coef, quarters, tau0, remaining)
                q = 4
                for row in values:
                    for j in range(min(q, 4)):
                        if row[j] < 0.0:
                            q = j
                            break
                if q == 4:
                    return m.state((m.vec_h @ (quarters[3] * w)).real, tau0, remaining), mode
                hi = float(remaining * _QUARTERS[q])
                lo = float(remaining * _QUARTERS[q - 1]) if q > 0 else 0.0
                roots = {}
                for i, row in enumerate(values):
                    if row[q] >= 0.0:
                        continue
                    ci = coef[i]
                    alpha, beta = (
                        (m.signed_a[i] + m.signed_b[i] * tau0, m.signed_b[i]) if ramped else (0, 0)
                    )

                    def g(x, ci=ci, lam=lam, alpha=alpha, beta=beta):
                        e = ci * exp(lam * x)
                        return float(e.sum().real) + alpha + beta * x, float((e @ lam).real) + beta

                    f_lo = row[q - 1] if q > 0 else abs(float(ci.sum().real) + alpha)
                    roots[i] = _find_root_of(g, lo, f_lo, hi, row[q], time_tol)

                def end(tau, m=m, w=w, tau0=tau0, lam=lam):
                    return m.state((m.vec_h @ (exp(lam * tau) * w)).real, tau0, tau)

            first = min(roots.values())
            switched = sorted(i for i, tau in roots.items() if tau <= first + time_tol)
            tau = max(roots[i] for i in switched)
            state = end(tau)
            elapsed += tau
            for i in switched:
                mode ^= 1 << i
            if events is not None:
                t_event = t_start + elapsed
                for i in switched:
                    closed = mode >> i & 1
                    events.append(
                        Event(
                            t=t_event,
                            direction=+1 if closed else -1,
                            state=state[:n].copy(),
                            contact=i,
                            mode=mode,
                        )
                    )
            count += len(switched)
        raise SolverError(
            f"more than {max_events} contact events in one step at "
            f"t = {t_start:.6g} s; reduce the step"
        )

    @staticmethod
    def _quarter_values(m, coef, quarters, tau0, remaining):
        """The signed gaps at the quarters of ``remaining`` (N rows of 4, lists: small
        loops), with the ramp's polynomial part when there is one."""
        values = (coef @ quarters.T).real
        if m.keep is not None:
            values = values + (m.signed_a + m.signed_b * tau0)[:, None]
            values += np.multiply.outer(m.signed_b, remaining * _QUARTERS)
        return values.tolist()

    @staticmethod
    def _crossings_expm(m, state, remaining, time_tol):
        """A mode without a modal form: the gaps at the quarters of ``remaining`` on the
        exponential, and the crossings of those leaving first by Newton steps on
        ``expm`` (each evaluation an exponential: slow, and only for such modes). None when
        every gap stays inside; else ``(roots, end)``, ``end(tau)`` the state there."""
        quarter = expm(m.m * (remaining / 4))
        xs, x = [], state
        for _ in range(4):
            x = quarter @ x
            xs.append(x)
        signed = m.signs[:, None] * m.gap_rows
        values = signed @ np.array(xs).T  # (N, 4)
        outside = values < 0.0
        if not outside.any():
            return None
        q = int(np.flatnonzero(outside.any(axis=0))[0])
        hi = float(remaining * _QUARTERS[q])
        lo = float(remaining * _QUARTERS[q - 1]) if q > 0 else 0.0
        roots = {}
        for i in np.flatnonzero(outside[:, q]).tolist():

            def g(x, i=i):
                gaps, rates, _ = m.gaps_expm(state, x)
                return float(gaps[i]), float(rates[i])

            f_lo = float(values[i, q - 1]) if q > 0 else abs(float(signed[i] @ state))
            roots[i] = _find_root_of(g, lo, f_lo, hi, float(values[i, q]), time_tol)

        def end(tau):
            return expm(m.m * tau) @ state

        return roots, end

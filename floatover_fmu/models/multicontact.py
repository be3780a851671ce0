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
    first_negative_quarter,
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

    def __init__(self, m, gap_rows, h, mask, ramp=None, forcing=0):
        self.m = m
        self.n = m.shape[0]
        n_gaps = gap_rows.shape[0]
        self.signs = np.array([-1.0 if mask >> i & 1 else 1.0 for i in range(n_gaps)])
        self.gap_rows = gap_rows
        self.ramp, self.keep = ramp, None
        if ramp is None and forcing > 2 * _STRUCTURED_MIN:
            parts = _structured(m, forcing, h)
            if parts is not None:
                self._from_parts(h, *parts)
                return
        # the generator balanced by a diagonal similarity (states of very different units:
        # metres, radians, radiation states): its exponential needs far fewer squarings
        # (1-norm 0.4 instead of 2e4 over a quarter step of the barge in heave, roll and
        # pitch), and its eigenvectors' conditioning is the one that bounds the modal
        # form's round-off
        balanced, (scale, _) = matrix_balance(m, permute=False, separate=True)
        # the transitions over h/4, h/2, 3h/4 and h: one exponential and its powers
        quarter = scale[:, None] * expm(balanced * (h / 4)) / scale[None, :]
        half_step = quarter @ quarter
        self._transitions(h, [quarter, half_step, half_step @ quarter, half_step @ half_step])
        rows = gap_rows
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
            self._modal_form(h, lam, scale[:, None] * vec_b, inv_b / scale[None, :], rows)
            if self.keep is not None:
                self.signed_a, self.signed_b = self.signs * self.gap_a, self.signs * self.gap_b

    def _transitions(self, h, powers):
        """The transitions over h/4, h/2, 3h/4 and h: the step's rows, the next state then
        the N gaps at h/4, then at h/2, ... (signed to be >= 0 inside the mode); the powers
        kept for :meth:`with_signs`."""
        self.phi_h = powers[3]
        signed = self.signs[:, None] * self.gap_rows
        self.step = np.vstack([self.phi_h, *(signed @ p for p in powers)])
        self.h = h
        self._powers = powers

    def _modal_form(self, h, lam, vec, vinv, rows):
        """The modal form ``vec diag(exp(lam t)) vinv`` and the gaps' rows on it, and the
        event step's arithmetic on one mode of each conjugate pair (a real state's sum over
        a pair is twice the real part of one), gaps signed to be >= 0 inside the mode."""
        self.lam, self.vec, self.vinv = lam, vec, vinv
        self.left = rows @ vec  # (N, n_modes)
        self.quarter_exp = np.exp(np.multiply.outer(h * _QUARTERS, lam))
        self.half, self.weight = conjugate_half(lam)
        half = self.half
        self.lam_h = lam[half]
        self.vinv_h = self.vinv[half]
        self.vec_h = self.vec[:, half] * self.weight
        self.left_h = (self.signs[:, None] * self.left)[:, half] * self.weight
        self.quarter_h = self.quarter_exp[:, half]

    def _from_parts(self, h, powers, lam, vec, vinv, cond):
        """The transitions and the modal form from :func:`_structured`'s parts."""
        self._transitions(h, powers)
        self.modal = cond < 1e6
        if self.modal:
            self._modal_form(h, lam, vec, vinv, self.gap_rows)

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


#: the wave components from which a mode is built from its blocks (:func:`_structured`):
#: fewer keep the exponential of the whole augmented generator
_STRUCTURED_MIN = 8


def _structured(m, forcing, h):
    """A mode's transitions over h/4 .. h and modal form from the blocks of its augmented
    generator, ``[[A, E], [0, W]]``: A the physical states', W the last ``forcing`` states'
    (the waves' cosines and sines, ``c' = -w s``, ``s' = w c``, and the constant ``1' =
    0``), E the forcing's columns. W's eigenpairs are known (``+-i w`` on ``(1, -+i)``, 0 on
    the constant), so the generator's are A's and, for each of W's, ``(mu I - A)^-1 E v``
    over ``v``; the transition is ``[[exp(A t), F(t)], [0, exp(W t)]]`` with each column
    pair of F ``Re, -Im`` of ``u exp(i w t) - exp(A t) u``, ``u = (i w I - A)^-1 (E_c - i
    E_s)`` (and ``A^-1 (exp(A t) - I) E_1`` for the constant). One exponential and one
    eigendecomposition of A instead of the whole generator's: the whole one's cost grows
    as the cube of two states per component. ``(powers, lam, vec, vinv, cond)``, or None
    when the generator does not have these blocks, or A is singular (no particular solution
    for the constant)."""
    n = m.shape[0]
    p = n - forcing
    k = (forcing - 1) // 2
    if forcing % 2 != 1 or np.any(m[p:, :p]):
        return None
    w = m[p + 2 * np.arange(k) + 1, p + 2 * np.arange(k)]
    own = np.zeros((forcing, forcing))
    own[2 * np.arange(k), 2 * np.arange(k) + 1] = -w
    own[2 * np.arange(k) + 1, 2 * np.arange(k)] = w
    if not np.array_equal(m[p:, p:], own) or np.any(w <= 0):
        return None
    a, e = m[:p, :p], m[:p, p:]
    if np.linalg.cond(a) > 1e12:
        return None
    i = 2 * np.arange(k)  # each component's cosine state
    balanced, (scale, _) = matrix_balance(a, permute=False, separate=True)
    quarter = scale[:, None] * expm(balanced * (h / 4)) / scale[None, :]
    exp_a = [quarter]
    for _ in range(3):
        exp_a.append(exp_a[-1] @ quarter)
    # the particular solutions: u_k for +i w_k, and the constant's
    shifted = 1j * w[:, None, None] * np.eye(p) - a
    u = np.linalg.solve(shifted, (e[:, 0 : 2 * k : 2] - 1j * e[:, 1 : 2 * k : 2]).T[:, :, None])
    u = u[:, :, 0].T  # (p, k)
    const = np.linalg.solve(a, e[:, -1])
    powers = []
    for q, phi_a in enumerate(exp_a, start=1):
        t = q * h / 4
        rot = np.exp(1j * w * t)
        y = u * rot - phi_a @ u
        top = np.empty((p, forcing))
        top[:, 0 : 2 * k : 2], top[:, 1 : 2 * k : 2] = y.real, -y.imag
        top[:, -1] = phi_a @ const - const
        bottom = np.zeros((forcing, forcing))
        c, s = np.cos(w * t), np.sin(w * t)
        bottom[i, i], bottom[i, i + 1], bottom[i + 1, i], bottom[i + 1, i + 1] = c, -s, s, c
        bottom[-1, -1] = 1.0
        powers.append(np.block([[phi_a, top], [np.zeros((forcing, p)), bottom]]))
    # the modal form: A's eigenpairs (on the balanced block), then W's (+i w, -i w, ... 0)
    lam_a, vec_b = np.linalg.eig(balanced)
    try:
        inv_b = np.linalg.inv(vec_b)
    except np.linalg.LinAlgError:
        return powers, None, None, None, np.inf
    cond_a = np.linalg.norm(vec_b, 1) * np.linalg.norm(inv_b, 1)
    vec_a, vinv_a = scale[:, None] * vec_b, inv_b / scale[None, :]
    mu = np.empty(forcing, complex)
    mu[0 : 2 * k : 2], mu[1 : 2 * k : 2], mu[-1] = 1j * w, -1j * w, 0.0
    # W's eigenvectors, unit: (1, -i)/sqrt(2) for +i w, its conjugate for -i w; and the
    # generator's over the physical states, (mu I - A)^-1 E v
    x = np.empty((p, forcing), complex)
    x[:, 0 : 2 * k : 2] = u / np.sqrt(2.0)
    x[:, 1 : 2 * k : 2] = np.conj(u) / np.sqrt(2.0)
    x[:, -1] = -const
    v_w = np.zeros((forcing, forcing), complex)
    v_w[i, i], v_w[i + 1, i], v_w[i, i + 1], v_w[i + 1, i + 1] = 1, -1j, 1, 1j
    v_w[: 2 * k] /= np.sqrt(2.0)
    v_w[-1, -1] = 1.0
    inv_w = np.zeros((forcing, forcing), complex)  # of each 2 x 2 block: (1, i; 1, -i)/sqrt 2
    inv_w[i, i], inv_w[i, i + 1], inv_w[i + 1, i], inv_w[i + 1, i + 1] = 1, 1j, 1, -1j
    inv_w[: 2 * k] /= np.sqrt(2.0)
    inv_w[-1, -1] = 1.0
    vec = np.block([[vec_a, x], [np.zeros((forcing, p)), v_w]])
    vinv = np.block([[vinv_a, -vinv_a @ x @ inv_w], [np.zeros((forcing, p)), inv_w]])
    lam = np.concatenate((lam_a, mu))
    # the conditioning of the whole eigenbasis, its physical rows balanced as A's
    rows = np.r_[1.0 / scale, np.ones(forcing)]
    basis = rows[:, None] * vec
    norms = np.linalg.norm(basis, axis=0)
    cond = np.linalg.norm(basis / norms, 1) * np.linalg.norm(
        (vinv / rows[None, :]) * norms[:, None], 1
    )
    cond = max(cond, cond_a)
    return powers, lam, vec, vinv, cond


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
            mode = _ContactMode(
                m, system.gap_rows, self.h, mask, system.ramp, system.excitation.n_states
            )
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
                q = first_negative_quarter(values)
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

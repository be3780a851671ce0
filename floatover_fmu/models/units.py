"""Co-simulation units as pure numpy models: exact over a step for the inputs given.

Each unit here is what one FMU wraps (``floatover_fmu/slaves``). Between
communication points a unit is linear and time-invariant; its inputs are taken as
``u(t0 + tau) = u0 + du * tau`` over the step (``du = 0`` holds them), and the
state is advanced by one matrix exponential of the augmented system

    [x; c; s; 1; p; q]' = [[M, E, 0], [0, 0, I], [0, 0, 0]] [x; c; s; 1; p; q],

with ``p = u`` and ``q = du``. So a unit's accuracy over a step does not depend on
the step length, only on how well the inputs are described by a line.

Inputs that come with their time derivative (the barge's heave motion into the deck,
the force of a ``F_hermite`` port into the barge) are taken as the cubic Hermite
through their values and derivatives at both ends of the step instead
(:class:`_ChainStepper`): its error is ``O(h^4)``, not the line's ``O(h^2)``.

A unit's whole mutable state is one numpy vector and one time (``state`` and
``time``), so saving and restoring it is a copy.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from floatover_fmu.models.rigid import closed
from floatover_fmu.models.systems import AUGMENTED_MAX_COMPONENTS

_CACHE_SIZE = 64


def _cached(cache, h, build):
    """``build(h)``, kept in ``cache`` by step length; the oldest entry goes first."""
    found = cache.get(h)
    if found is None:
        found = build(h)
        if len(cache) >= _CACHE_SIZE:
            cache.pop(next(iter(cache)))
        cache[h] = found
    return found


class _LinearStepper:
    """Transition of ``X' = M X + E u(t)`` over a step with ``u = u0 + du * tau``, cached by
    step length: one matrix ``[Phi, G0, G1]`` that maps ``[X, u0, du]`` to ``X(h)``."""

    def __init__(self, m, e):
        self.m, self.e = np.asarray(m, float), np.asarray(e, float).reshape(len(m), -1)
        self.n_aug, self.n_in = self.m.shape[0], self.e.shape[1]
        self._cache = {}

    def matrices(self, h):
        return _cached(self._cache, h, self._transition)

    def _transition(self, h):
        n, k = self.n_aug, self.n_in
        big = np.zeros((n + 2 * k, n + 2 * k))
        big[:n, :n] = self.m
        big[:n, n : n + k] = self.e
        big[n : n + k, n + k :] = np.eye(k)
        return expm(big * h)[:n].copy()

    def step(self, x, h, u0, du):
        return self.matrices(h) @ np.concatenate([x, u0, du])


class _ChainStepper:
    """Transition over a step of ``X' = M X + E [q(t), q'(t)]`` where each of the k
    carrier DOFs q_i is the cubic through (q_i0, v_i0) at the start and (q_i1, v_i1) at the
    end, with v_i = dq_i/dt. ``E`` is (n, 2k): the positions' columns, then the rates'.

    Each cubic is carried by a chain of four states (q_i and its first three derivatives,
    each the derivative of the previous, the last constant), so one matrix exponential of
    the augmented system is exact for it. Cached by step length: one matrix that maps the
    state and the cubics' ends ``[q0, v0, q1, v1]`` (k values each) to ``X(h)``, the
    chains' start values being linear in the ends.
    """

    def __init__(self, m, e, k):
        self.m, self.e, self.k = np.asarray(m, float), np.asarray(e, float), k
        self.n_aug = self.m.shape[0]
        self._cache, self._lines = {}, {}

    def matrices(self, h):
        return _cached(self._cache, h, self._transition)

    def _transition(self, h):
        n, k = self.n_aug, self.k
        big = np.zeros((n + 4 * k, n + 4 * k))
        big[:n, :n] = self.m
        # a chain's start values (q and its first three derivatives) from the cubic's ends
        hermite = np.array(
            [
                [1.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, 0.0, 0.0],
                [-6.0 / h**2, -4.0 / h, 6.0 / h**2, -2.0 / h],
                [12.0 / h**3, 6.0 / h**2, -12.0 / h**3, 6.0 / h**2],
            ]
        )
        ends = np.zeros((4 * k, 4 * k))
        for i in range(k):
            c = n + 4 * i
            big[:n, c] = self.e[:, i]
            big[:n, c + 1] = self.e[:, k + i]
            big[c, c + 1] = big[c + 1, c + 2] = big[c + 2, c + 3] = 1.0
            ends[4 * i : 4 * i + 4, i::k] = hermite
        top = expm(big * h)[:n]
        return np.hstack([top[:, :n], top[:, n:] @ ends])

    def step(self, x, h, ends):
        """``X(h)`` from ``X(0) = x`` and the cubics' ends ``[q0, v0, q1, v1]`` (k each)."""
        return self.matrices(h) @ np.concatenate((x, ends))

    def line_matrices(self, h):
        """The transition that maps ``[X, q0, v0, dq, dv]`` to ``X(h)``, the cubics ending at
        ``q0 + dq h`` with ``v0 + dv h`` (the ends are linear in the starts and rates)."""
        return _cached(self._lines, h, self._line_transition)

    def _line_transition(self, h):
        n, k = self.n_aug, self.k
        top = self.matrices(h)
        eye, zero = np.eye(2 * k), np.zeros((2 * k, 2 * k))
        ends = np.vstack([np.hstack([eye, zero]), np.hstack([eye, h * eye])])
        return np.hstack([top[:, :n], top[:, n:] @ ends])


def force_ends(h, u0, du, hermite=(), n=1):
    """The ends ``[q0, v0, q1, v1]`` (``n`` values each) of the cubic per DOF that sums a
    unit's force inputs over a step of ``h``: line inputs ``u0 + du * tau`` (port after
    port, ``n`` values each) and Hermite inputs ``(value, its rate over the step,
    derivative, its rate)``, each of ``n`` values. A line is the cubic with its own rate
    at both ends. A Hermite input whose two rates over the step are all zero is held, as
    a host that sets values at communication points only means it."""
    u0 = np.asarray(u0, float).reshape(-1, n).sum(axis=0) if len(u0) else np.zeros(n)
    du = np.asarray(du, float).reshape(-1, n).sum(axis=0) if len(du) else np.zeros(n)
    q0, v0, q1, v1 = u0, du, u0 + du * h, du
    for value, d_value, rate, d_rate in hermite:
        value = np.asarray(value, float)
        if not (np.any(d_value) or np.any(d_rate)):  # held
            q0, q1 = q0 + value, q1 + value
            continue
        rate = np.asarray(rate, float)
        q0, q1 = q0 + value, q1 + value + np.asarray(d_value, float) * h
        v0, v1 = v0 + rate, v1 + rate + np.asarray(d_rate, float) * h
    return np.concatenate((q0, v0, q1, v1))


def _heave_ends(h, u0, du, hermite):
    """:func:`force_ends` for one DOF in plain floats (a heave step's inputs are a few)."""
    f0, rate = sum(u0), sum(du)
    ends = [f0, rate, f0 + rate * h, rate]
    for value, d_value, derivative, d_derivative in hermite:
        ends[0] += value
        ends[2] += value + d_value * h
        if d_value != 0.0 or d_derivative != 0.0:  # both rates zero: a held value
            ends[1] += derivative
            ends[3] += derivative + d_derivative * h
    return ends


class _ForcedHull:
    """What a barge unit is: its whole state is ``state`` and ``time``, and a
    step maps the state through the cached transition with the forces' cubic ends; with
    many wave components the state is the deviation from the wave's particular solution
    (``_particular``) over the step."""

    def snapshot(self):
        return self.state.copy(), self.time

    def restore(self, snap):
        self.state, self.time = snap[0].copy(), snap[1]

    def _advance(self, h, ends):
        if self.superposed:
            x = self.state - self._particular(self.time)
            self.state = self.stepper.step(x, h, ends) + self._particular(self.time + h)
        else:
            self.state = self.stepper.step(self.state, h, ends)
        self.time += h


# -- heave, roll and pitch ---------------------------------------------------------------
class RigidBargeUnit(_ForcedHull):
    """The Cummins equation (eq. 15) in heave, or heave, roll and pitch, of a hull carrying
    rigid masses (:func:`floatover_fmu.models.rigid.one_body` without legs) with its
    radiation state-space model, under a wave.

    State ``[q, q', xi, forcing states]`` (``[z, v, xi, ...]`` in heave); inputs: ``ports``
    sets of generalised forces (heave force [N], roll and pitch moments [N m]) in the
    hull's DOFs, summed; in six DOFs the mooring lines ``moorings`` act on it too. Many wave components: the state is the deviation from the wave's
    particular solution (the superposed form of the exact solver), so a step costs
    ``O(n^2 + n K)``, not ``O((n + 2K)^2)``."""

    def __init__(self, hull, bodies, excitation, ports, q0=None, t0=0.0, *, g=9.81, moorings=()):
        from floatover_fmu.models import rigid

        model = rigid.one_body_model(hull, bodies, [], excitation, g=g, moorings=moorings)
        n_phys, n = len(model.names), hull.n
        self.hull = hull
        self.dofs, self.n_dofs, self.n_phys, self.ports = hull.dofs, n, n_phys, ports
        self.excitation = excitation
        self.time = float(t0)
        self.superposed = excitation.n_components > AUGMENTED_MAX_COMPONENTS
        gen = model.generator(0)
        if self.superposed:
            a = gen[:n_phys, :n_phys]
            # the particular solution, Re sum_k Y_k exp(i w_k t): one solve of
            # (i w_k I - A) Y_k = E phi_k per component (no modal form needed: the free
            # barge's generator in heave, roll and pitch has no well-conditioned one)
            phasors = np.array([excitation.phasors(d) for d in range(n)])  # (n, K)
            shifted = 1j * excitation.omega[:, None, None] * np.eye(n_phys) - a
            self._Y = np.linalg.solve(shifted, (model.force_input @ phasors).T[:, :, None])[:, :, 0]
            m = a
        else:
            m = np.array(gen)
            self._force_rows = np.array([excitation.coefficients(d) for d in range(n)])
        # the ports' forces (lines, and the Hermite port's cubics) are summed before they
        # enter: one cubic per DOF, whatever the ports
        e = np.zeros((m.shape[0], 2 * n))
        e[:n_phys, :n] = model.force_input
        self.stepper = _ChainStepper(m, e, n)
        self.state = np.zeros(m.shape[0])
        if q0 is not None:
            self.state[: 2 * n] = q0
        if not self.superposed:
            self.state[n_phys:] = excitation.states(t0)

    def _particular(self, t):
        return (np.exp(1j * self.excitation.omega * t) @ self._Y).real

    def step(self, h, u0, du, hermite=()):
        """Advance by ``h`` [s] with the ports' forces ``u0 + du * tau`` (port after port)
        and Hermite ports ``(values, their rates over the step, derivatives, their
        rates)`` (see :func:`force_ends`)."""
        if self.n_dofs == 1:  # heave: one cubic, in plain floats
            self._advance(h, _heave_ends(h, u0, du, hermite))
        else:
            self._advance(h, force_ends(h, u0, du, hermite, self.n_dofs))

    @property
    def z(self) -> float:
        """Heave [m]."""
        return float(self.state[0])

    @property
    def v(self) -> float:
        """Heave velocity [m/s]."""
        return float(self.state[self.n_dofs])

    def radiation_force(self, dof=0) -> float:
        """``-(C xi + D q')`` on ``dof`` [N or N m]."""
        rad, n = self.hull.radiation, self.n_dofs
        xi, rate = self.state[2 * n : self.n_phys], self.state[n : 2 * n]
        return float(-(rad.C[dof] @ xi) - rad.D[dof] @ rate)

    def output_rows(self, elevation=False):
        """The rows that map the state to ``[z, v, heave radiation force, heave excitation
        force, wave elevation]`` (each linear in it: the forcing states are the waves'
        cosines and sines), so one product gives all five; None when the state does not
        hold the waves (``superposed``). ``elevation``: whether the waves' amplitudes are
        elevations (a force given directly has none: that row is zero)."""
        if self.superposed:
            return None
        n, rad, wave = self.n_dofs, self.hull.radiation, self.excitation
        rows = np.zeros((5, self.state.size))
        rows[0, 0] = rows[1, n] = 1.0
        rows[2, n : 2 * n] = -rad.D[0]
        rows[2, 2 * n : self.n_phys] = -rad.C[0]
        rows[3, self.n_phys :] = self._force_rows[0]
        if elevation:
            rows[4, self.n_phys : -1 : 2] = wave.amplitude  # eta = sum a_k cos(w_k t + p_k)
        return rows

    def excitation_force(self, dof) -> float:
        if self.superposed:
            rotor = np.exp(1j * self.excitation.omega * self.time)
            return float((self.excitation.phasors(dof) * rotor).real.sum())
        return float(self._force_rows[dof] @ self.state[self.n_phys :])


class RigidDeckUnit:
    """The deck as a rigid body on M DSUs with N LMUs below it, in the barge's DOFs
    (:func:`floatover_fmu.models.rigid.two_body`'s deck rows).

    State ``[q_D, q_D', 1]``; inputs: the barge's ``q`` and ``q'``. The contact set is
    chosen at the start of each step from every leg's gap and held over the step (the
    master lands steps on each crossing); the barge's motion over the step is held when
    its rates are zero, else the cubic Hermite per DOF, as in :class:`DeckUnit`."""

    def __init__(self, deck, supports, legs, dofs, q0=None, t0=0.0, *, g=9.81):
        from floatover_fmu.models import rigid

        n = len(dofs)
        self.deck, self.supports, self.legs, self.dofs, self.n = deck, supports, legs, dofs, n
        # six DOFs: the legs' cones act on the deck too (contacts after the legs)
        self.stops = rigid.cone_stops(legs) if rigid.is_six(dofs) else ()
        self.contacts = (*legs, *self.stops)
        self.b_dsu = rigid.support_damping(supports, deck.mass)
        self.k_mat, self.b_mat = np.zeros((n, n)), np.zeros((n, n))
        self.rows_dsu = np.array([rigid.point_row(dofs, s.x, s.y) for s in supports])
        self.rows_leg = np.array([rigid.point_row(dofs, leg.x, leg.y) for leg in legs]).reshape(
            len(legs), n
        )
        for s, b, j in zip(supports, self.b_dsu, self.rows_dsu, strict=True):
            self.k_mat += s.k_dsu * np.outer(j, j)
            self.b_mat += b * np.outer(j, j)
        if rigid.is_six(dofs):  # the pads' shear holds the deck in surge, sway and yaw
            self.k_mat, self.b_mat = rigid._held_horizontally(
                self.k_mat, self.b_mat, supports, self.b_dsu, dofs
            )
        self.inv = np.linalg.inv(deck.mass_matrix(dofs))
        self.k_own = deck.gravity_stiffness(dofs, g) + self.k_mat
        self.gaps = np.array([leg.gap for leg in legs])
        self.k_leg = np.array([leg.k_lmu for leg in legs])
        self.b_leg = np.array([leg.b_lmu for leg in legs])
        self._modes = {}
        self.time = float(t0)
        self.state = np.zeros(2 * n + 1)
        self.state[-1] = 1.0
        if q0 is not None:
            self.state[: 2 * n] = q0
        self._carrier_acceleration = np.zeros(n)  # the barge's at the end of the last step
        self._k_dsu = np.array([s.k_dsu for s in supports])
        # the contacts' gaps, then their rates, as rows over the state [q_D, q_D', 1]
        n_c = len(self.contacts)
        rows = np.array([c.row(dofs) for c in self.contacts]).reshape(n_c, n)
        self._gap_rows = np.zeros((2 * n_c, 2 * n + 1))
        self._gap_rows[:n_c, :n] = rows
        self._gap_rows[:n_c, -1] = [c.gap for c in self.contacts]
        self._gap_rows[n_c:, n : 2 * n] = rows
        self._laws = [(leg.k_lmu, leg.b_lmu) for leg in legs]
        #: each leg's cone sides: {(leg, side): (sleeve, funnel)} contact indices (six DOFs)
        self.sides = {}
        index = {c.name: i for i, c in enumerate(self.contacts)}
        names = [leg.name for leg in legs]
        self._stop_legs = [names.index(stop.leg) for stop in self.stops]  # each cone's leg
        for i, (stop, leg) in enumerate(
            zip(self.stops, self._stop_legs, strict=True), start=len(legs)
        ):
            if not stop.funnel:
                side = f"{'xy'[stop.axis]}{'p' if stop.direction > 0 else 'm'}"
                self.sides[(leg, side)] = (i, index[stop.name + "^"])
        self._transitions = {}
        self._settle()
        # the state and the acceleration as floats too: a product's input is built from them
        self._values = self.state.tolist() + self._carrier_acceleration.tolist()

    def _mode(self, mask):
        """``(line stepper, Hermite stepper, output rows)`` of a contact set: the rows map
        ``[q_D, q_D', 1, a, q, q']`` (the deck's state, the barge's last acceleration and
        its motion) to each DSU's force, the generalised DSU force and its rate."""
        found = self._modes.get(mask)
        if found is None:
            from floatover_fmu.models.rigid import _contact_terms

            n, inv = self.n, self.inv
            k_s, b_s, f_s = _contact_terms(self.contacts, mask, self.dofs)
            m = np.zeros((2 * n + 1, 2 * n + 1))
            m[:n, n : 2 * n] = np.eye(n)
            m[n : 2 * n, :n] = -inv @ (self.k_own + k_s)
            m[n : 2 * n, n : 2 * n] = -inv @ (self.b_mat + b_s)
            m[n : 2 * n, -1] = inv @ f_s
            e = np.zeros((2 * n + 1, 2 * n))
            e[n : 2 * n, :n] = inv @ self.k_mat
            e[n : 2 * n, n:] = inv @ self.b_mat
            found = (_LinearStepper(m, e), _ChainStepper(m, e, n), self._output_rows(m, e))
            self._modes[mask] = found
        return found

    def _output_rows(self, m, e):
        n, k, b = self.n, self.k_mat, self.b_mat
        kj = self._k_dsu[:, None] * self.rows_dsu
        bj = self.b_dsu[:, None] * self.rows_dsu
        zeros = np.zeros((len(kj), 1))
        # the deck's accelerations: a_D = m_D . state + e_D . [q, q']
        m_d, e_d = m[n : 2 * n], e[n : 2 * n]
        rate_state = b @ m_d
        rate_state[:, n : 2 * n] += k
        return np.vstack(
            [
                np.hstack([kj, bj, zeros, np.zeros((len(kj), n)), -kj, -bj]),
                np.hstack([k, b, np.zeros((n, 1)), np.zeros((n, n)), -k, -b]),
                np.hstack([rate_state, -b, b @ e_d[:, :n], -k + b @ e_d[:, n:]]),
            ]
        )

    def _settle(self, values=None):
        """Keep the legs' gaps, rates and contact set of the state until it changes (a step
        or a restore): every read between uses them. ``values``: the gaps, then the
        rates, when the step's product gave them."""
        if values is None:
            values = (self._gap_rows @ self.state).tolist()
        n_c = len(self.contacts)
        g, r = values[:n_c], values[n_c:]
        mask = 0
        for i in range(n_c):
            if closed(g[i], r[i]):
                mask |= 1 << i
        self._g, self._r, self._mask = g, r, mask
        self._key = self._engaged_key(mask)
        self._rows = self._mode(self._key)[2]
        self._cones = None  # the cones' outputs of this contact set (:meth:`cones`)

    def _transition(self, mask, held, h):
        """The step's one product in a contact set: ``[X, q, q', dq, dq']`` (the deck's
        state, the barge's motion at the start and its rates over the step) to the state
        at its end, the barge's acceleration there (the cubic's, or 0 when held) and the
        legs' gaps and rates; cached by step length."""
        cache = self._transitions.get((mask, held))
        if cache is None:
            cache = self._transitions[(mask, held)] = {}
        found = cache.get(h)
        if found is None:
            found = _cached(cache, h, lambda h: self._build_transition(mask, held, h))
        return found

    def _build_transition(self, mask, held, h):
        linear, hermite, _ = self._mode(mask)
        n, s = self.n, self.state.size
        top = linear.matrices(h) if held else hermite.line_matrices(h)
        # each cubic's second derivative at the end, 2 a2 + 6 a3 h: with q1 = q0 + dq h and
        # v1 = v0 + dv h, 6 (v0 - dq) / h + 4 dv
        acc = np.zeros((n, s + 4 * n))
        if not held:
            eye = np.eye(n)
            acc[:, s + n : s + 2 * n] = 6.0 / h * eye
            acc[:, s + 2 * n : s + 3 * n] = -6.0 / h * eye
            acc[:, s + 3 * n :] = 4.0 * eye
        return np.vstack([top, acc, self._gap_rows @ top])

    def snapshot(self):
        """The state with the barge's last accelerations after it, the time, and the legs'
        gaps, rates and contact set (a restore from bytes recomputes them)."""
        state = np.concatenate((self.state, self._carrier_acceleration))
        return state, self.time, (self._g, self._r, self._mask, self._values)

    def restore(self, snap):
        n = self.n
        self.state, self.time = snap[0][:-n].copy(), snap[1]
        self._carrier_acceleration = snap[0][-n:].copy()
        if len(snap) > 2:  # the lists are replaced, never changed: shared safely
            self._g, self._r, self._mask, self._values = snap[2]
            self._key = self._engaged_key(self._mask)
            self._rows = self._mode(self._key)[2]
            self._cones = None
        else:
            self._values = snap[0].tolist()
            self._settle()

    @property
    def leg_gaps(self):
        return self.rows_leg @ self.state[: self.n] + self.gaps

    @property
    def leg_rates(self):
        return self.rows_leg @ self.state[self.n : 2 * self.n]

    @property
    def mask(self) -> int:
        return self._mask

    def step(self, h, u0, du):
        """Advance by ``h`` [s] on the barge's motion ``u0 = [q, q']`` at the start with
        the rates ``du`` over the step (all zero: held; else the cubic per DOF)."""
        n, s = self.n, self.state.size
        x = np.array((*self._values[:s], *u0, *du))
        new = self._transition(self._key, not any(du), h) @ x
        values = new.tolist()
        self.state = new[:s]
        self._carrier_acceleration = new[s : s + n]
        self._values = values[: s + n]
        self._settle(values[s + n :])
        self.time += h

    def _engaged_key(self, mask):
        """The contacts that act in the contact set ``mask``, as a mask: its generator's key
        (cones closed but not engaged leave it unchanged; without cones, ``mask``)."""
        if not self.stops:
            return mask
        from floatover_fmu.models.rigid import engaged

        return sum(1 << i for i, on in enumerate(engaged(self.contacts, mask)) if on)

    def cones(self) -> dict:
        """Six DOFs: the cones' outputs of the current state, ``force`` (per leg, its cones'
        horizontal force on the deck along x and y [N], flat: ``2 leg + axis``), ``gap`` and
        ``rate`` (per leg and side x+, x-, y+, y-, flat: ``4 leg + side``; the sleeve's gap
        while the leg is closed, else the funnel's; 1000 m for a side without a cone)."""
        if self._cones is None:
            from floatover_fmu.models.rigid import engaged

            n_legs = len(self.legs)
            force = [0.0] * (2 * n_legs)
            gap, rate = [1e3] * (4 * n_legs), [0.0] * (4 * n_legs)
            on = engaged(self.contacts, self._mask) if self.stops else ()
            for i, (stop, leg) in enumerate(
                zip(self.stops, self._stop_legs, strict=True), start=n_legs
            ):
                if on[i]:
                    force[2 * leg + stop.axis] += stop.direction * stop.k * self._g[i]
            for (leg, side), (sleeve, funnel) in self.sides.items():
                i = sleeve if self._mask >> leg & 1 else funnel
                at = 4 * leg + ("xp", "xm", "yp", "ym").index(side)
                gap[at], rate[at] = self._g[i], self._r[i]
            self._cones = {"cone_force": force, "cone_gap": gap, "cone_rate": rate}
        return self._cones

    def dsu_forces(self, q, v):
        """Each DSU's force on the barge [N] (eq. 16) at the barge's motion (q, v)."""
        n = self.n
        rel = self.rows_dsu @ (self.state[:n] - q)
        rate = self.rows_dsu @ (self.state[n : 2 * n] - v)
        return np.array([s.k_dsu for s in self.supports]) * rel + self.b_dsu * rate

    def generalised_dsu_force(self, q, v):
        """The DSUs' generalised force on the barge (heave force, roll, pitch moments)."""
        n = self.n
        return self.k_mat @ (self.state[:n] - q) + self.b_mat @ (self.state[n : 2 * n] - v)

    def generalised_dsu_force_rate(self, q, v):
        """Time derivative of :meth:`generalised_dsu_force` at the end of the last step:
        the deck's accelerations from its own equations of motion in the current contact
        set, the barge's from the cubics it moved on over the step (held motion: 0)."""
        n = self.n
        linear, _, _ = self._mode(self._key)
        a_deck = (linear.m[n : 2 * n] @ self.state) + linear.e[n : 2 * n] @ np.concatenate((q, v))
        rel_rate = self.state[n : 2 * n] - v
        return self.k_mat @ rel_rate + self.b_mat @ (a_deck - self._carrier_acceleration)

    def leg_forces(self):
        g, r = self.leg_gaps, self.leg_rates
        return np.where(closed(g, r), -self.k_leg * g - self.b_leg * r, 0.0)

    def outputs(self, q, v) -> dict:
        """Everything a read of the unit asks for, at the barge's motion (q, v), from one
        product with the contact set's output rows: the legs' gaps, rates and forces, each
        DSU's force on the barge, and the DSUs' generalised force on the barge with its
        time derivative (as :meth:`leg_forces`, :meth:`dsu_forces`,
        :meth:`generalised_dsu_force` and :meth:`generalised_dsu_force_rate`), as lists."""
        values, force = self.output_values(q, v)
        m, n, n_legs = len(self.supports), self.n, len(self.legs)
        return {
            "gap": self._g[:n_legs],
            "rate": self._r[:n_legs],
            "force": force,
            "dsu": values[:m],
            "generalised": values[m : m + n],
            "generalised_rate": values[m + n :],
        }

    def motion(self, i):
        """The deck's DOF i and its rate (floats)."""
        return self._values[i], self._values[self.n + i]

    def gap_and_rate(self, i):
        """Leg i's gap [m] and its rate [m/s] (floats)."""
        return self._g[i], self._r[i]

    def output_values(self, q, v):
        """:meth:`outputs` as two flat lists: each DSU's force, the generalised force and
        its rate; the legs' forces."""
        n_legs = len(self.legs)
        g, r, mask = self._g[:n_legs], self._r[:n_legs], self._mask
        values = (self._rows @ np.array((*self._values, *q, *v))).tolist()
        if not mask:
            return values, [0.0] * len(g)
        force = [
            -k * gi - b * ri if mask >> i & 1 else 0.0
            for i, ((k, b), gi, ri) in enumerate(zip(self._laws, g, r, strict=True))
        ]
        return values, force


class MatingDeckUnit:
    """The deck of the mating operation (:class:`~floatover_fmu.models.mating.Mating`'s deck
    rows): a rigid body on M unilateral DSUs, whose tops the jacks lower by the stroke s,
    over N LMU contacts (a tabulated curve's segments each one), in the barge's DOFs.

    The state ``[q_D, q_D', 1]`` is measured from the static equilibrium, the deck's weight
    on the DSUs (:func:`~floatover_fmu.models.mating.preloads`). The carriers are the
    barge's n DOFs and the stroke: n + 1 cubic Hermites over a step (held when their rates
    are all zero). Contacts are numbered legs first, then DSUs:

    * leg j's gap ``J_j q_D + gap_j``;
    * DSU i's gap ``J_i (q_D - q_B) - P_i / k_i + s``, depending on the inputs;

    each closed while :func:`~floatover_fmu.models.rigid.closed`, its force on the deck
    ``-k g - b g'`` (a total: P_i at rest). The contact set is chosen at the start of each
    step from the state and the carriers there and held over the step (the master lands
    steps on each crossing of every gap), and the outputs at the step's end are those of
    that set: continuous in the carriers' end values, so the master's iteration of them
    converges (a damped contact's force jumps by ``b g'`` where its gap crosses zero; the
    next step, in the new set, starts from it). The force on the barge is the DSUs' reaction less
    the deck's weight at rest (what the barge's state, measured from its own equilibrium
    with the deck on board, takes): zero at rest."""

    def __init__(self, deck, supports, legs, dofs, t0=0.0, *, g=9.81):
        from floatover_fmu.models import rigid
        from floatover_fmu.models.mating import preloads

        n = len(dofs)
        self.n, self.dofs, self.legs, self.supports = n, tuple(dofs), tuple(legs), tuple(supports)
        self.preload, j_dsu = preloads(deck, self.supports, self.dofs, g)
        j_leg = np.array([rigid.point_row(dofs, leg.x, leg.y) for leg in self.legs]).reshape(
            len(self.legs), n
        )
        self.n_legs, n_c = len(self.legs), len(self.legs) + len(self.supports)
        self.joints = np.vstack([j_leg, j_dsu])
        b_dsu = rigid.support_damping(self.supports, deck.mass)
        self.k = np.array([leg.k_lmu for leg in self.legs] + [s.k_dsu for s in self.supports])
        self.b = np.array([leg.b_lmu for leg in self.legs] + list(b_dsu))
        self.inv = np.linalg.inv(deck.mass_matrix(self.dofs))
        self.static = j_dsu.T @ self.preload
        self.k_own = deck.gravity_stiffness(self.dofs, g)
        # the gaps and rates as rows over [q_D, q_D', 1, c, c'], c = [q_B, s]
        s_x, nc = 2 * n + 1, n + 1
        width = s_x + 2 * nc
        self._width, self._s = width, s_x
        gap, rate = np.zeros((n_c, width)), np.zeros((n_c, width))
        gap[: self.n_legs, :n] = j_leg
        gap[: self.n_legs, 2 * n] = [leg.gap for leg in self.legs]
        rate[: self.n_legs, n : 2 * n] = j_leg
        for i, s in enumerate(self.supports):
            c = self.n_legs + i
            gap[c, :n], gap[c, s_x : s_x + n], gap[c, s_x + n] = j_dsu[i], -j_dsu[i], 1.0
            gap[c, 2 * n] = -self.preload[i] / s.k_dsu
            rate[c, n : 2 * n], rate[c, s_x + nc : s_x + nc + n] = j_dsu[i], -j_dsu[i]
            rate[c, s_x + nc + n] = 1.0
        self._gap, self._rate = gap, rate
        self._both = np.vstack([gap, rate])
        self._force = -self.k[:, None] * gap - self.b[:, None] * rate
        self._modes = {}
        self.time = float(t0)
        self.state = np.zeros(s_x)
        self.state[-1] = 1.0
        self._carrier_acceleration = np.zeros(nc)
        self.mask = self.mask_of(np.zeros(2 * nc))

    @property
    def n_contacts(self) -> int:
        return len(self.joints)

    def _mode(self, mask):
        """``(M, E, line stepper, Hermite stepper)`` of a contact set: the deck's
        equations ``X' = M X + E [c, c']``."""
        found = self._modes.get(mask)
        if found is None:
            n, inv, s_x = self.n, self.inv, self._s
            row = np.zeros((n, self._width))
            row[:, :n] = -self.k_own
            row[:, 2 * n] = -self.static
            for c in range(self.n_contacts):
                if mask >> c & 1:
                    row += np.outer(self.joints[c], self._force[c])
            acc = inv @ row
            m = np.zeros((s_x, s_x))
            m[:n, n : 2 * n] = np.eye(n)
            m[n : 2 * n] = acc[:, :s_x]
            e = np.zeros((s_x, self._width - s_x))
            e[n : 2 * n] = acc[:, s_x:]
            found = (m, e, _LinearStepper(m, e), _ChainStepper(m, e, n + 1))
            self._modes[mask] = found
        return found

    def _gaps(self, carriers):
        """Every contact's gap and rate at the state and the carriers ``[c, c']``."""
        values = self._both @ np.concatenate((self.state, carriers))
        return values[: self.n_contacts], values[self.n_contacts :]

    def mask_of(self, carriers) -> int:
        """The contact set at the state and the carriers ``[c, c']``."""
        g, r = self._gaps(carriers)
        mask = 0
        for c in np.flatnonzero(closed(g, r)).tolist():
            mask |= 1 << c
        return mask

    def step(self, h, u0, du):
        """Advance by ``h`` [s] from the carriers ``u0 = [c, c']`` (the barge's DOFs and the
        stroke, then their rates) with the rates ``du`` over the step (all zero: held; else
        the cubic per carrier)."""
        u0, du = np.asarray(u0, float), np.asarray(du, float)
        self.mask = self.mask_of(u0)
        _, _, linear, hermite = self._mode(self.mask)
        nc = self.n + 1
        if not du.any():
            self.state = linear.step(self.state, h, u0, du)
            self._carrier_acceleration = np.zeros(nc)
        else:
            top = hermite.line_matrices(h)
            self.state = top @ np.concatenate((self.state, u0, du))
            # each cubic's second derivative at the end: 6 (v0 - dq) / h + 4 dv
            self._carrier_acceleration = 6.0 * (u0[nc:] - du[:nc]) / h + 4.0 * du[nc:]
        self.state[-1] = 1.0
        self.time += h

    def snapshot(self):
        """The state, the carriers' accelerations and the contact set (a float: exact up
        to 2^53), and the time."""
        values = np.concatenate((self.state, self._carrier_acceleration, [float(self.mask)]))
        return values, self.time

    def restore(self, snap):
        s = self._s
        self.state, self.time = np.array(snap[0][:s], float), snap[1]
        self._carrier_acceleration = np.array(snap[0][s:-1], float)
        self.mask = int(snap[0][-1])

    def outputs(self, carriers) -> dict:
        """At the carriers ``[c, c']`` (the barge's DOFs and the stroke, then their rates):
        every contact's gap, rate and force on the deck (legs, then DSUs) in the last
        step's contact set, the force on the barge (generalised, the deck's weight at rest
        taken off) and its time derivative."""
        n, n_c = self.n, self.n_contacts
        g, r = self._gaps(carriers)
        mask = self.mask
        on = (mask >> np.arange(n_c)) & 1 == 1
        force = np.where(on, -self.k * g - self.b * r, 0.0)
        dsu = slice(self.n_legs, None)
        j_dsu = self.joints[dsu]
        on_barge = self.static - j_dsu.T @ force[dsu]
        # the rate: each closed DSU's -k g' - b g'', g'' = J (a_D - a_B) + s''
        m, e, _, _ = self._mode(mask)
        a_deck = m[n : 2 * n] @ self.state + e[n : 2 * n] @ carriers
        a_c = self._carrier_acceleration
        g2 = j_dsu @ (a_deck - a_c[:n]) + a_c[n]
        rate_f = np.where(on[dsu], -self.k[dsu] * r[dsu] - self.b[dsu] * g2, 0.0)
        return {
            "gap": g,
            "rate": r,
            "force": force,
            "generalised": on_barge,
            "generalised_rate": -j_dsu.T @ rate_f,
        }


class JackingUnit:
    """The jacks' stroke in time: ``s = rate (t - start)`` from ``start`` [s] until it
    reaches ``limit`` [m] (None: no limit), 0 before; its only state is the time."""

    def __init__(self, rate, start, limit=None, t0=0.0):
        self.rate, self.start, self.limit = float(rate), float(start), limit
        self.time = float(t0)

    def stroke(self, t=None) -> float:
        t = self.time if t is None else t
        s = self.rate * max(t - self.start, 0.0)
        return s if self.limit is None else min(s, float(self.limit))

    def stroke_rate(self, t=None) -> float:
        """The stroke's rate [m/s]: the right-hand one at a kink (what the coming step
        sees)."""
        t = self.time if t is None else t
        moving = t >= self.start and (self.limit is None or self.stroke(t) < self.limit)
        return self.rate if moving else 0.0

    def step(self, h):
        self.time += h

    def snapshot(self):
        return np.zeros(0), self.time

    def restore(self, snap):
        self.time = snap[1]

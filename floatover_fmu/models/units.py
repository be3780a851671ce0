"""Co-simulation units as pure numpy models: exact over a step for the inputs given.

Each unit here is what one FMU wraps (``floatover_fmu/slaves``). Between
communication points a unit is linear and time-invariant; its inputs are taken as
``u(t0 + tau) = u0 + du * tau`` over the step (``du = 0`` holds them), and the
state is advanced by one matrix exponential of the augmented system

    [x; c; s; 1; p; q]' = [[M, E, 0], [0, 0, I], [0, 0, 0]] [x; c; s; 1; p; q],

with ``p = u`` and ``q = du``. So a unit's accuracy over a step does not depend on
the step length, only on how well the inputs are described by a line.

A unit's whole mutable state is one numpy vector and one time (``state`` and
``time``), so saving and restoring it is a copy.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from floatover_fmu.hydro.identification import StateSpace
from floatover_fmu.models.piecewise import augment

_CACHE_SIZE = 64


def _cached(cache, h, build):
    """``build(h)``, kept in ``cache`` by step length; the least recently used goes first."""
    found = cache.pop(h, None)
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


class _HermiteStepper:
    """Transition over a step of ``X' = M X + E [z(t), v(t)]`` where the carrier's motion
    is the cubic through (z0, v0) at the start and (z1, v1) at the end, and v = dz/dt.

    The cubic is carried by a chain of four states (z and its first three derivatives,
    each the derivative of the previous, the last constant), so one matrix exponential
    of the augmented system is exact for it. Cached by step length: one matrix that maps
    the state and the chain's start values to ``X(h)``.
    """

    def __init__(self, m, e):
        self.m, self.e = np.asarray(m, float), np.asarray(e, float).reshape(len(m), 2)
        self.n_aug = self.m.shape[0]
        self._cache = {}

    def matrices(self, h):
        return _cached(self._cache, h, self._transition)

    def _transition(self, h):
        n = self.n_aug
        big = np.zeros((n + 4, n + 4))
        big[:n, :n] = self.m
        big[:n, n] = self.e[:, 0]
        big[:n, n + 1] = self.e[:, 1]
        big[n, n + 1] = big[n + 1, n + 2] = big[n + 2, n + 3] = 1.0
        return expm(big * h)[:n].copy()

    def step(self, x, h, z0, v0, z1, v1):
        a2 = (3.0 * (z1 - z0) / h - 2.0 * v0 - v1) / h
        a3 = (2.0 * (z0 - z1) / h + v0 + v1) / h**2
        return self.matrices(h) @ np.concatenate([x, (z0, v0, 2.0 * a2, 6.0 * a3)])


class BargeUnit:
    """Cummins heave (eq. 15) with the radiation state-space model and a regular wave.

    State ``[z, v, xi, c, s, 1]``; inputs (N): the external heave forces (deck/DSU
    and mooring), summed.

    Parameters
    ----------
    mass, added_mass_inf, stiffness : float
        Rigid mass [kg], A33(inf) [kg], K33 [N/m].
    radiation : StateSpace
        Eq. (6) model of the convolution.
    force_amplitude, omega, phase : float
        Wave force ``f sin(omega t + phase)`` [N], [rad/s], [rad].
    z0, v0 : float
        Initial heave [m] and velocity [m/s].
    """

    n_inputs = 2

    def __init__(
        self,
        mass,
        added_mass_inf,
        stiffness,
        radiation: StateSpace,
        force_amplitude,
        omega,
        phase=0.0,
        z0=0.0,
        v0=0.0,
        t0=0.0,
    ):
        r = radiation.order
        n = 2 + r
        inertia = mass + added_mass_inf
        a = np.zeros((n, n))
        a[0, 1] = 1.0
        a[1, 0] = -stiffness / inertia
        a[1, 1] = -radiation.D / inertia
        a[1, 2:] = -radiation.C.ravel() / inertia
        a[2:, 1] = radiation.B.ravel()
        a[2:, 2:] = radiation.A
        e_force = np.zeros(n)
        e_force[1] = 1.0 / inertia
        m = augment(a, np.zeros(n), e_force, force_amplitude, omega)
        e = np.zeros((n + 3, self.n_inputs))
        e[1, :] = 1.0 / inertia
        self.stepper = _LinearStepper(m, e)
        self.radiation, self.n = radiation, n
        self.force_amplitude, self.omega, self.phase = force_amplitude, omega, phase
        self.time = float(t0)
        self.state = np.zeros(n + 3)
        self.state[0], self.state[1] = z0, v0
        self.state[n:] = [np.cos(omega * t0 + phase), np.sin(omega * t0 + phase), 1.0]

    def snapshot(self):
        return self.state.copy(), self.time

    def restore(self, snap):
        self.state, self.time = snap[0].copy(), snap[1]

    def step(self, h, u0, du):
        """Advance by ``h`` [s] with inputs ``u0 + du * tau`` [N], [N/s]."""
        self.state = self.stepper.step(self.state, h, u0, du)
        self.time += h

    @property
    def z(self) -> float:
        return float(self.state[0])

    @property
    def v(self) -> float:
        return float(self.state[1])

    @property
    def radiation_force(self) -> float:
        """``-(C xi + D v)`` [N]."""
        rad = self.radiation
        return float(-(rad.C.ravel() @ self.state[2 : self.n]) - rad.D * self.state[1])

    @property
    def excitation_force(self) -> float:
        return float(self.force_amplitude * self.state[self.n + 1])


class DeckUnit:
    """Deck on the DSU spring-damper with the LMU below it, eqs. (12)-(14).

    State ``[z_D, v_D, c, s, 1]`` (the harmonic states are unused and kept for a
    uniform layout); inputs: the barge's heave z3 [m] and velocity v3 [m/s]. The
    contact mode is chosen at the start of each step from the gap ``z_D + gap``
    (contact while < 0, or at 0 while closing) and held over the step: the master
    finds the crossings from the ``gap`` output and lands steps on them.

    Over a step the barge's motion is held when both rates are zero; otherwise it is the
    cubic Hermite through (z3, v3) at the start and (z3 + dz h, v3 + dv h) at the end,
    with v3 its derivative. Through a 4e9 N/m spring a line would cost ``K z'' h^2 / 8``
    of force error; the cubic costs ``O(h^4)``.
    """

    n_inputs = 2

    def __init__(self, mass, k_dsu, b_dsu, k_lmu, b_lmu, gap, z0=0.0, v0=0.0, t0=0.0):
        self.mass, self.k_dsu, self.b_dsu = mass, k_dsu, b_dsu
        self.k_lmu, self.b_lmu, self.gap = k_lmu, b_lmu, gap
        a = np.array([[0.0, 1.0], [-k_dsu / mass, -b_dsu / mass]])
        e = np.zeros((5, 2))
        e[1] = [k_dsu / mass, b_dsu / mass]
        free = augment(a, np.zeros(2), np.zeros(2), 0.0, 1.0)
        a_c = a.copy()
        a_c[1] -= [k_lmu / mass, b_lmu / mass]
        contact = augment(a_c, np.array([0.0, -k_lmu * gap / mass]), np.zeros(2), 0.0, 1.0)
        self.steppers = (_LinearStepper(free, e), _LinearStepper(contact, e))
        self.hermite = (_HermiteStepper(free, e), _HermiteStepper(contact, e))
        self.time = float(t0)
        self.state = np.array([z0, v0, 1.0, 0.0, 1.0])

    def snapshot(self):
        return self.state.copy(), self.time

    def restore(self, snap):
        self.state, self.time = snap[0].copy(), snap[1]

    @property
    def in_contact(self) -> bool:
        g = self.state[0] + self.gap
        return bool(g < 0 or (g == 0 and self.state[1] < 0))

    def step(self, h, u0, du):
        mode = 1 if self.in_contact else 0
        (z0, v0), (dz, dv) = u0, du
        if dz == 0.0 and dv == 0.0:
            self.state = self.steppers[mode].step(self.state, h, np.array([z0, v0]), np.zeros(2))
        else:
            self.state = self.hermite[mode].step(self.state, h, z0, v0, z0 + dz * h, v0 + dv * h)
        self.time += h

    def dsu_force(self, z3, v3) -> float:
        """Force of the DSUs on a barge at heave z3 [m], velocity v3 [m/s], eq. (16) [N]."""
        return float(-self.k_dsu * (z3 - self.state[0]) - self.b_dsu * (v3 - self.state[1]))

    @property
    def lmu_force(self) -> float:
        """Eq. (13)'s right side while in contact, else 0 [N]."""
        if not self.in_contact:
            return 0.0
        return float(-self.k_lmu * (self.state[0] + self.gap) - self.b_lmu * self.state[1])


def lmu_force(z, v, k_lmu, b_lmu, gap) -> float:
    """Eq. (11): mating force on a carrier at heave z [m], velocity v [m/s] [N]."""
    if z + gap < 0 or (z + gap == 0 and v < 0):
        return float(-k_lmu * (z + gap) - b_lmu * v)
    return 0.0


def mooring_force(z, v, stiffness, damping, slack=0.0) -> float:
    """Heave mooring: ``-k z - c v``, or with ``slack > 0`` a taut line that acts only
    when ``|z| > slack`` (``-k (z - sign(z) slack)``) [N]."""
    if slack > 0:
        if abs(z) <= slack:
            return float(-damping * v) if damping else 0.0
        return float(-stiffness * (z - np.sign(z) * slack) - damping * v)
    return float(-stiffness * z - damping * v)

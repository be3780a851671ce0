"""The paper's systems as piecewise-linear state-space models.

Heave z is positive up and measured from static equilibrium; forces are
positive up. The wave force is ``f sin(w t + theta)``.

* :func:`andreaus`: the bilinear soft-impact oscillator, eqs. (7)-(9); contact
  while ``x >= delta``.
* :func:`one_body`: barge and deck as one rigid body with the LMU contact,
  eqs. (10)-(11); contact while ``z <= -gap``.
* :func:`two_body`: barge and deck on the DSU spring-damper, eqs. (12)-(16);
  contact while ``z_D <= -gap``.
* :func:`free_body`: the Cummins equation without forcing or contact (the
  transient decay of section 4.1, Fig. 6).

The radiation convolution ``mu = int h(t - s) v(s) ds`` is the state-space
model ``xi' = A xi + B v``, ``mu = C xi + D v`` (eq. 6), so the radiation force
is ``-mu``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from floatover_fmu.errors import FloatoverError
from floatover_fmu.hydro.identification import StateSpace
from floatover_fmu.models.piecewise import PiecewiseLinearSystem, augment


class ParameterError(FloatoverError, ValueError):
    """A model parameter is out of its range."""


def check_value(name, value, *, positive=False, nonnegative=False):
    """ParameterError naming the parameter unless ``value`` is finite (and > 0 / >= 0)."""
    if not np.isfinite(value):
        raise ParameterError(f"{name}={value!r} must be finite")
    if positive and not value > 0:
        raise ParameterError(f"{name}={value!r} must be > 0")
    if nonnegative and value < 0:
        raise ParameterError(f"{name}={value!r} must be >= 0")


@dataclass(frozen=True)
class Forcing:
    """Harmonic force ``amplitude sin(omega t + phase)``: [N], [rad/s], [rad]."""

    amplitude: float
    omega: float
    phase: float = 0.0

    def __post_init__(self):
        check_value("force_amplitude", self.amplitude, nonnegative=True)
        check_value("omega", self.omega, positive=True)
        check_value("phase", self.phase)


@dataclass(frozen=True)
class Andreaus:
    """Eqs. (7)-(9): mass [kg], stiffnesses [N/m], dampings [N s/m], obstacle delta [m]."""

    mass: float = 1.0
    k1: float = 1.0
    k2: float = 1e3
    b1: float = 6.2e-4
    b2: float = 6.2
    delta: float = 1.0

    def __post_init__(self):
        check_value("mass", self.mass, positive=True)
        for name in ("k1", "k2", "b1", "b2"):
            check_value(name, getattr(self, name), nonnegative=True)
        check_value("delta", self.delta)


def andreaus(p: Andreaus, forcing: Forcing) -> PiecewiseLinearSystem:
    """State ``[x, v]``; contact while ``x >= delta`` (``g = delta - x``)."""
    m = p.mass
    free = np.array([[0.0, 1.0], [-p.k1 / m, -p.b1 / m]])
    contact = np.array([[0.0, 1.0], [-(p.k1 + p.k2) / m, -(p.b1 + p.b2) / m]])
    e = np.array([0.0, 1.0 / m])
    gap_row = np.r_[-1.0, 0.0, 0.0, 0.0, p.delta]
    return PiecewiseLinearSystem(
        augment(free, np.zeros(2), e, forcing.amplitude, forcing.omega),
        augment(contact, np.array([0.0, p.k2 * p.delta / m]), e, forcing.amplitude, forcing.omega),
        gap_row,
        forcing.omega,
        forcing.phase,
        names=["x", "v"],
    )


@dataclass(frozen=True)
class Floating:
    """Table 1 quantities of a floating barge (and deck).

    Attributes
    ----------
    mass : float
        Rigid mass moving with the hull [kg]: MB + MD for the one-body system, MB
        for the two-body system.
    added_mass_inf : float
        A33(inf) [kg].
    stiffness : float
        K33 [N/m].
    radiation : StateSpace
        Radiation model of eq. (6).
    """

    mass: float
    added_mass_inf: float
    stiffness: float
    radiation: StateSpace

    def __post_init__(self):
        check_value("mass", self.mass, positive=True)
        check_value("added_mass_inf", self.added_mass_inf, nonnegative=True)
        check_value("k_hydrostatic", self.stiffness, nonnegative=True)


@dataclass(frozen=True)
class Contact:
    """LMU law of eq. (11): stiffness [N/m], damping [N s/m], initial gap [m]."""

    k_lmu: float = 6.5e8
    b_lmu: float = 0.0
    gap: float = 0.0

    def __post_init__(self):
        check_value("k_lmu", self.k_lmu, nonnegative=True)
        check_value("b_lmu", self.b_lmu, nonnegative=True)
        check_value("gap", self.gap, nonnegative=True)


def _body_block(body: Floating):
    """Rows of ``[z, v, xi]`` for the Cummins equation without external forces."""
    rad = body.radiation
    r = rad.order
    inertia = body.mass + body.added_mass_inf
    a = np.zeros((2 + r, 2 + r))
    a[0, 1] = 1.0
    a[1, 0] = -body.stiffness / inertia
    a[1, 1] = -rad.D / inertia
    a[1, 2:] = -rad.C.ravel() / inertia
    a[2:, 1] = rad.B.ravel()
    a[2:, 2:] = rad.A
    return a, inertia


def free_body(body: Floating) -> PiecewiseLinearSystem:
    """State ``[z, v, xi]``, no forcing and no contact (both modes are the same)."""
    a, _ = _body_block(body)
    n = a.shape[0]
    gen = augment(a, np.zeros(n), np.zeros(n), 0.0, 1.0)
    gap_row = np.zeros(n + 3)
    gap_row[-1] = 1.0  # g = 1 > 0: never in contact
    names = ["z", "v"] + [f"xi{i}" for i in range(n - 2)]
    return PiecewiseLinearSystem(gen, gen, gap_row, 1.0, 0.0, names=names)


def one_body(body: Floating, contact: Contact, forcing: Forcing) -> PiecewiseLinearSystem:
    """Eqs. (10)-(11): state ``[z, v, xi]``; contact while ``z <= -gap``."""
    a, inertia = _body_block(body)
    n = a.shape[0]
    e = np.zeros(n)
    e[1] = 1.0 / inertia
    a_c = a.copy()
    a_c[1, 0] -= contact.k_lmu / inertia
    a_c[1, 1] -= contact.b_lmu / inertia
    b_c = np.zeros(n)
    b_c[1] = -contact.k_lmu * contact.gap / inertia
    gap_row = np.zeros(n + 3)
    gap_row[0], gap_row[-1] = 1.0, contact.gap
    names = ["z", "v"] + [f"xi{i}" for i in range(n - 2)]
    return PiecewiseLinearSystem(
        augment(a, np.zeros(n), e, forcing.amplitude, forcing.omega),
        augment(a_c, b_c, e, forcing.amplitude, forcing.omega),
        gap_row,
        forcing.omega,
        forcing.phase,
        names=names,
    )


@dataclass(frozen=True)
class Deck:
    """Deck on the DSUs, eqs. (12)-(14): mass [kg], k_dsu [N/m], damping ratio mu [-]."""

    mass: float = 2.02e7
    k_dsu: float = 3.97e9
    damping_ratio: float = 0.05

    def __post_init__(self):
        check_value("m_deck", self.mass, positive=True)
        check_value("k_dsu", self.k_dsu, positive=True)
        check_value("dsu_damping_ratio", self.damping_ratio, nonnegative=True)

    @property
    def b_dsu(self) -> float:
        """Eq. (14): ``B_DSU = 2 mu M_D sqrt(K_DSU / M_D)`` [N s/m]."""
        return 2.0 * self.damping_ratio * self.mass * np.sqrt(self.k_dsu / self.mass)


def two_body(
    barge: Floating,
    deck: Deck,
    contact: Contact,
    forcing: Forcing,
    *,
    mooring: tuple[float, float] = (0.0, 0.0),
) -> PiecewiseLinearSystem:
    """Eqs. (12)-(16): state ``[z, v, xi, z_D, v_D]``; contact while ``z_D <= -gap``.

    ``mooring = (k, c)`` adds a linear heave mooring ``-k z - c v`` on the barge [N/m, N s/m].
    """
    a_b, inertia = _body_block(barge)
    nb = a_b.shape[0]
    n = nb + 2
    iz, iv = nb, nb + 1
    k, c, md = deck.k_dsu, deck.b_dsu, deck.mass
    a = np.zeros((n, n))
    a[:nb, :nb] = a_b
    # barge: F_D = -K (z - z_D) - B (v - v_D), eq. (16)
    a[1, 0] -= k / inertia
    a[1, 1] -= c / inertia
    a[1, iz] += k / inertia
    a[1, iv] += c / inertia
    a[1, 0] -= mooring[0] / inertia
    a[1, 1] -= mooring[1] / inertia
    # deck, eq. (12)
    a[iz, iv] = 1.0
    a[iv, iz] = -k / md
    a[iv, iv] = -c / md
    a[iv, 0] = k / md
    a[iv, 1] = c / md
    a_c = a.copy()  # eq. (13)
    a_c[iv, iz] -= contact.k_lmu / md
    a_c[iv, iv] -= contact.b_lmu / md
    b_c = np.zeros(n)
    b_c[iv] = -contact.k_lmu * contact.gap / md
    e = np.zeros(n)
    e[1] = 1.0 / inertia
    gap_row = np.zeros(n + 3)
    gap_row[iz], gap_row[-1] = 1.0, contact.gap
    names = ["z", "v"] + [f"xi{i}" for i in range(nb - 2)] + ["z_deck", "v_deck"]
    return PiecewiseLinearSystem(
        augment(a, np.zeros(n), e, forcing.amplitude, forcing.omega),
        augment(a_c, b_c, e, forcing.amplitude, forcing.omega),
        gap_row,
        forcing.omega,
        forcing.phase,
        names=names,
    )

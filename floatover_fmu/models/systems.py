"""The Andreaus oscillator, the heave mooring, and the exact solver's two-mode form.

Heave z is positive up and measured from static equilibrium; forces are positive up. The
wave force comes from a :class:`~floatover_fmu.models.excitation.WaveExcitation`.

* :class:`Andreaus`: the oscillator and its obstacle, eqs. (7)-(9), and :func:`andreaus`
  (contact while ``x >= delta``);
* :class:`Mooring`: a heave spring-damper on the barge (linear, or with a slack band in the
  co-simulation unit);
* :func:`piecewise`: a system of two modes (free and in contact) on one switching
  surface, in the exact solver's augmented or superposed form.

The paper's one-body and two-body systems (eqs. 10-16) and the Cummins equation (eq. 15)
are the heave case of :mod:`floatover_fmu.models.rigid`: one LMU and one DSU at the
reference point.

The radiation convolution ``mu = int h(t - s) v(s) ds`` is the state-space model
``xi' = A xi + B v``, ``mu = C xi + D v`` (eq. 6), so the radiation force is ``-mu``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from floatover_fmu.errors import ParameterError  # noqa: F401 - re-exported
from floatover_fmu.models.defaults import ANDREAUS
from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.piecewise import PiecewiseLinearSystem, SuperposedSystem, augment


def check_value(name, value, *, positive=False, nonnegative=False):
    """ParameterError naming the parameter unless ``value`` is finite (and > 0 / >= 0)."""
    if not np.isfinite(value):
        raise ParameterError(f"{name}={value!r} must be finite")
    if positive and not value > 0:
        raise ParameterError(f"{name}={value!r} must be > 0")
    if nonnegative and value < 0:
        raise ParameterError(f"{name}={value!r} must be >= 0")


# -- the oscillator ---------------------------------------------------------------------
@dataclass(frozen=True)
class Andreaus:
    """Eqs. (7)-(9): mass [kg], stiffnesses [N/m], dampings [N s/m], obstacle delta [m].

    Contact while ``x >= delta``; the obstacle's force is then ``-k2 (x - delta) - b2 v``."""

    mass: float = ANDREAUS["mass"]
    k1: float = ANDREAUS["k1"]
    k2: float = ANDREAUS["k2"]
    b1: float = ANDREAUS["b1"]
    b2: float = ANDREAUS["b2"]
    delta: float = ANDREAUS["delta"]

    def __post_init__(self):
        check_value("mass", self.mass, positive=True)
        for name in ("k1", "k2", "b1", "b2"):
            check_value(name, getattr(self, name), nonnegative=True)
        check_value("delta", self.delta)

    def penetration(self, x):
        return x - self.delta

    def force(self, x, v, contact):
        """Eq. (9)'s contact part [N] where ``contact``, else 0."""
        return np.where(contact, -self.k2 * self.penetration(x) - self.b2 * v, 0.0)

    def rows(self, n, z_index):
        force, depth = np.zeros(n), np.zeros(n)
        depth[z_index] = 1.0
        force[z_index], force[z_index + 1] = -self.k2, -self.b2
        return force, depth, (self.k2 * self.delta, -self.delta)


# -- loads -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Mooring:
    """Heave mooring ``-k z - c v`` [N/m, N s/m]; with ``slack > 0`` a taut line acting only
    when ``|z| > slack`` (``-k (z - sign(z) slack) - c v``; the co-simulation unit only:
    it is not piecewise linear on one switching surface)."""

    stiffness: float = 0.0
    damping: float = 0.0
    slack: float = 0.0

    def __post_init__(self):
        check_value("k_mooring", self.stiffness, nonnegative=True)
        check_value("c_mooring", self.damping, nonnegative=True)
        check_value("slack", self.slack, nonnegative=True)

    def force(self, z, v) -> float:
        if self.slack > 0:
            if abs(z) <= self.slack:
                return float(-self.damping * v) if self.damping else 0.0
            return float(-self.stiffness * (z - np.sign(z) * self.slack) - self.damping * v)
        return float(-self.stiffness * z - self.damping * v)


# -- systems -----------------------------------------------------------------------------
def _gap_row(n, excitation, index, sign, offset):
    row = np.zeros(n + excitation.n_states)
    row[index], row[-1] = sign, offset
    return row


#: up to this many wave components the forcing states augment the state (one small matrix
#: product per step); above it their particular solutions are superposed
#: (:class:`~floatover_fmu.models.piecewise.SuperposedSystem`), at a cost linear in their number
AUGMENTED_MAX_COMPONENTS = 4


def piecewise(free, contact, e, gap, excitation, names, *, superposed=None):
    """The exact solver's system for the modes ``free = (A, b)`` and ``contact = (A_c, b_c)``
    under ``excitation`` entering at ``e``, with the gap ``gap = (index, sign, offset)``
    (``g = sign x[index] + offset``, contact while g < 0). ``superposed`` forces the form
    (default: by the number of components)."""
    n = free[0].shape[0]
    index, sign, offset = gap
    if superposed is None:
        superposed = excitation.n_components > AUGMENTED_MAX_COMPONENTS
    if superposed:
        row = np.zeros(n)
        row[index] = sign
        return SuperposedSystem([free, contact], e, row, offset, excitation, names=names)
    system = PiecewiseLinearSystem(
        augment(free[0], free[1], e, excitation),
        augment(contact[0], contact[1], e, excitation),
        _gap_row(n, excitation, index, sign, offset),
        excitation,
        names=names,
    )
    system.e_force = np.asarray(e, float)
    return system


def transfer(system, omega, row) -> np.ndarray:
    """The free mode's linear response ``row . x`` per unit wave force at ``omega``
    [rad/s]: ``row . (i omega I - A)^-1 e`` (the RAO is this times X(omega))."""
    a = system.physical(0)
    eye = np.eye(a.shape[0])
    return np.array(
        [row @ np.linalg.solve(1j * w * eye - a, system.e_force) for w in np.ravel(omega)]
    )


def andreaus(p: Andreaus, excitation: WaveExcitation) -> PiecewiseLinearSystem:
    """State ``[x, v]``; contact while ``x >= delta`` (``g = delta - x``)."""
    m = p.mass
    free = np.array([[0.0, 1.0], [-p.k1 / m, -p.b1 / m]])
    contact = np.array([[0.0, 1.0], [-(p.k1 + p.k2) / m, -(p.b1 + p.b2) / m]])
    e = np.array([0.0, 1.0 / m])
    system = piecewise(
        (free, np.zeros(2)),
        (contact, np.array([0.0, p.k2 * p.delta / m])),
        e,
        (0, -1.0, p.delta),
        excitation,
        ["x", "v"],
    )
    system.law = p
    return system

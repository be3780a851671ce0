"""The physics as objects: bodies, connections, contacts and loads, each law written once,
and the paper's systems assembled from them as piecewise-linear state-space models.

Heave z is positive up and measured from static equilibrium; forces are positive up. The
wave force comes from a :class:`~floatover_fmu.models.excitation.WaveExcitation`.

* :class:`Floating`: a floating body and its Cummins equation (eq. 15) with the radiation
  state-space model (eq. 6), :meth:`Floating.cummins`;
* :class:`Deck`: the deck mass on the DSU spring-damper, eqs. (12), (14), (16);
* :class:`Contact`: the LMU law, eq. (11); :class:`Andreaus` the oscillator's obstacle,
  eqs. (7)-(9);
* :class:`Mooring`: a heave spring-damper on the barge (linear, or with a slack band in the
  co-simulation unit).

Systems: :func:`andreaus` (contact while ``x >= delta``), :func:`one_body` (barge and deck
as one rigid body, eqs. 10-11; contact while ``z <= -gap``), :func:`two_body` (eqs. 12-16;
contact while ``z_D <= -gap``) and :func:`free_body` (Fig. 6's transient decay). The
co-simulation units (:mod:`floatover_fmu.models.units`) are built from the same objects.

The radiation convolution ``mu = int h(t - s) v(s) ds`` is the state-space model
``xi' = A xi + B v``, ``mu = C xi + D v`` (eq. 6), so the radiation force is ``-mu``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from floatover_fmu.errors import ParameterError  # noqa: F401 - re-exported
from floatover_fmu.models.defaults import ANDREAUS, TABLE1
from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.piecewise import PiecewiseLinearSystem, SuperposedSystem, augment
from floatover_fmu.statespace import StateSpace


def check_value(name, value, *, positive=False, nonnegative=False):
    """ParameterError naming the parameter unless ``value`` is finite (and > 0 / >= 0)."""
    if not np.isfinite(value):
        raise ParameterError(f"{name}={value!r} must be finite")
    if positive and not value > 0:
        raise ParameterError(f"{name}={value!r} must be > 0")
    if nonnegative and value < 0:
        raise ParameterError(f"{name}={value!r} must be >= 0")


# -- bodies ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Floating:
    """A floating body in heave (Table 1 quantities).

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

    @property
    def inertia(self) -> float:
        """M + A33(inf) [kg]."""
        return self.mass + self.added_mass_inf

    def cummins(self) -> np.ndarray:
        """Eq. (15) without external forces, as rows of ``[z, v, xi]``: ``z' = v``,
        ``(M + A_inf) v' = -K z - (C xi + D v)``, ``xi' = A xi + B v``."""
        rad = self.radiation
        inertia = self.inertia
        a = np.zeros((2 + rad.order, 2 + rad.order))
        a[0, 1] = 1.0
        a[1, 0] = -self.stiffness / inertia
        a[1, 1] = -rad.D.item() / inertia
        a[1, 2:] = -rad.C.ravel() / inertia
        a[2:, 1] = rad.B.ravel()
        a[2:, 2:] = rad.A
        return a

    def radiation_force(self, v, xi) -> float:
        """``-(C xi + D v)`` [N]."""
        rad = self.radiation
        return float(-(rad.C.ravel() @ xi) - rad.D.item() * v)


def dsu_damping(mass, k_dsu, damping_ratio) -> float:
    """Eq. (14): ``B_DSU = 2 mu M_D sqrt(K_DSU / M_D)`` [N s/m]."""
    return 2.0 * damping_ratio * mass * np.sqrt(k_dsu / mass)


@dataclass(frozen=True)
class Deck:
    """Deck on the DSUs, eqs. (12)-(14): mass [kg], k_dsu [N/m], damping ratio mu [-]."""

    mass: float = TABLE1["m_deck"]
    k_dsu: float = TABLE1["k_dsu"]
    damping_ratio: float = TABLE1["dsu_damping_ratio"]
    #: B_DSU of eq. (14) [N s/m], from the three above
    b_dsu: float = field(init=False, repr=False)

    def __post_init__(self):
        check_value("m_deck", self.mass, positive=True)
        check_value("k_dsu", self.k_dsu, positive=True)
        check_value("dsu_damping_ratio", self.damping_ratio, nonnegative=True)
        object.__setattr__(self, "b_dsu", dsu_damping(self.mass, self.k_dsu, self.damping_ratio))

    def force_on_barge(self, z, v, z_deck, v_deck):
        """Eq. (16): ``F_D = -K (z - z_D) - B (v - v_D)`` [N] (arrays or floats)."""
        return -self.k_dsu * (z - z_deck) - self.b_dsu * (v - v_deck)

    def force_row(self) -> np.ndarray:
        """Eq. (16) as coefficients of ``(z, v, z_D, v_D)`` [N/m, N s/m]."""
        k, c = self.k_dsu, self.b_dsu
        return np.array([-k, -c, k, c])

    def motion(self):
        """Eq. (12) as ``[z_D, v_D]' = own @ [z_D, v_D] + carrier @ [z, v]``: the two
        (2, 2) matrices (the LMU comes on top in contact)."""
        k, c, md = self.k_dsu, self.b_dsu, self.mass
        own = np.array([[0.0, 1.0], [-k / md, -c / md]])
        carrier = np.array([[0.0, 0.0], [k / md, c / md]])
        return own, carrier


# -- contacts ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Contact:
    """LMU law of eq. (11): stiffness [N/m], damping [N s/m], initial gap [m].

    Contact while ``z + gap < 0`` (or at 0 while closing); the mating force on the impacting
    body is then ``-k (z + gap) - b v``, zero otherwise.
    """

    k_lmu: float = TABLE1["k_lmu"]
    b_lmu: float = TABLE1["b_lmu"]
    gap: float = TABLE1["gap"]

    def __post_init__(self):
        check_value("k_lmu", self.k_lmu, nonnegative=True)
        check_value("b_lmu", self.b_lmu, nonnegative=True)
        check_value("gap", self.gap, nonnegative=True)

    def in_contact(self, z, v) -> bool:
        g = z + self.gap
        return bool(g < 0 or (g == 0 and v < 0))

    def penetration(self, z):
        """Depth below the receptor [m] (positive in contact)."""
        return -(z + self.gap)

    def force(self, z, v, contact=None):
        """Eq. (11) [N]; ``contact`` (a bool array) says where it acts (default: from z, v)."""
        if contact is None:  # one state (a co-simulation unit, on every read)
            g = z + self.gap
            if g < 0 or (g == 0 and v < 0):
                return float(-self.k_lmu * g - self.b_lmu * v)
            return 0.0
        return np.where(contact, self.k_lmu * self.penetration(z) - self.b_lmu * v, 0.0)

    def rows(self, n, z_index):
        """The force and the penetration as ``row . x + offset`` of an n-state (for the
        exact per-contact maxima): ``(force_row, depth_row, (force_offset, depth_offset))``."""
        force, depth = np.zeros(n), np.zeros(n)
        depth[z_index] = -1.0
        force[z_index], force[z_index + 1] = -self.k_lmu, -self.b_lmu
        return force, depth, (-self.k_lmu * self.gap, -self.gap)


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
    return piecewise(
        (free, np.zeros(2)),
        (contact, np.array([0.0, p.k2 * p.delta / m])),
        e,
        (0, -1.0, p.delta),
        excitation,
        ["x", "v"],
    )


def _names(body_states):
    return ["z", "v"] + [f"xi{i}" for i in range(body_states - 2)]


def free_body(body: Floating) -> PiecewiseLinearSystem:
    """State ``[z, v, xi]``, no forcing and no contact (both modes are the same)."""
    a = body.cummins()
    n = a.shape[0]
    calm = WaveExcitation.none()
    gen = augment(a, np.zeros(n), np.zeros(n), calm)
    gap_row = _gap_row(n, calm, 0, 0.0, 1.0)  # g = 1 > 0: never in contact
    return PiecewiseLinearSystem(gen, gen, gap_row, calm, names=_names(n))


def with_contact(a, row, contact: Contact, mass):
    """A mode matrix and constant with the LMU acting on the body whose velocity row is
    ``row`` (its heave is ``row - 1``), eq. (11) / eq. (13)."""
    n = a.shape[0]
    a_c = a.copy()
    a_c[row, row - 1] -= contact.k_lmu / mass
    a_c[row, row] -= contact.b_lmu / mass
    b_c = np.zeros(n)
    b_c[row] = -contact.k_lmu * contact.gap / mass
    return a_c, b_c


def one_body(body: Floating, contact: Contact, excitation: WaveExcitation) -> PiecewiseLinearSystem:
    """Eqs. (10)-(11): state ``[z, v, xi]``; contact while ``z <= -gap``."""
    a = body.cummins()
    n = a.shape[0]
    e = np.zeros(n)
    e[1] = 1.0 / body.inertia
    a_c, b_c = with_contact(a, 1, contact, body.inertia)
    return piecewise((a, np.zeros(n)), (a_c, b_c), e, (0, 1.0, contact.gap), excitation, _names(n))


def two_body(
    barge: Floating,
    deck: Deck,
    contact: Contact,
    excitation: WaveExcitation,
    *,
    mooring: Mooring | None = None,
) -> PiecewiseLinearSystem:
    """Eqs. (12)-(16): state ``[z, v, xi, z_D, v_D]``; contact while ``z_D <= -gap``.

    A linear ``mooring`` adds ``-k z - c v`` on the barge.
    """
    a_b = barge.cummins()
    inertia = barge.inertia
    nb = a_b.shape[0]
    n = nb + 2
    iz, iv = nb, nb + 1
    mooring = mooring or Mooring()
    if mooring.slack:
        raise ParameterError("a slack mooring has no monolithic model; use the Mooring unit")
    a = np.zeros((n, n))
    a[:nb, :nb] = a_b
    # barge: the DSU force of eq. (16) and the mooring
    dz, dv, dzd, dvd = deck.force_row() / inertia
    a[1, 0] += dz
    a[1, 1] += dv
    a[1, iz] += dzd
    a[1, iv] += dvd
    a[1, 0] -= mooring.stiffness / inertia
    a[1, 1] -= mooring.damping / inertia
    # deck, eq. (12)
    own, carrier = deck.motion()
    a[iz:, iz:] = own
    a[iz:, :2] = carrier
    a_c, b_c = with_contact(a, iv, contact, deck.mass)  # eq. (13)
    e = np.zeros(n)
    e[1] = 1.0 / inertia
    return piecewise(
        (a, np.zeros(n)),
        (a_c, b_c),
        e,
        (iz, 1.0, contact.gap),
        excitation,
        _names(nb) + ["z_deck", "v_deck"],
    )

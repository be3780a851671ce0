"""Rigid bodies in heave, roll and pitch, with LMUs and DSUs at their positions.

Axes: the origin is the hydro database's, on the waterline midships; x to the bow, y to
port, z up. Roll phi is about x and pitch theta about y, right-handed, small angles,
about the origin. A point (x, y) of a body moves vertically by

    w = z + y phi - x theta = J(x, y) . q,   J = [1, y, -x] over (heave, roll, pitch),

so a vertical force f there is the generalised force J^T f. Every LMU and DSU is a
linear law on w and its rate, so the systems stay piecewise linear: the contact mode is
the set of closed LMUs (:class:`~floatover_fmu.models.multicontact.MultiContactSystem`).

Surge, sway and yaw are not modelled: no horizontal force acts on a body, so its centre
of gravity does not move horizontally and the body rotates about horizontal axes through
it. Its rotational inertia is its own about its centre of gravity plus the vertical-lever
terms of that centre's offset in plan (``I_xx + m y_G^2``, ``I_yy + m x_G^2``,
``-m x_G y_G``). Bodies joined rigidly (the one-body system's barge and deck) are one
body, :func:`assembly`: their common centre of gravity stays put, so each part's inertia
counts about it, the parallel-axis terms ``m_i (z_i - z_G)^2`` of the parts' heights
included. Gravity adds ``-m g z_G`` to the roll and pitch restoring of each body (the
buoyancy and waterplane terms are the database's). A subset of the DOFs (``heave`` alone)
drops the others' rows and columns: the locked DOFs.

* :class:`MassBody`: mass, centre of gravity, radii of gyration and product of inertia;
  :func:`assembly`: rigidly joined bodies as one;
* :class:`Leg`: an LMU on a jacket leg, eq. (11) at (x, y); :class:`Support`: a DSU,
  eq. (16) at (x, y), with the damping of eq. (14) shared by stiffness;
* :class:`Hull`: the hydrodynamics (A(inf), buoyancy restoring, the radiation model of
  several inputs and outputs, the viscous roll damping);
* :func:`one_body` and :func:`two_body`: the systems.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.multicontact import MultiContactSystem
from floatover_fmu.models.parameters import DOF_SETS  # noqa: F401 - the systems' DOF sets
from floatover_fmu.models.systems import ParameterError, check_value, piecewise
from floatover_fmu.statespace import StateSpace

_POSITION = {"Heave": "z", "Roll": "phi", "Pitch": "theta"}
_RATE = {"Heave": "v", "Roll": "phi_rate", "Pitch": "theta_rate"}


def point_row(dofs, x, y) -> np.ndarray:
    """J(x, y): the vertical motion of the point (x, y) per unit of each DOF."""
    value = {"Heave": 1.0, "Roll": float(y), "Pitch": -float(x)}
    return np.array([value[d] for d in dofs])


def state_names(dofs, suffix="") -> list:
    return [_POSITION[d] + suffix for d in dofs] + [_RATE[d] + suffix for d in dofs]


@dataclass(frozen=True)
class MassBody:
    """A rigid mass: ``mass`` [kg], centre of gravity ``cog`` (x, y, z) [m], radii of
    gyration about it, ``r_roll`` (about x) and ``r_pitch`` (about y) [m], and the product
    of inertia about it ``product_xy`` = integral of (x - x_G)(y - y_G) dm [kg m^2] (0 for a
    body symmetric about either vertical plane through its centre of gravity)."""

    mass: float
    cog: tuple = (0.0, 0.0, 0.0)
    r_roll: float = 0.0
    r_pitch: float = 0.0
    product_xy: float = 0.0

    def __post_init__(self):
        check_value("mass", self.mass, positive=True)
        for name, value in zip(("x_cog", "y_cog", "z_cog"), self.cog, strict=True):
            check_value(name, value)
        check_value("r_roll", self.r_roll, nonnegative=True)
        check_value("r_pitch", self.r_pitch, nonnegative=True)
        check_value("product_xy", self.product_xy)

    def mass_matrix(self, dofs) -> np.ndarray:
        """The mass matrix over ``dofs`` for heave at the origin's vertical and rotations
        about horizontal axes through the centre of gravity [kg, kg m, kg m^2]."""
        m, (x, y, _) = self.mass, self.cog
        full = np.array(
            [
                [m, m * y, -m * x],
                [m * y, m * (self.r_roll**2 + y * y), -m * x * y - self.product_xy],
                [-m * x, -m * x * y - self.product_xy, m * (self.r_pitch**2 + x * x)],
            ]
        )
        return _select(full, dofs)

    def gravity_stiffness(self, dofs, g) -> np.ndarray:
        """``-m g z_G`` on roll and pitch: the weight's moment when the body rotates."""
        w = -self.mass * g * self.cog[2]
        return _select(np.diag([0.0, w, w]), dofs)


def assembly(bodies) -> MassBody:
    """Rigidly joined ``bodies`` as one MassBody: the total mass, the common centre of
    gravity r_G, and the radii of gyration and product of inertia about r_G by the parallel
    axis theorem,

        m r_roll^2  = sum_i m_i (r_roll,i^2 + (y_i - y_G)^2 + (z_i - z_G)^2),
        m r_pitch^2 = sum_i m_i (r_pitch,i^2 + (x_i - x_G)^2 + (z_i - z_G)^2),
        product_xy  = sum_i (P_i + m_i (x_i - x_G)(y_i - y_G)).

    With surge and sway free and no horizontal force, r_G does not move horizontally: the
    assembly rolls and pitches about horizontal axes through it, and the parts' heights
    above or below it count (the deck 27 m above the barge for the shipped system). One
    body is returned as it is."""
    bodies = [bodies] if isinstance(bodies, MassBody) else list(bodies)
    if len(bodies) == 1:
        return bodies[0]
    m = sum(b.mass for b in bodies)
    cog = np.sum([b.mass * np.asarray(b.cog, float) for b in bodies], axis=0) / m
    d = [np.asarray(b.cog, float) - cog for b in bodies]
    i_roll = sum(
        b.mass * (b.r_roll**2 + r[1] ** 2 + r[2] ** 2) for b, r in zip(bodies, d, strict=True)
    )
    i_pitch = sum(
        b.mass * (b.r_pitch**2 + r[0] ** 2 + r[2] ** 2) for b, r in zip(bodies, d, strict=True)
    )
    product = sum(b.product_xy + b.mass * r[0] * r[1] for b, r in zip(bodies, d, strict=True))
    return MassBody(
        float(m),
        tuple(float(c) for c in cog),
        float(np.sqrt(i_roll / m)),
        float(np.sqrt(i_pitch / m)),
        float(product),
    )


def _select(full, dofs):
    idx = [("Heave", "Roll", "Pitch").index(d) for d in dofs]
    return full[np.ix_(idx, idx)]


def closed(g, rate):
    """The LMU's contact rule on its gap ``g = w + gap`` [m] and the gap's rate [m/s]:
    closed while ``g < 0``, or at 0 while closing (arrays or floats)."""
    return (g < 0) | ((g == 0) & (rate < 0))


@dataclass(frozen=True)
class Leg:
    """An LMU at (x, y) [m] on a jacket leg: closed while ``w + gap < 0``, then the force
    on the body is ``-k (w + gap) - b w'`` (eq. 11 at the leg)."""

    name: str
    x: float
    y: float
    gap: float
    k_lmu: float
    b_lmu: float = 0.0
    #: the leg whose force-deflection curve this is a segment of (a spring closing at a
    #: breakpoint of the curve: its k and b are the changes of slope and damping there,
    #: and may be negative), or None
    of: str | None = None

    def __post_init__(self):
        for name in ("x", "y"):
            check_value(f"{self.name}.{name}", getattr(self, name))
        check_value(f"{self.name}.gap", self.gap, nonnegative=True)
        increment = self.of is not None
        check_value(f"{self.name}.k_lmu", self.k_lmu, nonnegative=not increment)
        check_value(f"{self.name}.b_lmu", self.b_lmu, nonnegative=not increment)

    def closed(self, w, rate):
        """Whether the LMU is closed at the leg's vertical motion ``w`` [m] and rate [m/s]
        (:func:`closed` of its gap ``w + gap``; arrays or floats)."""
        return closed(w + self.gap, rate)

    def force(self, w, rate):
        """Eq. (11) at the leg while closed: ``-k (w + gap) - b w'`` [N] (upwards on the
        body above it)."""
        return -self.k_lmu * (w + self.gap) - self.b_lmu * rate

    def penetration(self, w):
        """The depth below the LMU's top [m] (positive while closed)."""
        return -(w + self.gap)

    def contact_force(self, w, rate) -> float:
        """The force at one state [N]: :meth:`force` while :meth:`closed`, else 0."""
        g = w + self.gap
        if closed(g, rate):
            return float(-self.k_lmu * g - self.b_lmu * rate)
        return 0.0


@dataclass(frozen=True)
class Support:
    """A DSU at (x, y) [m]: the force on the deck ``-k (w_D - w_B) - b (w_D' - w_B')``, with
    ``b = 2 mu k sqrt(M_D / K)`` (K the DSUs' total stiffness): eq. (14) shared among the
    DSUs by stiffness, so that the DSUs together give eq. (14)'s damping in heave."""

    name: str
    x: float
    y: float
    k_dsu: float
    damping_ratio: float

    def __post_init__(self):
        for name in ("x", "y"):
            check_value(f"{self.name}.{name}", getattr(self, name))
        check_value(f"{self.name}.k_dsu", self.k_dsu, positive=True)
        check_value(f"{self.name}.dsu_damping_ratio", self.damping_ratio, nonnegative=True)


def support_damping(supports, deck_mass) -> np.ndarray:
    """Each DSU's damping [N s/m]: eq. (14), ``B_DSU = 2 mu M_D sqrt(K_DSU / M_D)``, for one
    DSU; shared by stiffness among several."""
    total = sum(s.k_dsu for s in supports)
    return np.array([2 * s.damping_ratio * s.k_dsu * np.sqrt(deck_mass / total) for s in supports])


@dataclass(frozen=True)
class Hull:
    """The floating hull's hydrodynamics in ``dofs``: A(inf), the buoyancy and waterplane
    restoring (gravity excluded), the radiation model (velocities in, convolution forces
    out) and a linear viscous damping matrix."""

    dofs: tuple
    added_mass_inf: np.ndarray
    buoyancy: np.ndarray
    radiation: StateSpace
    viscous: np.ndarray

    @property
    def n(self) -> int:
        return len(self.dofs)


def natural_frequency(stiffness, inertia, added_mass_at, *, start):
    """omega with ``stiffness = omega^2 (inertia + A(omega))`` [rad/s] (fixed point from
    ``start``); None when the restoring is not positive."""
    if stiffness <= 0:
        return None
    w = start
    for _ in range(100):
        new = np.sqrt(stiffness / (inertia + added_mass_at(w)))
        if abs(new - w) < 1e-12 * new:
            return float(new)
        w = new
    return float(w)


def roll_damping(ratio, stiffness, inertia, added_mass_at) -> float:
    """``2 zeta omega_n (I44 + A44(omega_n))`` [N m s/rad], omega_n the roll natural
    frequency (0 when roll has no positive restoring)."""
    w = natural_frequency(
        stiffness, inertia, added_mass_at, start=np.sqrt(max(stiffness, 0) / inertia)
    )
    return 0.0 if w is None else float(2 * ratio * w * (inertia + added_mass_at(w)))


def _excitation_columns(excitation: WaveExcitation, inv_mass, n_dofs):
    """(n_dofs, k) rows of the generalised accelerations from the forcing states."""
    coef = np.array([excitation.coefficients(d) for d in range(n_dofs)])  # (n_dofs, k)
    return inv_mass @ coef


def _contact_terms(legs, mask, dofs):
    n = len(dofs)
    k_s, b_s, f_s = np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
    for i, leg in enumerate(legs):
        if mask >> i & 1:
            j = point_row(dofs, leg.x, leg.y)
            k_s += leg.k_lmu * np.outer(j, j)
            b_s += leg.b_lmu * np.outer(j, j)
            f_s -= leg.k_lmu * leg.gap * j
    return k_s, b_s, f_s


def _hull_block(width, hull, inv, stiffness, dampings, forcing, excitation):
    """An augmented generator of ``width`` with the hull's Cummins equation in its first
    states ``[q, q', xi]``: ``q'' = -inv (stiffness q + (D + sum dampings) q' + C xi) +
    forcing``, ``xi' = A xi + B q'``, and the wave's forcing states at the end."""
    n, r = hull.n, hull.radiation.order
    q, qd, xi = slice(0, n), slice(n, 2 * n), slice(2 * n, 2 * n + r)
    rad, k = hull.radiation, excitation.n_states
    m = np.zeros((width, width))
    m[q, qd] = np.eye(n)
    m[qd, q] = -inv @ stiffness
    m[qd, qd] = -inv @ sum(dampings, rad.D)
    m[qd, xi] = -inv @ rad.C
    m[xi, qd] = rad.B
    m[xi, xi] = rad.A
    m[qd, width - k :] = forcing
    m[width - k :, width - k :] = excitation.generator()
    return m


def _gap_rows(legs, dofs, positions, width):
    """Each leg's gap ``J_i q + gap_i`` as a row over the augmented state of ``width``
    (the last state the constant 1), ``q`` the body's ``positions`` (a slice)."""
    gaps = np.zeros((len(legs), width))
    for i, leg in enumerate(legs):
        gaps[i, positions] = point_row(dofs, leg.x, leg.y)
        gaps[i, -1] = leg.gap
    return gaps


def _check_excitation(excitation, n):
    if excitation.X.shape[1] != n:
        raise ParameterError(
            f"the wave excitation has {excitation.X.shape[1]} DOF(s); the system has {n}"
        )


@dataclass(frozen=True)
class Model:
    """A system's equations before the solver is chosen: ``generator(mask)`` the augmented
    generator of the contact set ``mask`` (bit i: leg i closed), ``gaps`` the legs' gap
    rows, the physical state's ``names``, the ``layout``, where the heave wave force
    enters (``e_force``) and where external generalised forces enter (``force_input``,
    None for the two-body system)."""

    generator: object
    gaps: np.ndarray
    names: list
    layout: Layout
    e_force: np.ndarray
    force_input: np.ndarray | None = None


def solver(model: Model, excitation: WaveExcitation, *, superposed=None):
    """The exact solver of a model: two modes (free and closed: a
    :class:`~floatover_fmu.models.piecewise.PiecewiseLinearSystem`, or a
    :class:`~floatover_fmu.models.piecewise.SuperposedSystem` for many wave components,
    :func:`~floatover_fmu.models.systems.piecewise`) when heave alone meets at most one
    LMU (the paper's systems); else a mode per contact set
    (:class:`~floatover_fmu.models.multicontact.MultiContactSystem`). The system carries
    its ``layout`` and ``e_force``. ``superposed`` forces the two-mode form (default: by
    the number of wave components)."""
    lay = model.layout
    if lay.dofs == ("Heave",) and len(lay.legs) <= 1:
        n = len(model.names)
        free = model.generator(0)
        modes = [(free[:n, :n], free[:n, -1])]
        if lay.legs:
            closed = model.generator(1)
            modes.append((closed[:n, :n], closed[:n, -1]))
            gap = (lay.impact, 1.0, lay.legs[0].gap)
        else:  # a free decay: g = 1 > 0, never closed
            modes.append(modes[0])
            gap = (0, 0.0, 1.0)
        system = piecewise(
            modes[0], modes[1], model.e_force, gap, excitation, model.names, superposed=superposed
        )
    else:
        names = [leg.name for leg in lay.legs]
        system = MultiContactSystem(model.generator, model.gaps, excitation, model.names, names)
    system.layout = lay
    system.e_force = model.e_force
    if model.force_input is not None:
        system.force_input = model.force_input
    return system


def one_body(hull: Hull, bodies, legs, excitation: WaveExcitation, *, g=9.81, lumped=False):
    """Barge and deck (``bodies``, one MassBody or several) as one rigid body in the hull's
    DOFs (:func:`assembly`), with an LMU per leg, solved exactly (:func:`solver`).
    ``lumped``: the paper's system (heave, one LMU at the reference point), recorded
    without per-leg columns."""
    return solver(one_body_model(hull, bodies, legs, excitation, g=g, lumped=lumped), excitation)


def one_body_model(hull: Hull, bodies, legs, excitation: WaveExcitation, *, g=9.81, lumped=False):
    """:func:`one_body`'s :class:`Model`. State ``[q, q', xi]``; leg i is closed while
    ``J_i q + gap_i < 0``."""
    dofs, n, rad = hull.dofs, hull.n, hull.radiation
    _check_excitation(excitation, n)
    body = assembly(bodies)
    r, k = rad.order, excitation.n_states
    size = 2 * n + r
    inertia = body.mass_matrix(dofs) + hull.added_mass_inf
    inv = np.linalg.inv(inertia)
    stiffness = hull.buoyancy + body.gravity_stiffness(dofs, g)
    forcing = _excitation_columns(excitation, inv, n)
    q, qd = slice(0, n), slice(n, 2 * n)

    @functools.cache
    def generator(mask):
        k_s, b_s, f_s = _contact_terms(legs, mask, dofs)
        m = _hull_block(
            size + k, hull, inv, stiffness + k_s, (hull.viscous, b_s), forcing, excitation
        )
        m[qd, -1] += inv @ f_s
        m.setflags(write=False)
        return m

    gaps = _gap_rows(legs, dofs, q, size + k)
    names = state_names(dofs) + [f"xi{i}" for i in range(r)]
    return Model(
        generator,
        gaps,
        names,
        Layout(dofs, tuple(legs), (), impact=0, deck=None, lumped=lumped),
        np.r_[np.zeros(n), inv[:, 0], np.zeros(r)],
        # where external generalised forces (heave force, roll and pitch moments) enter
        np.vstack([np.zeros((n, n)), inv, np.zeros((r, n))]),
    )


def two_body(
    hull: Hull,
    barge: MassBody,
    deck: MassBody,
    supports,
    legs,
    excitation: WaveExcitation,
    *,
    k_mooring=0.0,
    c_mooring=0.0,
    g=9.81,
    lumped=False,
):
    """The deck as a second rigid body on the DSUs, the LMUs on the deck, solved exactly
    (:func:`solver`); a linear heave mooring ``-k z - c v`` on the barge.

    State ``[q, q', xi, q_D, q_D']``; leg i is closed while ``J_i q_D + gap_i < 0``.
    ``lumped``: the paper's system (heave, one DSU and one LMU at the reference point),
    recorded without per-leg and per-DSU columns."""
    dofs, n, rad = hull.dofs, hull.n, hull.radiation
    _check_excitation(excitation, n)
    if not supports:
        raise ParameterError("the two-body system needs at least one DSU")
    r, k = rad.order, excitation.n_states
    nb = 2 * n + r
    size = nb + 2 * n
    inertia_b = barge.mass_matrix(dofs) + hull.added_mass_inf
    inv_b = np.linalg.inv(inertia_b)
    inv_d = np.linalg.inv(deck.mass_matrix(dofs))
    k_b = hull.buoyancy + barge.gravity_stiffness(dofs, g)
    k_b[0, 0] += k_mooring
    c_b = hull.viscous.copy()
    c_b[0, 0] += c_mooring
    k_d = deck.gravity_stiffness(dofs, g)
    b_j = support_damping(supports, deck.mass)
    k_dsu, b_dsu = np.zeros((n, n)), np.zeros((n, n))
    for s, b in zip(supports, b_j, strict=True):
        j = point_row(dofs, s.x, s.y)
        k_dsu += s.k_dsu * np.outer(j, j)
        b_dsu += b * np.outer(j, j)
    forcing = _excitation_columns(excitation, inv_b, n)
    q, qd = slice(0, n), slice(n, 2 * n)
    qD, qdD = slice(nb, nb + n), slice(nb + n, size)

    @functools.cache
    def generator(mask):
        k_s, b_s, f_s = _contact_terms(legs, mask, dofs)
        m = _hull_block(size + k, hull, inv_b, k_b + k_dsu, (c_b, b_dsu), forcing, excitation)
        m[qd, qD] = inv_b @ k_dsu
        m[qd, qdD] = inv_b @ b_dsu
        m[qD, qdD] = np.eye(n)
        m[qdD, qD] = -inv_d @ (k_d + k_dsu + k_s)
        m[qdD, qdD] = -inv_d @ (b_dsu + b_s)
        m[qdD, q] = inv_d @ k_dsu
        m[qdD, qd] = inv_d @ b_dsu
        m[qdD, -1] += inv_d @ f_s
        m.setflags(write=False)
        return m

    gaps = _gap_rows(legs, dofs, qD, size + k)
    names = state_names(dofs) + [f"xi{i}" for i in range(r)] + state_names(dofs, "_deck")
    model = Model(
        generator,
        gaps,
        names,
        Layout(dofs, tuple(legs), tuple(supports), impact=nb, deck=(nb, b_j), lumped=lumped),
        np.r_[np.zeros(n), inv_b[:, 0], np.zeros(r + 2 * n)],
    )
    return solver(model, excitation)


@dataclass(frozen=True)
class Layout:
    """Where a system's legs and DSUs act: ``impact`` is the index of the first position
    of the body the LMUs act on; ``deck`` is ``(index of q_D, DSU dampings)`` or None."""

    dofs: tuple
    legs: tuple
    supports: tuple
    impact: int
    deck: tuple | None
    #: the paper's lumped system: one LMU (and one DSU) at the reference point, recorded
    #: as totals only
    lumped: bool = False

    def leg_motion(self, x, i):
        """Vertical position and rate of leg i's point [m, m/s] from states ``x`` (..., n)."""
        n = len(self.dofs)
        j = point_row(self.dofs, self.legs[i].x, self.legs[i].y)
        return x[..., self.impact : self.impact + n] @ j, x[
            ..., self.impact + n : self.impact + 2 * n
        ] @ j

    def leg_rows(self, n_states, i):
        """Leg i's force and penetration as ``row . x + offset`` over the physical state."""
        n, leg = len(self.dofs), self.legs[i]
        j = point_row(self.dofs, leg.x, leg.y)
        force, depth = np.zeros(n_states), np.zeros(n_states)
        depth[self.impact : self.impact + n] = -j
        force[self.impact : self.impact + n] = -leg.k_lmu * j
        force[self.impact + n : self.impact + 2 * n] = -leg.b_lmu * j
        return np.vstack([force, depth]), np.array([-leg.k_lmu * leg.gap, -leg.gap])

    def dsu_forces(self, x):
        """Each DSU's force on the barge [N] (upwards positive: eq. 16's sign), (..., M)."""
        n = len(self.dofs)
        nb, b_j = self.deck
        out = []
        for s, b in zip(self.supports, b_j, strict=True):
            j = point_row(self.dofs, s.x, s.y)
            rel = (x[..., nb : nb + n] - x[..., :n]) @ j
            rel_rate = (x[..., nb + n : nb + 2 * n] - x[..., n : 2 * n]) @ j
            out.append(s.k_dsu * rel + b * rel_rate)
        return np.stack(out, axis=-1)

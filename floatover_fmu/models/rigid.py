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
from typing import NamedTuple

import numpy as np

from floatover_fmu.models.excitation import WaveExcitation
from floatover_fmu.models.multicontact import MultiContactSystem
from floatover_fmu.models.parameters import DOF_SETS  # noqa: F401 - the systems' DOF sets
from floatover_fmu.models.superposed import SuperposedContactSystem
from floatover_fmu.models.systems import ParameterError, check_value, piecewise
from floatover_fmu.statespace import StateSpace


class DofVariables(NamedTuple):
    """A DOF's names: its position and rate (the models' state names, and the units'
    motion variables), its generalised force, their SI units and meanings."""

    position: str
    rate: str
    force: str
    unit: str  # the position's (its rate's is per second)
    force_unit: str
    meaning: str
    rate_meaning: str
    force_meaning: str


#: every DOF's names, in the models' DOF order: the one table the models' states, the
#: records and every FMU unit's motion and force variables are named from
DOF_VARIABLES = {
    "Heave": DofVariables(
        "z", "v", "F_heave", "m", "N", "heave, positive up", "heave velocity", "heave force"
    ),
    "Roll": DofVariables(
        "phi",
        "phi_rate",
        "M_roll",
        "rad",
        "N m",
        "roll about x, right-handed (port up)",
        "roll rate",
        "roll moment about x",
    ),
    "Pitch": DofVariables(
        "theta",
        "theta_rate",
        "M_pitch",
        "rad",
        "N m",
        "pitch about y, right-handed (bow down)",
        "pitch rate",
        "pitch moment about y",
    ),
    "Surge": DofVariables(
        "surge",
        "surge_rate",
        "F_surge",
        "m",
        "N",
        "surge, to the bow",
        "surge velocity",
        "surge force",
    ),
    "Sway": DofVariables(
        "sway", "sway_rate", "F_sway", "m", "N", "sway, to port", "sway velocity", "sway force"
    ),
    "Yaw": DofVariables(
        "psi",
        "psi_rate",
        "M_yaw",
        "rad",
        "N m",
        "yaw about z, right-handed (bow to port)",
        "yaw rate",
        "yaw moment about z",
    ),
}
_POSITION = {d: v.position for d, v in DOF_VARIABLES.items()}
_RATE = {d: v.rate for d, v in DOF_VARIABLES.items()}
#: the six DOFs in the models' order: heave, roll and pitch first (the three-DOF model's
#: states are a prefix), then surge, sway and yaw
SIX = DOF_SETS["six_dof"]
_HRP = ("Heave", "Roll", "Pitch")


def added_dofs() -> list[tuple[str, ...]]:
    """The DOFs each DOF set adds to the one before it, in ``DOF_SETS``' order (heave;
    roll and pitch; surge, sway and yaw): the blocks in which the units register their
    variables, so that a smaller set's keep their value references."""
    out, seen = [], ()
    for dofs in DOF_SETS.values():
        out.append(tuple(d for d in dofs if d not in seen))
        seen = dofs
    return out


def motion_units(dofs) -> list[str]:
    """The SI units of :func:`state_names`."""
    units = [DOF_VARIABLES[d].unit for d in dofs]
    return units + [u + "/s" for u in units]


def motion_meanings(dofs) -> list[str]:
    """What each of :func:`state_names` is, with its unit (``roll rate [rad/s]``)."""
    v = [DOF_VARIABLES[d] for d in dofs]
    return [f"{x.meaning} [{x.unit}]" for x in v] + [f"{x.rate_meaning} [{x.unit}/s]" for x in v]


def force_names(dofs) -> list[str]:
    """The generalised force's names over ``dofs`` (``F_heave``, ``M_roll``, ...)."""
    return [DOF_VARIABLES[d].force for d in dofs]


def point_row(dofs, x, y) -> np.ndarray:
    """J(x, y): the vertical motion of the point (x, y) per unit of each DOF."""
    value = {"Heave": 1.0, "Roll": float(y), "Pitch": -float(x)}
    return np.array([value.get(d, 0.0) for d in dofs])


def point_rows(dofs, x, y, z) -> np.ndarray:
    """(3, n): the motion along x, y and z of the point (x, y, z) per unit of each DOF, the
    small-angle rigid motion ``u = t + (phi, theta, psi) x r``:

        u_x = surge + z theta - y psi,  u_y = sway - z phi + x psi,  u_z = heave + y phi - x theta.
    """
    x, y, z = float(x), float(y), float(z)
    rows = (
        {"Surge": 1.0, "Pitch": z, "Yaw": -y},
        {"Sway": 1.0, "Roll": -z, "Yaw": x},
        {"Heave": 1.0, "Roll": y, "Pitch": -x},
    )
    return np.array([[r.get(d, 0.0) for d in dofs] for r in rows])


def is_six(dofs) -> bool:
    """Whether ``dofs`` hold the horizontal motions (surge, sway and yaw)."""
    return "Surge" in dofs


def state_names(dofs, suffix="") -> list:
    return [_POSITION[d] + suffix for d in dofs] + [_RATE[d] + suffix for d in dofs]


@dataclass(frozen=True)
class MassBody:
    """A rigid mass: ``mass`` [kg], centre of gravity ``cog`` (x, y, z) [m], radii of
    gyration about it, ``r_roll`` (about x), ``r_pitch`` (about y) and ``r_yaw`` (about z;
    None: ``sqrt(r_roll^2 + r_pitch^2)``, a flat plate's) [m], and the product of inertia
    about it ``product_xy`` = integral of (x - x_G)(y - y_G) dm [kg m^2] (0 for a body
    symmetric about either vertical plane through its centre of gravity; the products with
    z are taken as 0)."""

    mass: float
    cog: tuple = (0.0, 0.0, 0.0)
    r_roll: float = 0.0
    r_pitch: float = 0.0
    product_xy: float = 0.0
    r_yaw: float | None = None

    def __post_init__(self):
        check_value("mass", self.mass, positive=True)
        for name, value in zip(("x_cog", "y_cog", "z_cog"), self.cog, strict=True):
            check_value(name, value)
        check_value("r_roll", self.r_roll, nonnegative=True)
        check_value("r_pitch", self.r_pitch, nonnegative=True)
        check_value("product_xy", self.product_xy)
        if self.r_yaw is not None:
            check_value("r_yaw", self.r_yaw, nonnegative=True)

    @property
    def yaw_radius(self) -> float:
        """``r_yaw``, or ``sqrt(r_roll^2 + r_pitch^2)`` when not given [m]."""
        if self.r_yaw is not None:
            return float(self.r_yaw)
        return float(np.hypot(self.r_roll, self.r_pitch))

    def inertia_about_origin(self) -> np.ndarray:
        """The rotational inertia tensor about the origin (3, 3) [kg m^2]: the body's own
        about its centre of gravity plus ``m (|r_G|^2 I - r_G r_G^T)``."""
        m, r = self.mass, np.asarray(self.cog, float)
        own = np.array(
            [
                [m * self.r_roll**2, -self.product_xy, 0.0],
                [-self.product_xy, m * self.r_pitch**2, 0.0],
                [0.0, 0.0, m * self.yaw_radius**2],
            ]
        )
        return own + m * (r @ r * np.eye(3) - np.outer(r, r))

    def rigid_matrix(self) -> np.ndarray:
        """The six-DOF mass matrix about the origin over :data:`SIX` [kg, kg m, kg m^2]:
        ``[[m I, -m S(r_G)], [m S(r_G), I_O]]`` in (surge, sway, heave, roll, pitch, yaw),
        ``S(r) a = r x a``, reordered."""
        m, (x, y, z) = self.mass, self.cog
        skew = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        full = np.block([[m * np.eye(3), -m * skew], [m * skew, self.inertia_about_origin()]])
        order = [("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw").index(d) for d in SIX]
        return full[np.ix_(order, order)]

    def mass_matrix(self, dofs) -> np.ndarray:
        """The mass matrix over ``dofs`` [kg, kg m, kg m^2]. In six DOFs, :meth:`rigid_matrix`.
        In heave, roll and pitch (or heave alone), heave at the origin's vertical and the
        rotations about horizontal axes through the centre of gravity: the six-DOF matrix
        with surge and sway free of force (their rows eliminated, the Schur complement, which
        takes ``m z_G^2`` off the roll and pitch inertia) and yaw locked."""
        if is_six(dofs):
            return _select_six(self.rigid_matrix(), dofs)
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
        """``-m g z_G`` on roll and pitch: the weight's moment when the body rotates; in six
        DOFs also ``m g x_G`` (roll from yaw) and ``m g y_G`` (pitch from yaw), the weight's
        moment when the body yaws (the buoyancy's share is the database's)."""
        m, (x, y, z) = self.mass, self.cog
        w = -m * g * z
        if is_six(dofs):
            k = np.zeros((6, 6))
            k[1, 1] = k[2, 2] = w
            k[1, 5] = m * g * x
            k[2, 5] = m * g * y
            return _select_six(k, dofs)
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
    i_yaw = sum(
        b.mass * (b.yaw_radius**2 + r[0] ** 2 + r[1] ** 2) for b, r in zip(bodies, d, strict=True)
    )
    return MassBody(
        float(m),
        tuple(float(c) for c in cog),
        float(np.sqrt(i_roll / m)),
        float(np.sqrt(i_pitch / m)),
        float(product),
        float(np.sqrt(i_yaw / m)),
    )


def _select(full, dofs):
    idx = [_HRP.index(d) for d in dofs]
    return full[np.ix_(idx, idx)]


def _select_six(full, dofs):
    idx = [SIX.index(d) for d in dofs]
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
    #: six DOFs: the cone's height [m] (its horizontal motion counts the rotations), and the
    #: horizontal stiffness [N/m] per axis with its clearance [m] (:func:`cone_stops`)
    z: float = 0.0
    k_x: float = 0.0
    k_y: float = 0.0
    clearance_x: float = 0.0
    clearance_y: float = 0.0
    #: the receptacle's funnel above the LMU: the horizontal clearance grows by this much
    #: per metre of the leg's vertical gap [-] (1: faces at 45 deg)
    cone_slope: float = 1.0

    requires = None  # a vertical contact needs no other to act

    def __post_init__(self):
        for name in ("x", "y", "z"):
            check_value(f"{self.name}.{name}", getattr(self, name))
        check_value(f"{self.name}.gap", self.gap, nonnegative=True)
        increment = self.of is not None
        check_value(f"{self.name}.k_lmu", self.k_lmu, nonnegative=not increment)
        check_value(f"{self.name}.b_lmu", self.b_lmu, nonnegative=not increment)
        for name in ("k_x", "k_y", "clearance_x", "clearance_y", "cone_slope"):
            check_value(f"{self.name}.{name}", getattr(self, name), nonnegative=True)

    @property
    def stiffness(self) -> float:
        return self.k_lmu

    @property
    def damping(self) -> float:
        return self.b_lmu

    def row(self, dofs) -> np.ndarray:
        """The gap's row over ``dofs``: the vertical motion of the leg's point."""
        return point_row(dofs, self.x, self.y)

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
class ConeStop:
    """One side of a leg's horizontal LMU stiffness, a square cone in its receptacle: the
    cone, at (x, y, z) on the body, meets the receptacle's side once it has moved the
    clearance from the leg's axis along ``axis`` (0: x, 1: y) in ``direction`` (+1 or
    -1); then the force on the body is ``-k g`` along its row, g the gap (negative).

    The clearance is ``clearance`` [m] while the leg's vertical contact is closed (the
    cone in the receptacle's sleeve: the ``sleeve`` part, which acts only then), and
    ``clearance + slope h`` above it, h the leg's vertical gap (the receptacle's funnel:
    the ``funnel`` part, which acts only while the leg is open). Both are equal at h = 0,
    so the force is continuous when the leg closes or opens and the cone's potential
    energy is a function of the position (switching a stiffness on at a deflection would
    feed energy into the motion)."""

    name: str
    leg: str
    axis: int
    direction: float
    x: float
    y: float
    z: float
    clearance: float
    k: float
    #: the cone's taper: the clearance grows by ``slope`` per metre the cone stands above
    #: the LMU's closing point (``leg_gap`` its gap at rest)
    slope: float = 0.0
    leg_gap: float = 0.0
    #: the funnel part (acts while the leg is open), else the sleeve (while it is closed)
    funnel: bool = False

    damping = 0.0

    @property
    def requires(self) -> str:
        return self.leg

    @property
    def when_open(self) -> bool:
        return self.funnel

    @property
    def stiffness(self) -> float:
        return self.k

    @property
    def gap(self) -> float:
        return self.clearance + (self.slope * self.leg_gap if self.funnel else 0.0)

    def row(self, dofs) -> np.ndarray:
        """``clearance (+ slope h) - direction u`` less its constant: closed while it is
        below 0."""
        rows = point_rows(dofs, self.x, self.y, self.z)
        row = -self.direction * rows[self.axis]
        return row + self.slope * point_row(dofs, self.x, self.y) if self.funnel else row


def cone_stops(legs) -> tuple:
    """The horizontal LMU stiffness of ``legs`` as :class:`ConeStop` s: per leg and axis
    with a stiffness, each side (``NAME.x+``, ``NAME.x-``, ``NAME.y+``, ``NAME.y-``) as
    its sleeve and its funnel (``NAME.x+^``, ...)."""
    out = []
    for leg in legs:
        if leg.of is not None:
            continue
        for axis, k, c in ((0, leg.k_x, leg.clearance_x), (1, leg.k_y, leg.clearance_y)):
            if k > 0:
                for sign, s in ((1.0, "+"), (-1.0, "-")):
                    name = f"{leg.name}.{'xy'[axis]}{s}"
                    where = (leg.name, axis, sign, leg.x, leg.y, leg.z, c, k, leg.cone_slope)
                    out.append(ConeStop(name, *where, leg.gap))
                    out.append(ConeStop(name + "^", *where, leg.gap, funnel=True))
    return tuple(out)


@dataclass(frozen=True)
class Fender:
    """A sway fender between the hull's side at (x, y, z) and a jacket leg: the leg lies
    outboard of the point (to port for ``y > 0``, to starboard for ``y < 0``) ``gap`` [m]
    away; while the side has moved outboard by more than ``gap``, the force on the hull is
    ``-k_fender d - b_fender d'`` inboard, d the compression [m]. Frictionless: it pushes
    along y only."""

    name: str
    x: float
    y: float
    z: float
    gap: float
    k_fender: float
    b_fender: float = 0.0

    requires = None

    def __post_init__(self):
        for name in ("x", "y", "z"):
            check_value(f"{self.name}.{name}", getattr(self, name))
        if self.y == 0:
            raise ParameterError(
                f"{self.name}.y: 0 m; a fender lies on the hull's port (y > 0) or starboard "
                "(y < 0) side"
            )
        check_value(f"{self.name}.gap", self.gap, nonnegative=True)
        check_value(f"{self.name}.k_fender", self.k_fender, positive=True)
        check_value(f"{self.name}.b_fender", self.b_fender, nonnegative=True)

    @property
    def side(self) -> float:
        return 1.0 if self.y > 0 else -1.0

    @property
    def stiffness(self) -> float:
        return self.k_fender

    @property
    def damping(self) -> float:
        return self.b_fender

    def row(self, dofs) -> np.ndarray:
        """``gap - side u_y`` less the gap: closed while it is below 0."""
        return -self.side * point_rows(dofs, self.x, self.y, self.z)[1]


@dataclass(frozen=True)
class MooringLine:
    """A mooring line from its fairlead at (x, y, z) on the hull towards its anchor at
    ``azimuth`` [deg, from +x towards +y] in the horizontal plane, ``length`` [m] long,
    with axial stiffness ``k`` [N/m] and ``pretension`` [N]. Linear, in the horizontal
    plane: the force on the hull is ``T d - (k d d^T + (T / L) (P - d d^T)) u``, d the
    line's direction, u the fairlead's horizontal motion, P the horizontal projection
    (the pretension turning with the line: the geometric stiffness T / L)."""

    name: str
    x: float
    y: float
    z: float
    azimuth: float
    k: float
    pretension: float
    length: float

    def __post_init__(self):
        for name in ("x", "y", "z", "azimuth"):
            check_value(f"{self.name}.{name}", getattr(self, name))
        check_value(f"{self.name}.k", self.k, nonnegative=True)
        check_value(f"{self.name}.pretension", self.pretension, nonnegative=True)
        check_value(f"{self.name}.length", self.length, positive=True)

    @property
    def direction(self) -> np.ndarray:
        a = np.radians(self.azimuth)
        return np.array([np.cos(a), np.sin(a), 0.0])

    def terms(self, dofs):
        """``(K, f)``: the generalised stiffness (n, n) and constant force (n,) of the line."""
        rows = point_rows(dofs, self.x, self.y, self.z)
        d = self.direction
        plane = np.diag([1.0, 1.0, 0.0])
        k_p = self.k * np.outer(d, d) + self.pretension / self.length * (plane - np.outer(d, d))
        return rows.T @ k_p @ rows, rows.T @ (self.pretension * d)


def mooring_terms(lines, dofs):
    """The lines' generalised stiffness and constant force together (:meth:`MooringLine.terms`)."""
    n = len(dofs)
    k, f = np.zeros((n, n)), np.zeros(n)
    for line in lines:
        k_i, f_i = line.terms(dofs)
        k, f = k + k_i, f + f_i
    return k, f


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


#: a DSU's stiffness in shear (surge and sway of the deck on it), as a fraction of its
#: vertical stiffness: an elastomer pad is about ten times softer in shear than in
#: compression (docs/six_dof.md)
DSU_SHEAR_RATIO = 0.1


def _held_horizontally(k_dsu, b_dsu, supports, b_j, dofs):
    """The DSUs' shear stiffness and damping added in surge and sway at each DSU's point
    (on the plane z = 0 of the origin), :data:`DSU_SHEAR_RATIO` of the vertical ones."""
    k_dsu, b_dsu = k_dsu.copy(), b_dsu.copy()
    for s, b in zip(supports, b_j, strict=True):
        rows = point_rows(dofs, s.x, s.y, 0.0)[:2]
        k_dsu += DSU_SHEAR_RATIO * s.k_dsu * rows.T @ rows
        b_dsu += DSU_SHEAR_RATIO * b * rows.T @ rows
    return k_dsu, b_dsu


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


def acting(contacts, modes) -> np.ndarray:
    """Whether each contact acts in each contact set of ``modes`` (int64 masks), (N, M):
    its bit set, and that of the contact it ``requires`` (a cone stop's leg) set, or
    clear for one that acts ``when_open``."""
    modes = np.asarray(modes, dtype=np.int64)
    closed = np.array([(modes >> i & 1).astype(bool) for i in range(len(contacts))])
    closed = closed.reshape(len(contacts), *modes.shape)
    index = {c.name: i for i, c in enumerate(contacts)}
    out = closed.copy()
    for i, c in enumerate(contacts):
        if c.requires is not None:
            out[i] &= closed[index[c.requires]] != getattr(c, "when_open", False)
    return out


def engaged(contacts, mask) -> list:
    """:func:`acting` for one contact set ``mask``, as a list."""
    return acting(contacts, [mask])[:, 0].tolist()


def _contact_terms(contacts, mask, dofs, only=None):
    """The stiffness, damping and constant force of the contacts acting in ``mask``: each
    ``-k g - b g'`` on its gap ``g = row . q + gap``; ``only`` the indices that act on the
    body (all by default)."""
    n = len(dofs)
    k_s, b_s, f_s = np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
    for i, (c, on) in enumerate(zip(contacts, engaged(contacts, mask), strict=True)):
        if on and (only is None or i in only):
            j = c.row(dofs)
            k_s += c.stiffness * np.outer(j, j)
            b_s += c.damping * np.outer(j, j)
            f_s -= c.stiffness * c.gap * j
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


def _gap_rows(contacts, dofs, positions, width):
    """Each contact's gap ``J_i q + gap_i`` as a row over the augmented state of ``width``
    (the last state the constant 1), ``q`` the positions (a slice, or one per contact) of
    the body it acts on."""
    gaps = np.zeros((len(contacts), width))
    for i, c in enumerate(contacts):
        gaps[i, positions[i] if isinstance(positions, list) else positions] = c.row(dofs)
        gaps[i, -1] = c.gap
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


#: above this many wave components a system of several contacts is solved on its physical
#: states (:class:`~floatover_fmu.models.superposed.SuperposedContactSystem`); up to it
#: the forcing states augment the state
SUPERPOSED_MIN_COMPONENTS = 8


def solver(model: Model, excitation: WaveExcitation, *, superposed=None):
    """The exact solver of a model: two modes (free and closed: a
    :class:`~floatover_fmu.models.piecewise.PiecewiseLinearSystem`, or a
    :class:`~floatover_fmu.models.piecewise.SuperposedSystem` for many wave components,
    :func:`~floatover_fmu.models.systems.piecewise`) when heave alone meets at most one
    LMU (the paper's systems); else a mode per contact set
    (:class:`~floatover_fmu.models.multicontact.MultiContactSystem`, or for many wave
    components :class:`~floatover_fmu.models.superposed.SuperposedContactSystem`). The
    system carries its ``layout`` and ``e_force``. ``superposed`` forces the superposed
    form or the augmented one (default: by the number of wave components)."""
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
        names = [c.name for c in lay.contacts]
        if superposed is None:
            superposed = (
                excitation.n_components > SUPERPOSED_MIN_COMPONENTS
                and getattr(excitation, "ramp_index", None) is None
            )
        kind = SuperposedContactSystem if superposed else MultiContactSystem
        system = kind(model.generator, model.gaps, excitation, model.names, names)
    system.layout = lay
    system.e_force = model.e_force
    if model.force_input is not None:
        system.force_input = model.force_input
    return system


def one_body(
    hull: Hull,
    bodies,
    legs,
    excitation: WaveExcitation,
    *,
    g=9.81,
    lumped=False,
    fenders=(),
    moorings=(),
):
    """Barge and deck (``bodies``, one MassBody or several) as one rigid body in the hull's
    DOFs (:func:`assembly`), with an LMU per leg, solved exactly (:func:`solver`).
    ``lumped``: the paper's system (heave, one LMU at the reference point), recorded
    without per-leg columns. In six DOFs, the legs' horizontal stiffness
    (:func:`cone_stops`), the sway ``fenders`` and the ``moorings`` act too."""
    model = one_body_model(
        hull, bodies, legs, excitation, g=g, lumped=lumped, fenders=fenders, moorings=moorings
    )
    return solver(model, excitation)


def _horizontal(dofs, legs, fenders, moorings):
    """The six-DOF elements: the legs' cone stops, the fenders and the moorings (none
    outside six DOFs, where they would have nothing to act on: ParameterError)."""
    if is_six(dofs):
        return cone_stops(legs), tuple(fenders), tuple(moorings)
    if fenders or moorings:
        raise ParameterError("fenders and moorings act in six DOFs only (dofs=six_dof)")
    return (), (), ()


def check_restoring(stiffness, dofs, what="the system"):
    """ParameterError when ``stiffness`` leaves a DOF without restoring in the free mode
    (surge, sway and yaw have none of their own: moorings give it)."""
    if not is_six(dofs):
        return
    scale = np.abs(np.diag(stiffness)).max()
    weak = [
        d
        for i, d in enumerate(dofs)
        if d in ("Surge", "Sway", "Yaw") and abs(stiffness[i, i]) <= 1e-12 * scale
    ]
    if weak or np.linalg.cond(stiffness) > 1e14:
        named = ", ".join(d.lower() for d in weak) or "a combination of the DOFs"
        raise ParameterError.of(
            "mooring_file",
            f"{what} has no restoring in {named}: in six DOFs the hull needs moorings "
            "(mooring_file) with stiffness along x, y and in yaw",
        )


def one_body_model(
    hull: Hull,
    bodies,
    legs,
    excitation: WaveExcitation,
    *,
    g=9.81,
    lumped=False,
    fenders=(),
    moorings=(),
):
    """:func:`one_body`'s :class:`Model`. State ``[q, q', xi]``; contact i (the legs, then
    in six DOFs their cone stops and the fenders) is closed while ``J_i q + gap_i < 0``."""
    dofs, n, rad = hull.dofs, hull.n, hull.radiation
    _check_excitation(excitation, n)
    stops, fenders, moorings = _horizontal(dofs, legs, fenders, moorings)
    contacts = (*legs, *stops, *fenders)
    body = assembly(bodies)
    r, k = rad.order, excitation.n_states
    size = 2 * n + r
    inertia = body.mass_matrix(dofs) + hull.added_mass_inf
    inv = np.linalg.inv(inertia)
    k_moor, f_moor = mooring_terms(moorings, dofs)
    stiffness = hull.buoyancy + body.gravity_stiffness(dofs, g) + k_moor
    check_restoring(stiffness, dofs)
    forcing = _excitation_columns(excitation, inv, n)
    q, qd = slice(0, n), slice(n, 2 * n)

    @functools.cache
    def generator(mask):
        k_s, b_s, f_s = _contact_terms(contacts, mask, dofs)
        m = _hull_block(
            size + k, hull, inv, stiffness + k_s, (hull.viscous, b_s), forcing, excitation
        )
        m[qd, -1] += inv @ (f_s + f_moor)
        m.setflags(write=False)
        return m

    gaps = _gap_rows(contacts, dofs, q, size + k)
    names = state_names(dofs) + [f"xi{i}" for i in range(r)]
    return Model(
        generator,
        gaps,
        names,
        Layout(
            dofs,
            tuple(legs),
            (),
            impact=0,
            deck=None,
            lumped=lumped,
            stops=stops,
            fenders=fenders,
            moorings=moorings,
        ),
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
    fenders=(),
    moorings=(),
):
    """The deck as a second rigid body on the DSUs, the LMUs on the deck, solved exactly
    (:func:`solver`); a linear heave mooring ``-k z - c v`` on the barge. In six DOFs the
    DSUs hold the deck in surge and sway too, by their pads' shear stiffness
    (:data:`DSU_SHEAR_RATIO` of the vertical one; yaw by the DSUs' spread), the legs' cone
    stops act on the deck, the fenders and the ``moorings`` on the barge.

    State ``[q, q', xi, q_D, q_D']``; leg i is closed while ``J_i q_D + gap_i < 0``.
    ``lumped``: the paper's system (heave, one DSU and one LMU at the reference point),
    recorded without per-leg and per-DSU columns."""
    dofs, n, rad = hull.dofs, hull.n, hull.radiation
    _check_excitation(excitation, n)
    if not supports:
        raise ParameterError("the two-body system needs at least one DSU")
    stops, fenders, moorings = _horizontal(dofs, legs, fenders, moorings)
    contacts = (*legs, *stops, *fenders)
    on_deck = set(range(len(legs) + len(stops)))
    on_barge = set(range(len(legs) + len(stops), len(contacts)))
    r, k = rad.order, excitation.n_states
    nb = 2 * n + r
    size = nb + 2 * n
    inertia_b = barge.mass_matrix(dofs) + hull.added_mass_inf
    inv_b = np.linalg.inv(inertia_b)
    inv_d = np.linalg.inv(deck.mass_matrix(dofs))
    k_moor, f_moor = mooring_terms(moorings, dofs)
    k_b = hull.buoyancy + barge.gravity_stiffness(dofs, g) + k_moor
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
    if is_six(dofs):
        # the deck held on the DSUs in surge, sway and yaw by the pads' shear
        k_dsu, b_dsu = _held_horizontally(k_dsu, b_dsu, supports, b_j, dofs)
    check_restoring(k_b, dofs, "the barge")
    forcing = _excitation_columns(excitation, inv_b, n)
    q, qd = slice(0, n), slice(n, 2 * n)
    qD, qdD = slice(nb, nb + n), slice(nb + n, size)

    @functools.cache
    def generator(mask):
        k_s, b_s, f_s = _contact_terms(contacts, mask, dofs, on_deck)
        k_f, b_f, f_f = _contact_terms(contacts, mask, dofs, on_barge)
        m = _hull_block(
            size + k, hull, inv_b, k_b + k_dsu + k_f, (c_b, b_dsu, b_f), forcing, excitation
        )
        m[qd, -1] += inv_b @ (f_f + f_moor)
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

    gaps = _gap_rows(
        contacts, dofs, [qD if i in on_deck else q for i in range(len(contacts))], size + k
    )
    names = state_names(dofs) + [f"xi{i}" for i in range(r)] + state_names(dofs, "_deck")
    model = Model(
        generator,
        gaps,
        names,
        Layout(
            dofs,
            tuple(legs),
            tuple(supports),
            impact=nb,
            deck=(nb, b_j),
            lumped=lumped,
            stops=stops,
            fenders=fenders,
            moorings=moorings,
        ),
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
    #: six DOFs: the legs' cone stops (on the body the LMUs act on), the sway fenders and
    #: the mooring lines (on the barge); contacts are the legs, the stops, the fenders
    stops: tuple = ()
    fenders: tuple = ()
    moorings: tuple = ()

    @property
    def contacts(self) -> tuple:
        return (*self.legs, *self.stops, *self.fenders)

    def contact_start(self, i) -> int:
        """The index of the first position of the body contact i acts on."""
        return 0 if i >= len(self.legs) + len(self.stops) else self.impact

    def contact_motion(self, x, i):
        """Contact i's gap less its constant, ``row . q``, and its rate from states ``x``."""
        n, c, s = len(self.dofs), self.contacts[i], self.contact_start(i)
        j = c.row(self.dofs)
        return x[..., s : s + n] @ j, x[..., s + n : s + 2 * n] @ j

    def contact_rows(self, n_states, i):
        """Contact i's force (its law's, along its row) and compression, as ``row . x +
        offset`` over the physical state (:meth:`leg_rows` for a leg)."""
        n, c, s = len(self.dofs), self.contacts[i], self.contact_start(i)
        j = c.row(self.dofs)
        force, depth = np.zeros(n_states), np.zeros(n_states)
        depth[s : s + n] = -j
        force[s : s + n] = -c.stiffness * j
        force[s + n : s + 2 * n] = -c.damping * j
        return np.vstack([force, depth]), np.array([-c.stiffness * c.gap, -c.gap])

    def leg_motion(self, x, i):
        """Vertical position and rate of leg i's point [m, m/s] from states ``x`` (..., n)."""
        n = len(self.dofs)
        j = point_row(self.dofs, self.legs[i].x, self.legs[i].y)
        return x[..., self.impact : self.impact + n] @ j, x[
            ..., self.impact + n : self.impact + 2 * n
        ] @ j

    def leg_rows(self, n_states, i):
        """Leg i's force and penetration as ``row . x + offset`` over the physical state
        (the legs are the first contacts: :meth:`contact_rows`)."""
        return self.contact_rows(n_states, i)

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

"""The mating operation in time: hold, lowering by jacks or ballast, load transfer from the
DSUs to the LMUs, separation.

The deck sits on its DSUs on the barge, over the jacket's LMUs, as in
:func:`~floatover_fmu.models.rigid.two_body`, but every DSU is now a unilateral contact
too (it carries compression only: it separates when the deck lifts off it and closes
again when it comes back), and the forces are totals, the deck's weight included:

* the state is measured from the initial static equilibrium: the deck's weight on the
  DSUs, shared as a rigid deck on springs shares it (``P_i = k_i J_i . K^-1 m_D g J_G``,
  ``K = sum k_i J_i J_i^T``), and the barge floating with the deck's weight on it;
* DSU i's gap is ``g_i = J_i (q_D - q_B) - P_i / k_i + s(t)``, closed while ``g_i < 0``
  (:func:`~floatover_fmu.models.rigid.closed`), its force on the deck ``-k_i g_i - b_i
  g_i'`` (the static ``P_i`` at the start) and the opposite on the barge, ``s(t)`` the
  jacks' stroke lowered so far;
* LMU j's gap is ``J_j q_D + gap_j`` and its force ``-k_j g_j - b_j g_j'`` while closed
  (eq. 11 at the leg), from nothing at the start: its total;
* ballast adds water of mass ``m(t)`` to the barge at a point: its weight ``-g m(t)`` there,
  and its mass to the barge's, the water moving with the barge (no momentum flux).

The lowering is a ramp in time: the jacks' stroke ``s = rate (t - t_s)`` or the water's
mass ``m = rate (t - t_s)``. It enters the exact solver as a ramp state with its
closed-form particular solution (:class:`~floatover_fmu.models.excitation.RampedExcitation`),
so every contact mode stays linear and time-invariant and is solved exactly. The
ballast's mass is held constant over intervals of ``Lowering.segment`` (its value at the
interval's middle), each its own set of modes: the only approximation, measured in the
tests against an integration with the mass varying continuously. The hydrodynamic
coefficients stay those of the initial draft.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from floatover_fmu.errors import ParameterError
from floatover_fmu.models.excitation import RampedExcitation, WaveExcitation
from floatover_fmu.models.multicontact import MultiContactSystem
from floatover_fmu.models.piecewise import Trajectory
from floatover_fmu.models.rigid import (
    Hull,
    Leg,
    MassBody,
    _excitation_columns,
    _hull_block,
    assembly,
    point_row,
    state_names,
    support_damping,
)
from floatover_fmu.models.systems import check_value

METHODS = ("jacking", "ballast")


#: the most points a force-deflection curve has
CURVE_POINTS = 8


@dataclass(frozen=True)
class Curve:
    """An LMU elastomer's force-deflection curve: piecewise linear through the origin and
    ``deflection`` [m] (increasing, > 0), ``force`` [N] (slopes >= 0), the last slope
    continued; ``damping`` [N s/m] per segment (the one ending at each point; the last
    continued), or None for the leg's own. The paper's linear LMU is one point."""

    deflection: tuple
    force: tuple
    damping: tuple | None = None
    column: str = "lmu_curve"

    def __post_init__(self):
        d, f = np.asarray(self.deflection, float), np.asarray(self.force, float)
        where = self.column
        if not 1 <= d.size <= CURVE_POINTS or d.shape != f.shape:
            raise ParameterError.of(
                where, f"{d.size} points: expected 1 to {CURVE_POINTS}, a force for each deflection"
            )
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(f))):
            raise ParameterError.of(where, "deflections and forces must be finite")
        if d[0] <= 0 or np.any(np.diff(d) <= 0):
            raise ParameterError.of(
                where,
                f"deflections {d.tolist()} m: expected increasing from above 0 (the curve "
                "starts at the origin)",
            )
        slopes = np.diff(np.r_[0.0, f]) / np.diff(np.r_[0.0, d])
        if np.any(slopes < 0):
            i = int(np.flatnonzero(slopes < 0)[0])
            raise ParameterError.of(
                where,
                f"segment {i + 1} (to {d[i]:g} m, {f[i]:g} N) has a negative slope "
                f"{slopes[i]:.4g} N/m: expected >= 0",
            )
        if self.damping is not None:
            b = np.asarray(self.damping, float)
            if b.shape != d.shape or not np.all(np.isfinite(b)) or np.any(b < 0):
                raise ParameterError.of(
                    where, f"dampings {b.tolist()}: expected one >= 0 per point"
                )

    @property
    def slopes(self) -> np.ndarray:
        d, f = np.r_[0.0, self.deflection], np.r_[0.0, self.force]
        return np.diff(f) / np.diff(d)

    def segments(self, leg: Leg) -> list:
        """The curve at ``leg`` as springs that close one after the other: the first at the
        leg's gap with the first slope, then one at each breakpoint with the change of
        slope (and of damping) there (:class:`~floatover_fmu.models.rigid.Leg` ``of``)."""
        slopes = self.slopes
        damping = (
            np.full(slopes.size, leg.b_lmu)
            if self.damping is None
            else np.asarray(self.damping, float)
        )
        starts = np.r_[0.0, self.deflection[:-1]]
        out = []
        for s, (start, k, b) in enumerate(
            zip(starts, np.diff(np.r_[0.0, slopes]), np.diff(np.r_[0.0, damping]), strict=True)
        ):
            if s and k == 0 and b == 0:
                continue  # a breakpoint that changes nothing
            out.append(
                Leg(
                    leg.name if s == 0 else f"{leg.name}~{s + 1}",
                    leg.x,
                    leg.y,
                    leg.gap + float(start),
                    float(k),
                    float(b),
                    of=leg.name,
                )
            )
        return out

    def force_at(self, penetration, rate=0.0):
        """The curve's force [N] at a penetration [m] and its rate [m/s] (0 when open)."""
        delta = np.asarray(penetration, float)
        d, f = np.r_[0.0, self.deflection], np.r_[0.0, self.force]
        elastic = np.interp(delta, d, f) + np.maximum(delta - d[-1], 0.0) * self.slopes[-1]
        return np.where(delta > 0, elastic, 0.0)


def read_curve(path, column="lmu_curve") -> Curve:
    """A curve from a CSV file ``deflection,force[,damping]`` [m, N, N s/m], one point per
    row; ParameterError naming the file, row and column."""
    import csv
    from pathlib import Path

    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            lines = [r for r in csv.reader(f) if any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ParameterError.of(column, f"{path}: cannot be read as a curve ({exc})") from None
    lines = [r for r in lines if not r[0].lstrip().startswith("#")]
    header = [c.strip() for c in lines[0]] if lines else []
    if header[:2] != ["deflection", "force"] or header[2:] not in ([], ["damping"]):
        raise ParameterError.of(
            column, f"{path}: header {header}: expected deflection,force[,damping] (m, N, N s/m)"
        )
    values = []
    for r, row in enumerate(lines[1:], start=2):
        if len(row) != len(header):
            raise ParameterError.of(
                column, f"{path}, row {r}: {len(row)} cells, expected {len(header)}"
            )
        try:
            values.append([float(c) for c in row])
        except ValueError:
            bad = next(i for i, c in enumerate(row) if not _number(c))
            raise ParameterError.of(
                column, f"{path}, row {r}, column {header[bad]!r}: {row[bad]!r} is not a number"
            ) from None
    if not values:
        raise ParameterError.of(column, f"{path}: no points")
    table = np.array(values)
    try:
        return Curve(
            tuple(table[:, 0]),
            tuple(table[:, 1]),
            tuple(table[:, 2]) if table.shape[1] == 3 else None,
            column,
        )
    except ParameterError as exc:
        raise ParameterError.of(column, f"{path}: {exc.detail}") from None


def _number(text) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def preloads(deck: MassBody, supports, dofs, g=9.81):
    """``(P, J)``: each DSU's share ``P_i = k_i J_i . K^-1 m_D g J_G`` [N] of the deck's
    weight at rest, a rigid deck on springs (``K = sum k_i J_i J_i^T``), and the DSUs' rows
    ``J_i`` (M, n); ParameterError naming ``dsu_file`` when the DSUs cannot carry the deck
    in compression."""
    j = np.array([point_row(dofs, s.x, s.y) for s in supports]).reshape(len(supports), len(dofs))
    stiff = np.array([s.k_dsu for s in supports])
    k = (j.T * stiff) @ j
    weight = deck.mass * g * point_row(dofs, *deck.cog[:2])
    try:
        u = np.linalg.solve(k, weight)
    except np.linalg.LinAlgError:
        raise ParameterError.of(
            "dsu_file", "the DSUs cannot carry the deck: they lie on one line"
        ) from None
    preload = stiff * (j @ u)
    if np.any(preload <= 0):
        bad = [s.name for s, p in zip(supports, preload, strict=True) if p <= 0]
        raise ParameterError.of(
            "dsu_file",
            f"the deck's centre of gravity lies outside its DSUs: {', '.join(bad)} "
            "would carry tension at rest",
        )
    return preload, j


@dataclass(frozen=True)
class Lowering:
    """How the deck comes down. ``method``: ``jacking`` (the DSU tops lower at ``rate``
    [m/s] of stroke) or ``ballast`` (water flows into the barge at ``rate`` [kg/s], at
    ``at`` = (x, y, z) [m]); from ``start`` [s] for ``duration`` [s] (then held).
    ``segment`` [s]: the interval over which the ballast's mass is held constant."""

    method: str
    rate: float
    start: float = 0.0
    duration: float = math.inf
    at: tuple = (0.0, 0.0, 0.0)
    segment: float = 2.0

    def __post_init__(self):
        if self.method not in METHODS:
            raise ParameterError.of(
                "lowering", f"{self.method!r}: expected one of {', '.join(METHODS)}"
            )
        check_value("lowering_rate", self.rate, nonnegative=True)
        check_value("lowering_start", self.start, nonnegative=True)
        if not self.duration > 0:
            raise ParameterError.of("lowering_duration", f"{self.duration!r}: expected > 0")
        check_value("ballast_segment", self.segment, positive=True)

    def amount(self, t):
        """The stroke [m] or the water's mass [kg] lowered by time t [s]."""
        tau = np.clip(np.asarray(t, float) - self.start, 0.0, self.duration)
        return self.rate * tau


@dataclass(frozen=True)
class _Phase:
    """An interval of constant equations: from ``t0`` to ``t1`` [s], the lowering's amount
    ``amount0`` at ``t0`` and its ``rate`` over the interval (0 while holding), the
    ballast mass on board ``added`` [kg]."""

    t0: float
    t1: float
    amount0: float
    rate: float
    added: float


@dataclass
class Mating:
    """The two-body system with unilateral DSUs and LMUs, total loads and a lowering.

    Contacts are numbered legs first, then DSUs (``contact_names``)."""

    hull: Hull
    barge: MassBody
    deck: MassBody
    supports: tuple
    legs: tuple
    wave: WaveExcitation
    lowering: Lowering
    g: float = 9.81
    k_mooring: float = 0.0
    c_mooring: float = 0.0
    preload: np.ndarray = field(init=False)

    def __post_init__(self):
        self.supports, self.legs = tuple(self.supports), tuple(self.legs)
        if not self.supports:
            raise ParameterError("the mating operation needs at least one DSU")
        dofs = self.hull.dofs
        if self.wave.X.shape[1] != len(dofs):
            raise ParameterError(
                f"the wave excitation has {self.wave.X.shape[1]} DOF(s); the system has {len(dofs)}"
            )
        self.preload, j = preloads(self.deck, self.supports, dofs, self.g)
        self._dsu_j, self._dsu_b = j, support_damping(self.supports, self.deck.mass)
        self._leg_j = np.array([point_row(dofs, leg.x, leg.y) for leg in self.legs]).reshape(
            len(self.legs), len(dofs)
        )

    # -- layout of the state ------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.hull.n

    @property
    def dofs(self) -> tuple:
        return self.hull.dofs

    def elements(self) -> list:
        """``(kind, name, x, y, contacts)`` of every LMU (its curve's segments, legs in
        order) and every DSU: the contact indices that make up each element's force."""
        out, index = [], {}
        for c, leg in enumerate(self.legs):
            name = leg.of or leg.name
            if name not in index:
                index[name] = len(out)
                out.append(("lmu", name, leg.x, leg.y, []))
            out[index[name]][4].append(c)
        n_legs = len(self.legs)
        out += [("dsu", s.name, s.x, s.y, [n_legs + i]) for i, s in enumerate(self.supports)]
        return out

    def opens_leg(self, contact) -> bool:
        """Whether a contact is an LMU's first (its gap the leg's): its closing is an
        impact, the later segments' closings are not."""
        if contact >= len(self.legs):
            return False
        leg = self.legs[contact]
        return leg.of is None or leg.name == leg.of

    @property
    def contact_names(self) -> list:
        return [leg.name for leg in self.legs] + [s.name for s in self.supports]

    @property
    def names(self) -> list:
        dofs, r = self.hull.dofs, self.hull.radiation.order
        return state_names(dofs) + [f"xi{i}" for i in range(r)] + state_names(dofs, "_deck")

    @property
    def n_physical(self) -> int:
        return 4 * self.n + self.hull.radiation.order

    def _slices(self):
        n = self.n
        nb = 2 * n + self.hull.radiation.order
        return slice(0, n), slice(n, 2 * n), slice(nb, nb + n), slice(nb + n, nb + 2 * n)

    # -- the phases ---------------------------------------------------------------------
    def phases(self, t0, t_end) -> list:
        """The intervals of constant equations from ``t0`` to ``t_end`` [s]: the hold, the
        lowering (cut into ballast segments), the hold after it."""
        low = self.lowering

        def inside(t):
            return min(max(t, t0), t_end)

        start, stop = inside(low.start), inside(low.start + low.duration)
        cuts = [t0, start]
        if low.method == "ballast" and low.rate > 0:
            cuts += [float(t) for t in np.arange(start + low.segment, stop, low.segment)]
        cuts += [stop, t_end]
        out = []
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            if b - a <= 1e-9 * max(1.0, abs(b)):
                continue
            lowering = start <= a < stop
            rate = low.rate if lowering else 0.0
            added = 0.0
            if low.method == "ballast":
                added = float(low.amount(0.5 * (a + b) if lowering else a))
            out.append(_Phase(a, b, float(low.amount(a)), rate, added))
        return out

    # -- the equations of one phase -----------------------------------------------------
    def excitation(self, phase):
        if phase.rate:
            return RampedExcitation(self.wave, phase.t0)
        return self.wave

    def gap_rows(self, phase) -> np.ndarray:
        """Every contact's gap over the phase's augmented state (legs, then DSUs)."""
        exc = self.excitation(phase)
        width = self.n_physical + exc.n_states
        q, _, q_d, _ = self._slices()
        rows = np.zeros((len(self.legs) + len(self.supports), width))
        for i, leg in enumerate(self.legs):
            rows[i, q_d] = self._leg_j[i]
            rows[i, -1] = leg.gap
        jack = self.lowering.method == "jacking"
        for i, s in enumerate(self.supports):
            row = rows[len(self.legs) + i]
            row[q_d], row[q] = self._dsu_j[i], -self._dsu_j[i]
            row[-1] = -self.preload[i] / s.k_dsu + (phase.amount0 if jack else 0.0)
            if jack and phase.rate:
                row[self.n_physical + exc.ramp_index] = phase.rate
        return rows

    def rate_rows(self, phase) -> np.ndarray:
        """Every contact's gap rate over the augmented state."""
        exc = self.excitation(phase)
        width = self.n_physical + exc.n_states
        _, qd, _, qd_d = self._slices()
        rows = np.zeros((len(self.legs) + len(self.supports), width))
        for i in range(len(self.legs)):
            rows[i, qd_d] = self._leg_j[i]
        jack = self.lowering.method == "jacking"
        for i in range(len(self.supports)):
            row = rows[len(self.legs) + i]
            row[qd_d], row[qd] = self._dsu_j[i], -self._dsu_j[i]
            row[-1] = phase.rate if jack else 0.0
        return rows

    def stiffness_damping(self):
        """Each contact's (k, b) [N/m, N s/m], legs then DSUs."""
        k = [leg.k_lmu for leg in self.legs] + [s.k_dsu for s in self.supports]
        b = [leg.b_lmu for leg in self.legs] + list(self._dsu_b)
        return np.array(k), np.array(b)

    def force_rows(self, phase) -> np.ndarray:
        """Every contact's force while closed, ``-k g - b g'`` [N], over the augmented
        state (the total: the DSUs' preloads included)."""
        k, b = self.stiffness_damping()
        return -k[:, None] * self.gap_rows(phase) - b[:, None] * self.rate_rows(phase)

    def system(self, phase) -> MultiContactSystem:
        """The exact solver of one phase (a mode per set of closed contacts)."""
        hull, dofs, n = self.hull, self.hull.dofs, self.n
        exc = self.excitation(phase)
        width = self.n_physical + exc.n_states
        q, qd, q_d, qd_d = self._slices()
        barge = self.barge
        low = self.lowering
        if phase.added > 0:
            barge = assembly([barge, MassBody(phase.added, tuple(low.at))])
        inv_b = np.linalg.inv(barge.mass_matrix(dofs) + hull.added_mass_inf)
        inv_d = np.linalg.inv(self.deck.mass_matrix(dofs))
        k_b = hull.buoyancy + barge.gravity_stiffness(dofs, self.g)
        k_b[0, 0] += self.k_mooring
        c_b = hull.viscous.copy()
        c_b[0, 0] += self.c_mooring
        forcing = _excitation_columns(exc, inv_b, n)
        base = _hull_block(width, hull, inv_b, k_b, (c_b,), forcing, exc)
        base[q_d, qd_d] = np.eye(n)
        base[qd_d, q_d] = -inv_d @ self.deck.gravity_stiffness(dofs, self.g)
        # the preloads: the deck's weight as the DSUs carried it at the start, on the deck
        # (its weight less that carry) and on the barge (the carry's reaction less it)
        static = self._dsu_j.T @ self.preload
        base[qd_d, -1] -= inv_d @ static
        base[qd, -1] += inv_b @ static
        if low.method == "ballast":
            jb = point_row(dofs, *low.at[:2])
            base[qd, -1] -= inv_b @ jb * (self.g * phase.amount0)
            if phase.rate:
                base[qd, self.n_physical + exc.ramp_index] -= inv_b @ jb * (self.g * phase.rate)
        gaps, rates = self.gap_rows(phase), self.rate_rows(phase)
        k, b = self.stiffness_damping()
        joints = np.vstack([self._leg_j, self._dsu_j])
        n_legs = len(self.legs)

        @functools.cache
        def generator(mask):
            m = base.copy()
            for c in range(len(joints)):
                if not mask >> c & 1:
                    continue
                # the contact's force on the deck, -k g - b g', as a row over the state
                force = -k[c] * gaps[c] - b[c] * rates[c]
                m[qd_d] += np.outer(inv_d @ joints[c], force)
                if c >= n_legs:  # a DSU: its reaction on the barge
                    m[qd] -= np.outer(inv_b @ joints[c], force)
            m.setflags(write=False)
            return m

        return MultiContactSystem(generator, gaps, exc, self.names, self.contact_names)


@dataclass
class MatingRun:
    """A simulated operation: the trajectory (all phases joined), the phases and their
    systems, and where the record ends (``t_end``; earlier than asked when the end
    clearance was reached)."""

    model: Mating
    trajectory: Trajectory
    phases: list
    systems: list
    starts: list  # (t, augmented state, mode) at each phase's start
    t_end: float
    separated: bool
    end_clearance: float | None


def simulate(model: Mating, t_end, h, *, t0=0.0, end_clearance=None, chunk=60.0, progress=None):
    """Simulate the operation from the initial equilibrium at ``t0`` to ``t_end`` [s]. Each
    phase is recorded on its own grid of steps of about ``h``, whole steps from its start
    to its end (the lowering starts and stops at its exact times). With ``end_clearance``
    [m] the run stops at the first recorded time every DSU is open by at least that much
    (``separated``); otherwise at ``t_end``."""
    phases = model.phases(t0, t_end)
    n = model.n_physical
    ts, xs, modes, events, systems, starts = [], [], [], [], [], []
    state = None
    separated = False
    n_legs = len(model.legs)
    for phase in phases:
        system = model.system(phase)
        exc = system.excitation
        x = np.zeros(n) if state is None else state
        aug = np.r_[x, exc.states(phase.t0)]
        mode = system.mode_of(aug)
        systems.append(system)
        starts.append((phase.t0, aug, mode))
        dsu_rows = model.gap_rows(phase)[n_legs:]
        steps = max(1, round((phase.t1 - phase.t0) / h))
        h_phase = (phase.t1 - phase.t0) / steps
        per_chunk = max(1, round(chunk / h_phase))
        for lo in range(0, steps, per_chunk):
            hi = min(steps, lo + per_chunk)
            a, b = phase.t0 + lo * h_phase, phase.t0 + hi * h_phase
            traj = system.simulate(x, b, h_phase, t0=a)
            keep = slice(0 if not ts else 1, None)
            ts.append(traj.t[keep])
            xs.append(traj.x[keep])
            modes.append(traj.mode[keep])
            events += traj.events
            x = traj.x[-1]
            if end_clearance is not None:
                aug_t = np.hstack([traj.x, exc.states_many(traj.t)])
                clear = (aug_t @ dsu_rows.T).min(axis=1) >= end_clearance
                if clear.any():
                    i = int(np.argmax(clear))
                    cut = len(traj.t) - i - 1
                    if cut:
                        ts[-1], xs[-1], modes[-1] = ts[-1][:-cut], xs[-1][:-cut], modes[-1][:-cut]
                    t_stop = float(traj.t[i])
                    events = [e for e in events if e.t <= t_stop]
                    separated = True
                    break
            if progress is not None:
                progress(b)
        state = x
        if separated:
            break
    t = np.concatenate(ts)
    trajectory = Trajectory(t=t, x=np.concatenate(xs), mode=np.concatenate(modes), events=events)
    return MatingRun(
        model,
        trajectory,
        phases[: len(systems)],
        systems,
        starts,
        float(t[-1]),
        separated,
        end_clearance,
    )


def _gaps(model: Mating, t, x):
    """Every contact's gap and rate [m, m/s] at times t (N,) from physical states x (N, n)
    (legs, then DSUs), written from the laws (not from the phases' rows)."""
    q, qd, q_d, qd_d = model._slices()
    low = model.lowering
    amount = low.amount(t)
    moving = (t >= low.start) & (t < low.start + low.duration)
    rate = np.where(moving, low.rate, 0.0)
    jack = low.method == "jacking"
    legs_g = x[:, q_d] @ model._leg_j.T + np.array([leg.gap for leg in model.legs])
    legs_r = x[:, qd_d] @ model._leg_j.T
    k = np.array([s.k_dsu for s in model.supports])
    dsu_g = (x[:, q_d] - x[:, q]) @ model._dsu_j.T - model.preload / k
    dsu_r = (x[:, qd_d] - x[:, qd]) @ model._dsu_j.T
    if jack:
        dsu_g = dsu_g + amount[:, None]
        dsu_r = dsu_r + rate[:, None]
    return np.hstack([legs_g, dsu_g]), np.hstack([legs_r, dsu_r])


def element_peaks(run: MatingRun) -> np.ndarray:
    """Each element's exact largest force over the run [N] (:meth:`Mating.elements`: the
    LMUs, then the DSUs; 0 for one that never closed): the modal form's maxima over every
    interval of one contact set, of the sum of the element's closed contacts' forces."""
    model = run.model
    elements = [e[4] for e in model.elements()]
    best = np.zeros(len(elements))
    events = run.trajectory.events
    times = np.array([e.t for e in events])
    for phase, system, (t0, aug, mode0) in zip(run.phases, run.systems, run.starts, strict=True):
        t1 = min(phase.t1, run.t_end)
        inside = [k for k, t in enumerate(times.tolist()) if t0 <= t < t1]
        # the segments: the phase's start, then each distinct event time (its last event's
        # mode and state)
        seg_t, seg_x, seg_mode = [t0], [aug[: model.n_physical]], [mode0]
        for k in inside:
            e = events[k]
            if e.t == seg_t[-1] and len(seg_t) > 1:
                seg_x[-1], seg_mode[-1] = e.state, e.mode
            else:
                seg_t.append(e.t)
                seg_x.append(e.state)
                seg_mode.append(e.mode)
        seg_t, seg_x, seg_mode = np.array(seg_t), np.array(seg_x), np.array(seg_mode)
        seg_end = np.r_[seg_t[1:], t1]
        rows = model.force_rows(phase)
        for mask in np.unique(seg_mode).tolist():
            on = [
                (i, [c for c in contacts if mask >> c & 1]) for i, contacts in enumerate(elements)
            ]
            on = [(i, cs) for i, cs in on if cs]
            sel = np.flatnonzero((seg_mode == mask) & (seg_end > seg_t))
            if not on or not sel.size:
                continue
            summed = np.array([rows[cs].sum(axis=0) for _, cs in on])
            peaks = system.maxima(seg_x[sel], seg_t[sel], seg_end[sel] - seg_t[sel], mask, summed)
            which = [i for i, _ in on]
            best[which] = np.maximum(best[which], peaks.max(axis=0))
    return best


# -- a scenario's operation -----------------------------------------------------------------
#: the ballast's mass is held over segments in which it grows by at most this fraction of
#: the barge's heave inertia (mass and A33(inf)); measured in the tests: 5e4 kg per segment
#: (2e-4 of it) gives event times within 1e-4 s of a continuously varying mass
BALLAST_SEGMENT_FRACTION = 2e-4


def start_time(sc, wave: WaveExcitation) -> float:
    """When the lowering starts [s]: the end of ``hold``; the largest crest of the elevation
    at the origin within ``start_window`` after it (``max_wave``); or the first time after
    it the regular wave's elevation ``a cos(omega t + p)`` has the phase ``start_phase``."""
    hold = float(sc.hold)
    if sc.start == "time":
        return hold
    if sc.start == "phase":
        if sc.irregular or wave.n_components != 1:
            raise ParameterError.of(
                "start", "'phase' needs a regular wave (one component); use max_wave or time"
            )
        omega, p = float(wave.omega[0]), float(wave.phase[0])
        return hold + float(np.mod(sc.start_phase - (omega * hold + p), 2 * np.pi)) / omega
    if wave.n_components == 0:
        raise ParameterError.of("start", "'max_wave' needs a wave")
    # the best of samples 1/64 of the shortest component's period apart, refined by Newton
    # steps on the elevation's rate (its own maximum, not a sample's)
    dt = 2 * np.pi / float(wave.omega.max()) / 64
    t = np.arange(hold, hold + float(sc.start_window) + dt, dt)
    t = t[t <= hold + float(sc.start_window)]
    best = float(t[int(np.argmax(wave.elevation(t)))])
    a, w, p = wave.amplitude, wave.omega, wave.phase
    tau = best
    for _ in range(20):
        arg = w * tau + p
        d1, d2 = -np.sum(a * w * np.sin(arg)), -np.sum(a * w * w * np.cos(arg))
        if d2 >= 0:
            break
        new = min(max(tau - d1 / d2, best - dt), best + dt)
        if abs(new - tau) < 1e-12:
            tau = new
            break
        tau = new
    return float(min(max(tau, hold), hold + float(sc.start_window)))


def from_scenario(sc):
    """``(model, derived)`` of a two-body scenario with ``operation = mating``: the layout's
    hull, bodies, DSUs and legs (:mod:`floatover_fmu.models.layout`), the sea, and the
    lowering from the scenario's columns (m/min and t/min made SI)."""
    from floatover_fmu.models import layout

    if sc.system != "two_body":
        raise ParameterError.of(
            "operation", f"mating is for system=two_body (the deck on its DSUs), not {sc.system}"
        )
    period = sc.period
    hull, db, _fit, derived = layout.hull(sc)
    wave, real = layout.excitation(sc, db, hull.dofs, 2 * np.pi / period)
    legs, supports = layout.legs(sc), layout.supports(sc)
    layout._check_plan(sc, legs, "leg", "legs_file")
    if sc.lmu_curve is not None:  # each LMU's curve as springs closing in turn
        curve = read_curve(sc.lmu_curve)
        legs = tuple(segment for leg in legs for segment in curve.segments(leg))
    layout._check_plan(sc, supports, "DSU", "dsu_file")
    layout._check_supports(sc, supports, hull.dofs)
    barge, deck = layout.bodies(sc)
    if hull.dofs == ("Heave",):
        barge, deck = MassBody(barge.mass), MassBody(deck.mass)
    start = start_time(sc, wave)
    if sc.lowering == "jacking":
        rate = float(sc.jacking_rate) / 60.0
        limit = sc.jacking_stroke
    else:
        rate = float(sc.ballast_rate) * 1000.0 / 60.0
        limit = None if sc.ballast_mass is None else float(sc.ballast_mass) * 1000.0
    duration = math.inf if limit is None or rate == 0 else float(limit) / rate
    inertia = barge.mass + float(hull.added_mass_inf[0, 0])
    segment = BALLAST_SEGMENT_FRACTION * inertia / rate if rate > 0 else math.inf
    lowering = Lowering(
        sc.lowering, rate, start, duration, barge.cog if hull.n > 1 else (0.0, 0.0, 0.0), segment
    )
    model = Mating(
        hull,
        barge,
        deck,
        supports,
        legs,
        wave,
        lowering,
        g=db.g,
        k_mooring=sc.k_mooring or 0.0,
        c_mooring=sc.c_mooring or 0.0,
    )
    derived.update(
        hydro=db.source,
        omega=2 * np.pi / period,
        t_start=start,
        realisation=real,
    )
    if real is not None:
        derived.update(lost_energy_fraction=real.lost_energy_fraction, hs=real.hs)
    return model, derived


def quasi_static_clearance(model: Mating, amount) -> float:
    """The DSUs' clearance [m] once the deck's weight W is on the LMUs, quasi-static, in
    heave with the stiffnesses summed (docs/mating.md): for a jack stroke s,
    ``s - gap - W (1/k_DSU + 1/K33) - delta_W``, delta_W the LMUs' deflection under W
    (``W / k_LMU`` for a linear LMU); for water of mass m on board, ``m g / K33`` in place
    of s. -inf when the LMUs cannot carry the deck."""
    k33 = float(model.hull.buoyancy[0, 0]) + model.k_mooring
    weight = model.deck.mass * model.g
    gap = min(leg.gap for leg in model.legs)
    # the LMUs' deflection under the weight (a curve's segments closing in turn)
    offsets = np.array([leg.gap - gap for leg in model.legs])
    k = np.array([leg.k_lmu for leg in model.legs])

    def carried(delta):
        return float(np.sum(k * np.maximum(delta - offsets, 0.0)))

    hi = 1.0
    while carried(hi) < weight:
        hi *= 2
        if hi > 1e6:
            return -math.inf  # the LMUs cannot carry the deck
    lo = 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if carried(mid) < weight else (lo, mid)
    deflection = hi
    compliance = 1 / sum(s.k_dsu for s in model.supports) + 1 / k33
    lowered = amount if model.lowering.method == "jacking" else amount * model.g / k33
    return float(lowered - gap - weight * compliance - deflection)


def check_end(model: Mating, end_clearance, t_end) -> None:
    """ParameterError naming ``end_clearance`` when the lowering cannot reach it by
    ``t_end`` even quasi-statically."""
    if end_clearance is None:
        return
    amount = float(model.lowering.amount(t_end))
    best = quasi_static_clearance(model, amount)
    if best < end_clearance:
        low = model.lowering
        what = (
            f"{amount:.4g} m of stroke"
            if low.method == "jacking"
            else f"{amount / 1000:.4g} t of water"
        )
        raise ParameterError.of(
            "end_clearance",
            f"{end_clearance:g} m is never reached: {what} by the end of lowering_duration "
            f"leaves the DSUs {best:.3g} m clear at most, quasi-statically (docs/mating.md); "
            "lower faster, for longer or further",
        )


def step(model: Mating, period) -> float:
    """The record's step [s]: ``period / 64``, or less, so that the fastest mode of the
    deck on all its contacts has 8 steps per period (as the snapshot runs)."""
    system = model.system(_Phase(0.0, 1.0, 0.0, 0.0, 0.0))
    every = (1 << len(model.contact_names)) - 1
    lam = np.linalg.eigvals(system.physical(every))
    fastest = float(np.max(np.abs(lam.imag))) if np.any(lam.imag) else float(np.max(np.abs(lam)))
    n = 64 * max(1, int(np.ceil(period / 64 / (2 * np.pi / fastest / 8))))
    return period / n


def record(run: MatingRun, wave=None):
    """``(series, events, figures)`` of an operation: the states; per LMU and per DSU its
    total force and gap (``lmu_force_<leg>``, ``lmu_gap_<leg>``, ``dsu_force_<dsu>``,
    ``dsu_gap_<dsu>``; a gap is negative while closed); the totals ``lmu_force``,
    ``dsu_force``; the share of the deck's weight on the LMUs (``lmu_share``); the stroke
    or the water on board; the barge's draft change at the origin (positive deeper); the
    contact events; and the key figures (:func:`key_figures`)."""
    import pandas as pd

    model, traj = run.model, run.trajectory
    t, x = traj.t, traj.x
    gaps, rates = _gaps(model, t, x)
    k, b = model.stiffness_damping()
    mode = traj.mode.astype(np.int64)
    n_contacts = len(model.contact_names)
    closed = np.stack([(mode >> c & 1).astype(bool) for c in range(n_contacts)], axis=1)
    force = np.where(closed, -k * gaps - b * rates, 0.0)
    data = {name: x[:, i] for i, name in enumerate(model.names)}
    if wave is not None and wave.n_components:
        data["eta"] = wave.elevation(t)
    data.update(element_columns(model, force, gaps))
    low = model.lowering
    data["stroke" if low.method == "jacking" else "ballast_mass"] = low.amount(t)
    data["draft_change"] = -x[:, 0]
    series = pd.DataFrame(data, index=pd.Index(t, name="t"))
    ev = traj.events
    columns = {"t": [e.t for e in ev], "kind": [], "element": [], "gap_rate": []}
    if ev:  # each event's gap rate at its contact, all events at once
        _, event_rates = _gaps(model, np.array(columns["t"]), np.array([e.state for e in ev]))
        columns["gap_rate"] = event_rates[np.arange(len(ev)), [e.contact for e in ev]].tolist()
    for e in ev:
        kind, element = event_kind(model, e.contact, e.direction)
        columns["kind"].append(kind)
        columns["element"].append(element)
    events = pd.DataFrame(columns)
    return series, events, key_figures(run, series, events)


def element_columns(model: Mating, force, gaps) -> dict:
    """The record's columns of each element and their totals from every contact's force on
    the deck and gap (N, contacts; legs, then DSUs): ``lmu_force_<leg>``, ``lmu_gap_<leg>``
    (an LMU's curve segments summed, its first segment's gap), ``dsu_force_<dsu>``,
    ``dsu_gap_<dsu>``, ``lmu_force``, ``dsu_force`` and ``lmu_share`` (of the deck's
    weight)."""
    n_legs = len(model.legs)
    data = {}
    for kind, name, _, _, contacts in model.elements():
        data[f"{kind}_force_{name}"] = force[:, contacts].sum(axis=1)
        data[f"{kind}_gap_{name}"] = gaps[:, contacts[0]]
    data["lmu_force"] = force[:, :n_legs].sum(axis=1)
    data["dsu_force"] = force[:, n_legs:].sum(axis=1)
    data["lmu_share"] = data["lmu_force"] / (model.deck.mass * model.g)
    return data


def event_kind(model: Mating, contact, direction) -> tuple:
    """``(kind, element)`` of a contact's event: an LMU's ``penetration`` or ``separation``
    (its first segment), ``segment_closing`` or ``segment_opening`` (a later segment of its
    curve), a DSU's ``dsu_contact`` or ``dsu_lift_off``; ``direction > 0``: closing."""
    n_legs = len(model.legs)
    if model.opens_leg(contact):
        kind = "penetration" if direction > 0 else "separation"
    elif contact < n_legs:
        kind = "segment_closing" if direction > 0 else "segment_opening"
    else:
        kind = "dsu_contact" if direction > 0 else "dsu_lift_off"
    if contact < n_legs:
        leg = model.legs[contact]
        return kind, leg.of or leg.name
    return kind, model.contact_names[contact]


def _crossing(t, y, level):
    """The first time [s] the sampled ``y`` reaches ``level`` (linear between samples), or
    None."""
    above = np.flatnonzero(y >= level)
    if not above.size:
        return None
    i = int(above[0])
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1]))


def key_figures(run: MatingRun, series, events) -> dict:
    """What an engineer checks of an operation (docs/mating.md):

    * ``t_start``, ``t_first_contact`` [s], the first leg and its impact velocity
      ``v_first_contact`` [m/s] (the closing rate of its gap);
    * per leg the largest total LMU force, per DSU the largest total DSU force [N] (exact
      peaks: :func:`element_peaks`), and the largest of each;
    * ``n_recontacts``: the LMUs' closings after each leg's first;
    * ``t_transfer_10``, ``t_transfer_90`` [s] (the share of the deck's weight on the LMUs
      first reaching 10 % and 90 %, between samples) and ``transfer_duration``;
    * ``t_separation`` [s]: the first time every DSU is open, and ``separated``: the end
      clearance reached (None when none was asked);
    * ``min_hold_clearance`` [m]: the least LMU gap before the lowering starts;
    * the barge's largest draft change, the stroke or water at the end."""
    model = run.model
    n_legs = len(model.legs)
    mask_dsus = sum(1 << (n_legs + i) for i in range(len(model.supports)))
    free = (run.trajectory.mode.astype(np.int64) & mask_dsus) == 0
    return figures(
        model,
        series,
        events,
        element_peaks(run),
        free,
        run.t_end,
        run.separated,
        run.end_clearance,
    )


def figures(model, series, events, peaks, free, t_end, separated, end_clearance) -> dict:
    """:func:`key_figures` of a record of ``model``: ``series`` and ``events`` as
    :func:`record` writes them, each element's largest force ``peaks`` [N]
    (:meth:`Mating.elements`' order), ``free`` whether every DSU is open at each sample, where
    the record ends, whether it reached ``end_clearance`` [m] (None: none asked). A
    co-simulated operation's record (:mod:`orchestrator.scenario.mating`) is summed up by the
    same code."""
    penetrations = events[events["kind"] == "penetration"]
    out = {
        "operation": "mating",
        "lowering": model.lowering.method,
        "t_start": model.lowering.start,
        "t_end": t_end,
        "t_first_contact": None,
        "first_contact_leg": None,
        "v_first_contact": None,
    }
    if len(penetrations):
        first = penetrations.iloc[0]
        out.update(
            t_first_contact=float(first["t"]),
            first_contact_leg=first["element"],
            v_first_contact=float(abs(first["gap_rate"])),
        )
    closings = dict(penetrations.groupby("element").size()) if len(penetrations) else {}
    speeds = dict(penetrations.groupby("element")["gap_rate"].min()) if len(penetrations) else {}
    out["n_recontacts"] = int(sum(int(c) - 1 for c in closings.values()))
    out["hold_impacts"] = int((penetrations["t"] < model.lowering.start).sum())
    elements = model.elements()
    legs = [
        {
            "name": name,
            "x": x,
            "y": y,
            "max_force": float(peaks[i]),
            "impact_count": int(closings.get(name, 0)),
            "max_impact_velocity": float(abs(speeds.get(name, 0.0))),
        }
        for i, (kind, name, x, y, _) in enumerate(elements)
        if kind == "lmu"
    ]
    dsus = [
        {"name": name, "x": x, "y": y, "max_force": float(peaks[i])}
        for i, (kind, name, x, y, _) in enumerate(elements)
        if kind == "dsu"
    ]
    out["lmu"], out["dsu"] = legs, dsus
    top = max(legs, key=lambda r: r["max_force"]) if legs else None
    out["max_lmu_force"] = top["max_force"] if top else 0.0
    out["max_lmu_leg"] = top["name"] if top else None
    top = max(dsus, key=lambda r: r["max_force"])
    out["max_dsu_force"], out["max_dsu_name"] = top["max_force"], top["name"]
    t = series.index.to_numpy()
    share = series["lmu_share"].to_numpy()
    t10, t90 = _crossing(t, share, 0.1), _crossing(t, share, 0.9)
    out.update(
        t_transfer_10=t10,
        t_transfer_90=t90,
        transfer_duration=None if t10 is None or t90 is None else t90 - t10,
    )
    free = np.flatnonzero(free)
    t_sep = None
    if free.size:
        lifts = events[(events["kind"] == "dsu_lift_off") & (events["t"] <= t[free[0]])]
        t_sep = float(lifts["t"].max()) if len(lifts) else float(t[free[0]])
    out["t_separation"] = t_sep
    out["separated"] = separated if end_clearance is not None else None
    out["end_clearance"] = end_clearance
    hold = t < model.lowering.start
    lmu_gaps = [series[f"lmu_gap_{leg['name']}"].to_numpy() for leg in legs]
    out["min_hold_clearance"] = (
        float(min(g[hold].min() for g in lmu_gaps)) if hold.any() and lmu_gaps else None
    )
    out["max_draft_change"] = float(series["draft_change"].max())
    low = model.lowering
    out["final_amount"] = float(low.amount(t_end))
    return out

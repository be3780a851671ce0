"""Master algorithms: the step as a transaction, event location, coupling error control.

:class:`EventLocatingAlgorithm` (the default) does every communication step as a
transaction over the whole co-simulation:

1. save every unit's FMU state and the master's own (time, predictor history);
2. Gauss-Seidel waveform iteration: the units are stepped one after the other, in the
   system file's order (:meth:`Coupling.set_order` changes it); a unit's coupling inputs
   are lines over the step from their start values to their end values (value inputs
   plus their ``d<name>`` rate inputs where a unit has them): the end values of units
   already stepped in this pass, a prediction for the others (the parabola through the
   last three accepted points; for a Hermite pair, below, the last step's cubic
   continued; plus the miss of that extrapolation that a recurrence fitted to the last
   steps' misses predicts, :class:`_Defects`). The step is redone from the saved states
   until the predicted end values change by less than ``iteration_tol`` (relative to
   each signal's scale); each pass after the first starts from the root of a secant
   model of the pass (:class:`_Secant`), learnt per step length and contact state. With
   the barge first, the deck sees the barge's own motion and only the DSU force is
   predicted: one pass per step in free flight, mostly, two in contact;
3. the coupling error is estimated by how far the converged end values lie from the
   line through the previous step (``~ u'' h^2 / 8``, the error of a line over the
   step), or, for a value and its derivative that a unit declares it takes as a cubic
   Hermite (``VendorAnnotations``, :func:`orchestrator.master.slave.hermite_inputs`), by the
   cubic's ``|u^(4)| h^4 / 384``; above the tolerance the step is rejected and retried
   shorter, below it a PI controller sets the next one;
4. a sign change of any unit's ``gap_indicator`` rejects the step; the crossing is
   located on the step length to ``time_tol`` (on the cubic through the indicator's
   values and rates where it has a rate, else by the Illinois method) and the step
   lands just past it; the event (time, unit, direction, ``gap_rate``) is recorded.

Steps never pass a recording time; the way to it is split into equal steps, so step
lengths repeat and the units reuse their transition matrices. Each unit is read once
after each step, in one call, for everything the master and its observers need; units
whose outputs feed inputs through (declared in the model description) have their
inputs set to the end values first, but for Hermite inputs the unit declares it moves to
their end values itself (``advanced="true"``, :func:`orchestrator.master.slave.advanced_inputs`).
Time is kept in integer nanoseconds, so the grid never drifts.

:class:`FixedStepAlgorithm` is the plain alternative for comparison: fixed step,
inputs held over the step, one pass (Jacobi) with no rollback and no events.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from itertools import islice
from typing import Protocol

import numpy as np

from orchestrator.master.coupling import CapabilityError, Coupling
from orchestrator.master.defaults import DEFAULT_TOLERANCE
from orchestrator.master.slave import StepResult, UnitError

NS = 1_000_000_000


def _require(coupling, flag, attribute, why):
    for s in coupling.slaves.values():
        if not getattr(s, attribute):
            raise CapabilityError(
                f'unit {s.name!r} declares {flag}="false": {why}; run it with --algorithm fixed'
            )


@dataclass(frozen=True)
class Algorithm(Protocol):
    """What the execution asks of a master algorithm (libcosim's ``algorithm``): it owns the
    time, steps every unit, and decides rejection and retry inside :meth:`step`."""

    t_ns: int  # the current time [ns]

    def setup(self, coupling: Coupling, t0_ns: int, nominal=None) -> None:
        """Take the coupled units at ``t0_ns`` [ns], with the nominal size of each coupling
        signal (None: 1)."""

    def step(self, limit_ns: int) -> list:
        """Advance by one accepted step, ending at ``limit_ns`` [ns] at the latest; the
        events found in it (a list, empty for none)."""


class StepController:
    """The step-size controller of :class:`EventLocatingAlgorithm`.

    The coupling error estimate of a step of length h is ``O(h^2)`` (the error of a line
    through the step), so the elementary controller takes ``h_new = h * safety *
    (tol / err)^(1/2)``. After a step that was accepted with a previous one, the PI
    controller of Gustafsson (1991) in the form of Hairer & Wanner (1996, section IV.2)
    takes ``h_new = h * safety * (tol / err)^alpha * (err_prev / tol)^beta`` with
    ``alpha = 0.7 / k``, ``beta = 0.4 / k`` and the error order k = 2: it damps the
    step-size oscillation a ringing signal (the DSU mode) would cause. Growth is capped
    per step, and a rejected step is cut to no less than ``min_factor`` of its length.

    References: K. Gustafsson, Control theoretic techniques for stepsize selection in
    explicit Runge-Kutta methods, ACM TOMS 17 (1991) 533-554; E. Hairer, G. Wanner,
    Solving Ordinary Differential Equations II, 2nd ed., Springer (1996).
    """

    safety: float = 0.9
    max_growth: float = 1.2
    min_factor: float = 0.2
    exponent: float = 0.5  # 1 / k
    alpha: float = 0.35  # 0.7 / k
    beta: float = 0.2  # 0.4 / k
    pi: bool = True

    def rejected(self, h_ns, tolerance, err) -> int:
        """The retry after a step rejected for its error."""
        return int(h_ns * max(self.min_factor, self.safety * (tolerance / err) ** self.exponent))

    def growth(self, tolerance, err, err_prev) -> float:
        """Factor for the next step after an accepted one (``err_prev``: the last one's)."""
        if self.pi and err > 0 and err_prev > 0:
            grow = (
                self.safety * (tolerance / err) ** self.alpha * (err_prev / tolerance) ** self.beta
            )
        else:
            grow = self.safety * (tolerance / err) ** self.exponent if err > 0 else self.max_growth
        return max(min(self.max_growth, grow), self.min_factor)


@dataclass
class Event:
    t: float
    unit: str
    direction: int  # +1: gap closes (contact starts), -1: opens
    rate: float
    indicator: str = "gap_indicator"


class _Secant:
    """The interface Jacobian of a Gauss-Seidel pass, learnt by Broyden's update.

    A pass maps the predicted end values ``g`` to what the units return, ``G(g)``. The
    units are linear and time-invariant between events, so for one step length and one
    contact state ``G`` is affine, ``G(g) = J g + c``, with the same ``J`` at every step:
    the master keeps one per (step length, contact state).
    The next guess is the root of the secant model, ``g + (I - J)^-1 (G(g) - g)``; with
    ``J = 0`` that is the plain Gauss-Seidel pass. Once ``J`` is learnt a step converges
    in two passes. Reference: C. G. Broyden, A class of methods for solving nonlinear
    simultaneous equations, Math. Comp. 19 (1965) 577-593; the same idea as the
    interface quasi-Newton methods of partitioned fluid-structure interaction
    (Degroote et al., Comput. Struct. 87 (2009) 793-801).
    """

    def __init__(self, n, jacobian=None, inverse=None):
        self.jacobian = np.zeros((n, n)) if jacobian is None else jacobian
        self.inverse = np.eye(n) if inverse is None else inverse  # (I - J)^-1
        self._rows = self.inverse.tolist()  # a few floats: lists beat numpy here

    def updated(self, dg, dG) -> _Secant:
        """Broyden's update from two passes of one step (``J dg = dG`` afterwards), as a
        new model: the master keeps it only if the step it was learnt on is accepted, so
        a rejected step leaves no trace."""
        norm = float(dg @ dg)
        if norm == 0.0:
            return self
        jacobian = self.jacobian + np.outer(dG - self.jacobian @ dg, dg) / norm
        try:
            inverse = np.linalg.inv(np.eye(len(dg)) - jacobian)
        except np.linalg.LinAlgError:  # a fixed point the secant model cannot place
            return self
        if not np.all(np.isfinite(inverse)):
            return self
        return _Secant(len(dg), jacobian, inverse)

    def correction(self, residual):
        """``(I - J)^-1 residual``."""
        return [sum(a * r for a, r in zip(row, residual, strict=True)) for row in self._rows]


class _Defects:
    """The misses of the first guess (converged end value less the extrapolated guess)
    over the last steps of one length with no event between them, each predicted signal
    fitted as a linear recurrence of order two, ``m[n+1] = a m[n] + b m[n-1]``.

    The extrapolation's miss on a lightly damped mode that the steps do not resolve (the
    DSU ringing turns ~1.2 rad per step at T/256) is itself a damped sinusoid of the step
    number, which such a recurrence carries exactly; so the miss of the coming step is
    predicted from the ones before it and added to the guess. A signal's prediction is
    used only while the one before it (made before its miss was known) came closer to
    that miss than no correction. Only the first guess changes: the convergence test,
    and so the accuracy, are the same."""

    WINDOW = 6  # misses kept: four equations for the two coefficients

    def __init__(self, h_ns, n):
        self.h_ns = h_ns
        # per predicted signal, oldest first
        self.history = [deque(maxlen=self.WINDOW) for _ in range(n)]
        self.predicted = [0.0] * n  # the coming step's miss, per signal
        self.trusted = [False] * n  # whether the last prediction came closer than none

    def add(self, misses):
        """The misses of the step just accepted; predicts the next step's."""
        for k, miss in enumerate(misses):
            m = self.history[k]
            m.append(miss)  # the oldest goes beyond WINDOW
            self.trusted[k] = abs(miss - self.predicted[k]) < abs(miss)
            self.predicted[k] = 0.0
            if len(m) < 4:
                self.trusted[k] = False
                continue
            s11 = s12 = s22 = r1 = r2 = 0.0
            x2, x1 = m[0], m[1]
            for y in islice(m, 2, None):
                s11 += x1 * x1
                s12 += x1 * x2
                s22 += x2 * x2
                r1 += x1 * y
                r2 += x2 * y
                x2, x1 = x1, y
            det = s11 * s22 - s12 * s12
            if det > 1e-12 * s11 * s22:
                a, b = (r1 * s22 - r2 * s12) / det, (s11 * r2 - s12 * r1) / det
                self.predicted[k] = a * m[-1] + b * m[-2]

    def corrected(self, guess, checked):
        guess = list(guess)
        for k, i in enumerate(checked):
            if self.trusted[k]:
                guess[i] += self.predicted[k]
        return guess


def _hermite_root(g0, d0, g1, d1) -> float:
    """The root in (0, 1) of the cubic with values ``g0``, ``g1`` and slopes ``d0``, ``d1``
    (per unit of s) at s = 0 and 1, where ``g0`` and ``g1`` have opposite signs:
    Newton's method kept inside the bracket (bisection where it would leave it)."""
    a, b = 0.0, 1.0
    s = g0 / (g0 - g1)  # the secant's root
    for _ in range(30):
        s2, s3 = s * s, s * s * s
        p = (
            (2 * s3 - 3 * s2 + 1) * g0
            + (s3 - 2 * s2 + s) * d0
            + (3 * s2 - 2 * s3) * g1
            + (s3 - s2) * d1
        )
        if p == 0.0:
            return s
        if (p < 0) == (g0 < 0):
            a = s
        else:
            b = s
        dp = (6 * s2 - 6 * s) * g0 + (3 * s2 - 4 * s + 1) * d0 + (6 * s - 6 * s2) * g1
        dp += (3 * s2 - 2 * s) * d1
        step = s - p / dp if dp != 0.0 else -1.0
        new = step if a < step < b else 0.5 * (a + b)
        if abs(new - s) < 1e-12:
            return new
        s = new
    return s


def _crossed(gap, before):
    """Indices whose sign is strictly opposite to before (a zero crosses nothing)."""
    return [
        i for i, (g, b) in enumerate(zip(gap, before, strict=True)) if (g < 0 < b) or (b < 0 < g)
    ]


@dataclass
class Statistics:
    accepted: int = 0
    rejected_error: int = 0
    rejected_event: int = 0
    discarded: int = 0
    iterations: int = 0
    steps: list = field(default_factory=list)  # (start, length) of accepted steps [ns]


class EventLocatingAlgorithm:
    """Transactional steps with waveform iteration, error control and event location.

    Parameters
    ----------
    tolerance : float
        Coupling error per step, relative to each signal's scale.
    max_step, min_step, initial_step : float
        Step limits [s].
    time_tol : float
        Event location tolerance [s].
    iteration_tol : float
        Convergence of the waveform iteration (relative).
    max_iterations : int
        Iterations before the step is halved.
    interpolate : bool
        Lines over the step (True) or held inputs (False).
    contact_tolerance : float, optional
        The coupling error per step while a unit is in contact (default: ``tolerance``).
    accelerate : bool
        Passes after the first move to the root of a secant model of the pass
        (:class:`_Secant`) rather than to the pass's own output (plain Gauss-Seidel).
    predict_misses : bool
        The first guess adds the miss that a recurrence fitted to the last steps' misses
        predicts (:class:`_Defects`); False: the extrapolation alone.
    """

    #: the step-size controller
    CONTROL = StepController()

    def __init__(
        self,
        tolerance=DEFAULT_TOLERANCE,
        *,
        max_step=1.0,
        min_step=1e-6,
        initial_step=None,
        time_tol=1e-6,
        iteration_tol=None,
        max_iterations=30,
        interpolate=True,
        contact_tolerance=None,
        accelerate=True,
        predict_misses=True,
    ):
        self.tolerance = tolerance
        self.contact_tolerance = contact_tolerance
        self.max_ns, self.min_ns = int(max_step * NS), max(1, int(min_step * NS))
        self.initial_ns = int((initial_step or max_step / 10) * NS)
        self.time_tol_ns = max(1, int(time_tol * NS))
        self.iteration_tol = iteration_tol if iteration_tol is not None else tolerance * 0.3
        self.max_iterations = max_iterations
        self.interpolate = interpolate
        self.accelerate = accelerate
        self.predict_misses = predict_misses
        self._secants = {}  # (step [ns], contact state) -> _Secant
        self._learnt = None  # (key, _Secant) of the last trial step
        self.stats = Statistics()

    def setup(self, coupling: Coupling, t0_ns: int, nominal=None):
        """``nominal``: a typical magnitude of each coupling signal (default 1 in SI units);
        errors are measured against the larger of it and the signal's running maximum."""
        _require(
            coupling,
            "canGetAndSetFMUstate",
            "can_save_state",
            "the event algorithm saves and restores every unit's state to reject steps",
        )
        _require(
            coupling,
            "canHandleVariableCommunicationStepSize",
            "variable_step",
            "the event algorithm varies the step",
        )
        self.c = coupling
        self.t_ns = t0_ns
        self.h_ns = self.initial_ns
        self._units = list(coupling.slaves.values())
        # the coupling signals are short lists of floats: numpy's per-call overhead would
        # cost more than the arithmetic at this size
        self.u = coupling.settle().tolist()
        nominal = [1.0] * coupling.n if nominal is None else [float(x) for x in nominal]
        self.scale = [max(a, abs(b)) for a, b in zip(nominal, self.u, strict=True)]
        self.slope = None  # du/dt of the last accepted step
        self.curvature = None  # and the divided difference of the last two slopes
        self.last_h = None
        self._after_event = False
        self._third = None  # the last step's cubics, per Hermite pair (see _error)
        self._step_thirds = None  # this step's, as _error measured them
        self._err_prev = 0.0
        self._plan = None  # (recording time, step): the split of the way to it
        self.gap = coupling.gap_values()
        self._contact = tuple(g < 0 for g in self.gap)  # which indicators are in contact
        self.rates = coupling.gap_rates()  # the indicators' rates (NaN: none)
        self._checked = self.c.predicted.tolist()
        self._defects = None  # the first guess's recent misses (_Defects)
        self._plain = None

    def _step_tolerance(self):
        """The tolerance of the coming step's line inputs: ``contact_tolerance`` while any
        unit is in contact (an event indicator below zero), where the coupling forces
        change fastest and the ``O(h^2)`` error of a line moves the impact, else
        ``tolerance``. Hermite pairs (``O(h^4)``) are held to ``tolerance`` throughout."""
        if self.contact_tolerance is not None and any(self._contact):
            return self.contact_tolerance
        return self.tolerance

    # -- transaction helpers ---------------------------------------------------------------
    def _save(self):
        return [s.get_state() for s in self._units]

    def _restore(self, states):
        for s, st in zip(self._units, states, strict=True):
            s.set_state(st)

    def _free(self, states):
        for s, st in zip(self._units, states, strict=True):
            s.free_state(st)

    def _try(self, states, h_ns):
        """An iterated step of h from the saved states; returns (u_end, prediction) or
        None when a unit discards it."""
        t, h = self.t_ns / NS, h_ns / NS
        u0, checked = self.u, self._checked
        if self.slope is None:
            pred = list(u0)
        else:
            pred = [a + s * h for a, s in zip(u0, self.slope, strict=True)]
        if self.curvature is None:
            guess = list(pred)
        else:  # the first guess: the parabola through the last three accepted points
            w = h * (h + self.last_h)
            guess = [p + c * w for p, c in zip(pred, self.curvature, strict=True)]
        if self._third is not None:  # a Hermite pair: the last step's cubic, continued
            for (i, j), (a, d3) in zip(self.c.hermite, self._ends, strict=True):
                guess[i] = u0[i] + h * (u0[j] + h * (0.5 * a + h * d3 / 6.0))
                guess[j] = u0[j] + h * (a + 0.5 * h * d3)
        self._plain = (h_ns, guess)
        if self._defects is not None and self._defects.h_ns == h_ns:
            guess = self._defects.corrected(guess, self._checked)
        key = (h_ns, self._contact)
        solver = self._secants.get(key) if self.accelerate else None
        self._learnt = None
        last = None  # (guess, end) of the last pass
        for it in range(self.max_iterations):
            if it:
                self._restore(states)
            end = list(guess)
            if not self.c.sweep(t, h, u0, end, self.interpolate, self.curvature):
                self.stats.discarded += 1
                return None
            self.stats.iterations += 1
            if self._converged(guess, end):
                return end, pred
            if not self.accelerate or not checked:
                guess = end
                continue
            g = [guess[i] for i in checked]
            e = [end[i] for i in checked]
            if solver is None:
                solver = _Secant(len(checked))
            if last is not None:
                solver = solver.updated(np.subtract(g, last[0]), np.subtract(e, last[1]))
                self._learnt = key, solver
            last = g, e
            step = solver.correction([b - a for a, b in zip(g, e, strict=True)])
            guess = list(end)
            for k, i in enumerate(checked):
                guess[i] = g[k] + step[k]
        return None

    def _converged(self, guess, end):
        """Whether a pass moved every predicted input by no more than ``iteration_tol``
        (relative to each signal's scale)."""
        scale, tol = self.scale, self.iteration_tol
        for i in self._checked:
            if abs(end[i] - guess[i]) > tol * scale[i]:
                return False
        return True

    def _error(self, u1, pred, h_ns):
        """The coupling error of the step, relative to each signal's scale and to the
        tolerance that applies to it (:meth:`_step_tolerance`), so the step is accepted
        below 1; the first step has no history and is taken as it is.

        * A line input: ~ the error of a line through the step, ``|u1 - linear
          prediction| / 8`` (``u'' h^2 / 8``).
        * A Hermite pair (a value and its derivative into one unit,
          :attr:`Coupling.hermite`): the cubic's error ``|u^(4)| h^4 / 384``, with
          ``u^(4)`` the divided difference of the third derivatives of this step's cubic
          and the last one's; after an event (no last cubic on this side of it)
          ``|u'''| / h``, which assumes the third derivative changes by its own size
          within one step.
        """
        self._step_thirds = None
        if self.slope is None or self.c.n == 0:
            return 0.0
        scale = self.scale
        err = 0.0
        if self.c.line:
            err = max(abs(u1[i] - pred[i]) / scale[i] for i in self.c.line) / 8.0
            err /= self._step_tolerance()
        if self.c.hermite:
            h = h_ns / NS
            last = self._third
            self._step_thirds = thirds = self._thirds(u1, h)
            for i, d3 in thirds.items():
                if last is None:
                    d4 = abs(d3) / h
                else:
                    d4 = abs(d3 - last[i]) / (0.5 * (h + self.last_h))
                err = max(err, d4 * h**4 / 384.0 / scale[i] / self.tolerance)
        return err

    def _thirds(self, u1, h):
        """The third derivative of each Hermite pair's cubic over the step."""
        u0 = self.u
        return {
            i: 6.0 * (2.0 * (u0[i] - u1[i]) / h + u0[j] + u1[j]) / (h * h)
            for i, j in self.c.hermite
        }

    # -- the step --------------------------------------------------------------------------
    def step(self, limit_ns: int):
        """One accepted step ending at or before ``limit_ns``; returns the events found."""
        states = self._save()
        try:
            while True:
                h_ns = self._length(limit_ns)
                result = self._try(states, h_ns)
                if result is None:
                    self._restore(states)
                    if h_ns <= self.min_ns:
                        raise UnitError(
                            "master",
                            "step",
                            self.t_ns / NS,
                            h_ns / NS,
                            "no convergence of the coupling at the minimum step",
                        )
                    self.h_ns = max(self.min_ns, h_ns // 2)
                    continue
                u1, pred = result
                err = self._error(u1, pred, h_ns)
                if err > 1.0 and h_ns > self.min_ns:
                    self.stats.rejected_error += 1
                    self._restore(states)
                    self.h_ns = max(self.min_ns, self.CONTROL.rejected(h_ns, 1.0, err))
                    continue
                gap = self.c.gap_values()
                crossed = _crossed(gap, self.gap)
                if crossed:
                    self.stats.rejected_event += 1
                    h_ns, u1, gap = self._locate(states, h_ns, u1, gap, crossed)
                    self._step_thirds = None  # _error measured the longer step
                    events = self._events(crossed, gap, h_ns)
                else:
                    events = []
                self._accept(h_ns, u1, gap, err, events)
                return events
        finally:
            self._free(states)

    def _length(self, limit_ns):
        """The trial step: never past the limit (a recording time), and the way to it split
        into equal steps no longer than the controller allows. The split is kept for the
        rest of the way once chosen (while the controller allows its step), so the step
        lengths of an interval are the same few values every time: the units reuse their
        transition matrices. A split made for a step less than half what the controller now
        allows is made again: the short steps after an impact would otherwise last until
        the limit (200,000 steps of 1 us over 0.2 s of a contact)."""
        rest = limit_ns - self.t_ns
        h = max(self.min_ns, min(self.h_ns, self.max_ns))
        plan = self._plan
        if plan is not None and plan[0] == limit_ns and plan[1] <= h < 2 * plan[1]:
            return min(plan[1], rest)
        if h >= rest:
            self._plan = None
            return rest
        n = -(-rest // h)
        step = -(-rest // n)
        self._plan = (limit_ns, step)
        return step

    def _locate(self, states, h_ns, u_hi, gap_hi, crossed):
        """The earliest crossing, located on the step length; the units end at the step
        that lands just past it. Returns that step, its end values and gaps.

        Where the indicator has its rate, each trial is the root of the cubic through the
        indicator's values and rates at the bracket's ends, aimed ``time_tol / 2`` past it,
        and a trial that has crossed with ``|gap| <= |rate| time_tol`` ends the search (the
        crossing lies within ``time_tol`` before it): mostly one or two trials. Without a
        rate, Illinois on the values.

        Where several indicators crossed, the search follows the one that crossed first: at
        the start the earliest by the line through each one's ends, and at a trial that has
        crossed another one by more than ``time_tol`` (by its rate) the search moves to it,
        so no earlier crossing is passed over."""
        j = min(crossed, key=lambda i: self.gap[i] / (self.gap[i] - gap_hi[i]))
        lo, hi = 0, h_ns
        gap_lo, rate_lo, rate_hi = self.gap, self.rates, self.c.gap_rates()
        best, last = (h_ns, u_hi, gap_hi), h_ns
        side = 0
        f_lo, f_hi = gap_lo[j], gap_hi[j]
        tol_ns, tol = self.time_tol_ns, self.time_tol_ns / NS
        while hi - lo > tol_ns:
            x = None
            if math.isfinite(rate_lo[j]) and math.isfinite(rate_hi[j]):
                span = (hi - lo) / NS
                s = _hermite_root(gap_lo[j], rate_lo[j] * span, gap_hi[j], rate_hi[j] * span)
                x = lo + int(round(s * (hi - lo))) + tol_ns // 2
                if not lo < x < hi:
                    x = None
            if x is None:  # Illinois
                x = int(round(hi - f_hi * (hi - lo) / (f_hi - f_lo))) if f_hi != f_lo else 0
                if not lo < x < hi:
                    x = (lo + hi) // 2
            self._restore(states)
            result = self._try(states, x)
            if result is None:
                raise UnitError(
                    "master",
                    "event location",
                    self.t_ns / NS,
                    x / NS,
                    "a unit discarded a step while locating an event",
                )
            last = x
            gap, rates = self.c.gap_values(), self.c.gap_rates()
            now = _crossed(gap, self.gap)
            if now:  # the earliest crossing is before x
                if j not in now:
                    j = now[0]
                    f_lo = gap_lo[j]
                hi, f_hi, rate_hi, gap_hi, best = x, gap[j], rates, gap, (x, result[0], gap)
                if side == -1:
                    f_lo *= 0.5
                side = -1
                if abs(gap[j]) <= abs(rates[j]) * tol:  # NaN (no rate): never
                    # another indicator crossed more than time_tol before x: follow it
                    earlier = [i for i in now if i != j and not abs(gap[i]) <= abs(rates[i]) * tol]
                    if not earlier:
                        break
                    j = max(earlier, key=lambda i: abs(gap[i] / rates[i]) if rates[i] else 0.0)
                    f_lo, f_hi, side = gap_lo[j], gap[j], 0
            else:
                lo, gap_lo, f_lo, rate_lo = x, gap, gap[j], rates
                if side == 1:
                    f_hi *= 0.5
                side = 1
        if last != best[0]:
            self._restore(states)
            result = self._try(states, best[0])
            best = (best[0], result[0], self.c.gap_values())
        return best

    def _events(self, crossed, gap, h_ns):
        t = (self.t_ns + h_ns) / NS
        rates = self.c.gap_rates()
        now = _crossed(gap, self.gap)
        gaps = self.c.gaps
        return [Event(t, gaps[i][0], +1 if gap[i] < 0 else -1, rates[i], gaps[i][1]) for i in now]

    def _accept(self, h_ns, u1, gap, err, events=()):
        h = h_ns / NS
        slope = [(a - b) / h for a, b in zip(u1, self.u, strict=True)]
        if self.slope is not None and not events and not self._after_event:
            w = h + self.last_h
            self.curvature = [(a - b) / w for a, b in zip(slope, self.slope, strict=True)]
        else:  # a kink at an event: no curvature across it
            self.curvature = None
        if self._learnt is not None:  # what the accepted step taught the secant model
            self._secants[self._learnt[0]] = self._learnt[1]
            self._learnt = None
        self._after_event = bool(events)
        if self.predict_misses and self._checked:
            plain_h, plain = self._plain
            if events or plain_h != h_ns:
                self._defects = None
            else:
                if self._defects is None or self._defects.h_ns != h_ns:
                    self._defects = _Defects(h_ns, len(self._checked))
                self._defects.add([u1[i] - plain[i] for i in self._checked])
        # the cubic's third derivatives are compared from step to step, not across an event
        if events or not self.c.hermite:
            self._third = None
        else:  # as _error found them: without an event the step is the one it measured
            self._third = self._step_thirds or self._thirds(u1, h)
        if self._third is not None:  # each cubic's second and third derivative at the end
            u0 = self.u
            self._ends = [
                ((6.0 * (u0[i] - u1[i]) / h + 2.0 * u0[j] + 4.0 * u1[j]) / h, self._third[i])
                for i, j in self.c.hermite
            ]
        self.slope, self.last_h = slope, h
        self.u = list(u1)
        self.scale = [max(s, abs(a)) for s, a in zip(self.scale, u1, strict=True)]
        self.gap = gap
        self._contact = tuple([g < 0 for g in gap])
        self.rates = self.c.gap_rates()
        self.stats.steps.append((self.t_ns, h_ns))
        self.t_ns += h_ns
        self.stats.accepted += 1
        # the controller's proposal evolves from its own value: a step cut short by an event
        # or a recording point says nothing about the step the error allows
        grow = self.CONTROL.growth(1.0, err, self._err_prev)
        self._err_prev = err
        self.h_ns = max(self.min_ns, min(self.max_ns, int(self.h_ns * grow)))


class FixedStepAlgorithm:
    """Plain Jacobi at a fixed step with held inputs: no rollback, no events, first order.

    Needs no state support. The step is shortened only to land on a recording time or the
    stop time, and never when a unit declares
    ``canHandleVariableCommunicationStepSize="false"``: then those times must fall on the
    step grid."""

    def __init__(self, step: float):
        self.h_ns = int(round(step * NS))
        self.stats = Statistics()

    def setup(self, coupling: Coupling, t0_ns: int, nominal=None):
        self.c, self.t_ns = coupling, t0_ns
        self._fixed_only = [s.name for s in coupling.slaves.values() if not s.variable_step]
        self.u = coupling.settle()

    def step(self, limit_ns: int):
        h_ns = min(self.h_ns, limit_ns - self.t_ns)
        if h_ns != self.h_ns and self._fixed_only:
            raise CapabilityError(
                f"unit {self._fixed_only[0]!r} declares "
                'canHandleVariableCommunicationStepSize="false" and the step is '
                f"{self.h_ns / NS:g} s: the recording interval and the stop time must be "
                f"multiples of it (a step of {h_ns / NS:g} s would be needed at "
                f"t = {self.t_ns / NS:g} s)"
            )
        self.c.write(self.u)
        for s in self.c.slaves.values():
            if s.do_step(self.t_ns / NS, h_ns / NS) is StepResult.DISCARDED:
                raise UnitError(
                    s.name,
                    "fmi2DoStep",
                    self.t_ns / NS,
                    h_ns / NS,
                    "discarded a step; the fixed-step algorithm cannot retry",
                )
        self.u = self.c.read()
        self.t_ns += h_ns
        self.stats.accepted += 1
        return []

"""Master algorithms: the step as a transaction, event location, coupling error control.

:class:`EventLocatingAlgorithm` (the default) does every communication step as a
transaction over the whole co-simulation:

1. save every unit's FMU state and the master's own (time, predictor history);
2. Jacobi waveform iteration: coupling inputs are lines ``u0 + du tau`` over the step
   (value inputs plus their ``d<name>`` rate inputs where a unit has them); all units
   step, the end values are read, and the step is redone from the saved states until
   the end values change by less than ``iteration_tol`` (relative to each signal's
   scale);
3. the coupling error is estimated by how far the converged end values lie from the
   linear prediction made from the previous step (``~ u'' h^2``); above ``tolerance``
   the step is rejected and retried shorter, below it the next step grows;
4. a sign change of any unit's ``gap_indicator`` rejects the step; the crossing is
   located by the Illinois method on the step length to ``time_tol`` and the step
   lands just past it; the event (time, unit, direction, ``gap_rate``) is recorded.

Time is kept in integer nanoseconds, so the grid never drifts.

:class:`FixedStepAlgorithm` is the plain alternative for comparison: fixed step,
inputs held over the step, one pass (Jacobi) with no rollback and no events.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from orchestrator.slave import StepResult, UnitError

NS = 1_000_000_000


@dataclass
class Event:
    t: float
    unit: str
    direction: int  # +1: gap closes (contact starts), -1: opens
    rate: float


class Coupling:
    """Resolved connections: where each coupling signal comes from and goes to."""

    def __init__(self, system, slaves):
        self.slaves = slaves
        self.names = list(slaves)
        self.sources = []  # (slave, vr) per link
        self.links = []
        dst = {}
        for c in system.connections:
            src_slave, dst_slave = slaves[c.start_element], slaves[c.end_element]
            rate_name = "d" + c.end_connector
            rate_vr = dst_slave.vr(rate_name) if rate_name in dst_slave.variables else None
            self.links.append((c.start_element, c.start_connector, c.end_element, c.end_connector))
            self.sources.append((src_slave, src_slave.vr(c.start_connector)))
            dst.setdefault(c.end_element, []).append(
                (len(self.links) - 1, dst_slave.vr(c.end_connector), rate_vr)
            )
        # batched reads: per source slave, the links it feeds, in one raw call
        by_src = {}
        for i, (slave, vr) in enumerate(self.sources):
            by_src.setdefault(slave.name, (slave, [], []))
            by_src[slave.name][1].append(i)
            by_src[slave.name][2].append(vr)
        self._reads = [(np.array(idx), slave.port(vrs)) for slave, idx, vrs in by_src.values()]
        # batched writes: per destination, values (and rates where it has them) in one call
        self._writes = []
        for name, items in dst.items():
            idx = np.array([i for i, _, _ in items])
            ridx = np.array([i for i, _, r in items if r is not None], dtype=int)
            vrs = [vr for _, vr, _ in items] + [r for _, _, r in items if r is not None]
            self._writes.append((idx, ridx, slaves[name].port(vrs)))
        self.gaps = [
            (
                name,
                s,
                s.vr("gap_indicator"),
                s.vr("gap_rate") if "gap_rate" in s.variables else None,
            )
            for name, s in slaves.items()
            if "gap_indicator" in s.variables
        ]
        self._gap_ports = [s.port([vr]) for _, s, vr, _ in self.gaps]
        self.n = len(self.links)

    def read(self) -> np.ndarray:
        out = np.empty(self.n)
        for idx, port in self._reads:
            out[idx] = port.get()
        return out

    def write(self, u, du=None):
        for idx, ridx, port in self._writes:
            rates = np.zeros(len(ridx)) if du is None else du[ridx]
            port.set(np.concatenate([u[idx], rates]).tolist())

    def settle(self, max_passes=None):
        """Pass values along the connections until the sources stop changing (direct
        feedthrough); returns the settled source values."""
        u = self.read()
        for _ in range(max_passes or len(self.slaves) + 1):
            self.write(u)
            new = self.read()
            if np.array_equal(new, u):
                return new
            u = new
        return u

    def gap_values(self):
        return np.array([p.get()[0] for p in self._gap_ports])

    def gap_rates(self):
        return [s.get_real([r])[0] if r is not None else np.nan for _, s, _, r in self.gaps]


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
    """

    def __init__(
        self,
        tolerance=1e-4,
        *,
        max_step=1.0,
        min_step=1e-6,
        initial_step=None,
        time_tol=1e-6,
        iteration_tol=None,
        max_iterations=30,
        interpolate=True,
    ):
        self.tolerance = tolerance
        self.max_ns, self.min_ns = int(max_step * NS), max(1, int(min_step * NS))
        self.initial_ns = int((initial_step or max_step / 10) * NS)
        self.time_tol_ns = max(1, int(time_tol * NS))
        self.iteration_tol = iteration_tol if iteration_tol is not None else tolerance * 0.1
        self.max_iterations = max_iterations
        self.interpolate = interpolate
        self.stats = Statistics()

    def setup(self, coupling: Coupling, t0_ns: int, nominal=None):
        """``nominal``: a typical magnitude of each coupling signal (default 1 in SI units);
        errors are measured against the larger of it and the signal's running maximum."""
        self.c = coupling
        self.t_ns = t0_ns
        self.h_ns = self.initial_ns
        self.u = coupling.settle()
        nominal = np.ones(coupling.n) if nominal is None else np.asarray(nominal, float)
        self.scale = np.maximum(nominal, np.abs(self.u))
        self.slope = None  # du/dt of the last accepted step
        self.gap = coupling.gap_values()

    # -- transaction helpers ---------------------------------------------------------------
    def _save(self):
        return [s.get_state() for s in self.c.slaves.values()]

    def _restore(self, states):
        for s, st in zip(self.c.slaves.values(), states, strict=True):
            s.set_state(st)

    def _free(self, states):
        for s, st in zip(self.c.slaves.values(), states, strict=True):
            s.free_state(st)

    def _try(self, states, h_ns):
        """An iterated step of h from the saved states; returns (u_end, prediction) or
        None when a unit discards it."""
        t, h = self.t_ns / NS, h_ns / NS
        u0 = self.u
        pred = u0 + self.slope * h if self.slope is not None else u0.copy()
        u1 = pred
        for it in range(self.max_iterations):
            if it:
                self._restore(states)
            du = (u1 - u0) / h if self.interpolate else None
            self.c.write(u0, du)
            for s in self.c.slaves.values():
                if s.do_step(t, h) is StepResult.DISCARDED:
                    self.stats.discarded += 1
                    return None
            new = self.c.settle()
            self.stats.iterations += 1
            if np.max(np.abs(new - u1) / self.scale) <= self.iteration_tol:
                return new, pred
            u1 = new
        return None

    def _error(self, u1, pred):
        """~ the error of a line through the step: |u1 - linear prediction| / 8, relative.
        The first step has no prediction and is taken as it is."""
        if self.slope is None or self.c.n == 0:
            return 0.0
        return float(np.max(np.abs(u1 - pred) / self.scale)) / 8.0

    # -- the step --------------------------------------------------------------------------
    def step(self, limit_ns: int):
        """One accepted step ending at or before ``limit_ns``; returns the events found."""
        states = self._save()
        try:
            while True:
                # never past the limit (a recording time): a last sliver is taken as it is
                h_ns = min(max(self.min_ns, min(self.h_ns, self.max_ns)), limit_ns - self.t_ns)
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
                err = self._error(u1, pred)
                if err > self.tolerance and h_ns > self.min_ns:
                    self.stats.rejected_error += 1
                    self._restore(states)
                    self.h_ns = max(
                        self.min_ns, int(h_ns * max(0.2, 0.8 * (self.tolerance / err) ** 0.5))
                    )
                    continue
                gap = self.c.gap_values()
                crossed = np.flatnonzero(np.sign(gap) * np.sign(self.gap) < 0)
                if crossed.size:
                    self.stats.rejected_event += 1
                    h_ns, u1, gap = self._locate(states, h_ns, u1, gap, crossed)
                    events = self._events(crossed, gap, h_ns)
                else:
                    events = []
                self._accept(h_ns, u1, gap, err)
                return events
        finally:
            self._free(states)

    def _locate(self, states, h_ns, u_hi, gap_hi, crossed):
        """Illinois on the step length for the earliest crossing; the units end at the step
        that lands just past it. Returns that step, its end values and gaps."""
        j = crossed[0]
        lo, hi = 0, h_ns
        gap_lo = self.gap
        best, last = (h_ns, u_hi, gap_hi), h_ns
        side = 0
        f_lo, f_hi = gap_lo[j], gap_hi[j]
        while hi - lo > self.time_tol_ns:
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
            gap = self.c.gap_values()
            now = np.flatnonzero(np.sign(gap) * np.sign(self.gap) < 0)
            if now.size:  # the earliest crossing is before x
                if j not in now:
                    j = now[0]
                    f_lo = gap_lo[j]
                hi, f_hi, best = x, gap[j], (x, result[0], gap)
                if side == -1:
                    f_lo *= 0.5
                side = -1
            else:
                lo, gap_lo, f_lo = x, gap, gap[j]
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
        now = np.flatnonzero(np.sign(gap) * np.sign(self.gap) < 0)
        return [Event(t, self.c.gaps[i][0], +1 if gap[i] < 0 else -1, rates[i]) for i in now]

    def _accept(self, h_ns, u1, gap, err):
        h = h_ns / NS
        self.slope = (u1 - self.u) / h
        self.u = u1
        self.scale = np.maximum(self.scale, np.abs(u1))
        self.gap = gap
        self.stats.steps.append((self.t_ns, h_ns))
        self.t_ns += h_ns
        self.stats.accepted += 1
        # the controller's proposal evolves from its own value: a step cut short by an event
        # or a recording point says nothing about the step the error allows
        grow = min(1.5, 0.8 * (self.tolerance / err) ** 0.5) if err > 0 else 1.5
        self.h_ns = max(self.min_ns, min(self.max_ns, int(self.h_ns * max(grow, 0.2))))


class FixedStepAlgorithm:
    """Plain Jacobi at a fixed step with held inputs: no rollback, no events, first order."""

    def __init__(self, step: float):
        self.h_ns = int(round(step * NS))
        self.stats = Statistics()

    def setup(self, coupling: Coupling, t0_ns: int, nominal=None):
        self.c, self.t_ns = coupling, t0_ns
        self.u = coupling.settle()

    def step(self, limit_ns: int):
        h_ns = min(self.h_ns, limit_ns - self.t_ns)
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

"""Master algorithms: the step as a transaction, event location, coupling error control.

:class:`EventLocatingAlgorithm` (the default) does every communication step as a
transaction over the whole co-simulation:

1. save every unit's FMU state and the master's own (time, predictor history);
2. Gauss-Seidel waveform iteration: the units are stepped one after the other, in the
   system file's order (:meth:`Coupling.set_order` changes it); a unit's coupling inputs
   are lines over the step from their start values to their end values (value inputs
   plus their ``d<name>`` rate inputs where a unit has them): the end values of units
   already stepped in this pass, a prediction for the others (the parabola through the
   last three accepted points). The step is redone from the saved states until the
   predicted end values change by less than ``iteration_tol`` (relative to each
   signal's scale). With the barge first, the deck sees the barge's own motion and only
   the DSU force is predicted: two passes per step, mostly;
3. the coupling error is estimated by how far the converged end values lie from the
   line through the previous step (``~ u'' h^2 / 8``, the error of a line over the
   step); above ``tolerance`` the step is rejected and retried shorter, below it a PI
   controller sets the next one;
4. a sign change of any unit's ``gap_indicator`` rejects the step; the crossing is
   located by the Illinois method on the step length to ``time_tol`` and the step
   lands just past it; the event (time, unit, direction, ``gap_rate``) is recorded.

Steps never pass a recording time; the way to it is split into equal steps, so step
lengths repeat and the units reuse their transition matrices. Each unit is read once
after each step, in one call, for everything the master and its observers need; units
whose outputs feed inputs through (declared in the model description) have their
inputs set to the end values first. Time is kept in integer nanoseconds, so the grid
never drifts.

:class:`FixedStepAlgorithm` is the plain alternative for comparison: fixed step,
inputs held over the step, one pass (Jacobi) with no rollback and no events.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from floatover_fmu.errors import FloatoverError
from orchestrator.slave import StepResult, UnitError

NS = 1_000_000_000
DEFAULT_TOLERANCE = 1e-3  # coupling error per step, relative to each signal's scale


class CapabilityError(FloatoverError, ValueError):
    """A unit lacks a capability the algorithm needs (a flag of its model description)."""


def _require(coupling, flag, attribute, why):
    for s in coupling.slaves.values():
        if not getattr(s, attribute):
            raise CapabilityError(
                f'unit {s.name!r} declares {flag}="false": {why}; run it with --algorithm fixed'
            )


@dataclass
class Event:
    t: float
    unit: str
    direction: int  # +1: gap closes (contact starts), -1: opens
    rate: float


class Coupling:
    """Resolved connections: where each coupling signal comes from and goes to.

    After every step each unit is read once, in one call, for everything the master
    needs from it (coupling sources, gap indicators and their rates). Outputs that feed
    inputs through (the ``dependencies`` of the model description's ``ModelStructure``;
    an output without that attribute may depend on every input) are read only after
    their unit's inputs were set to the values at the end of the step, units in the
    order of their feedthrough. Where that order has a cycle (an algebraic loop), values
    are passed around until they stop changing.
    """

    def __init__(self, system, slaves):
        self.slaves = slaves
        self.names = list(slaves)
        self.links = [
            (c.start_element, c.start_connector, c.end_element, c.end_connector)
            for c in system.connections
        ]
        self.n = len(self.links)
        for a, x, b, y in self.links:
            if "String" in (slaves[a].key(x)[0], slaves[b].key(y)[0]):
                raise CapabilityError(
                    f"connection {a}.{x} -> {b}.{y}: String connections are not supported "
                    "(the master's coupling signals are numbers)"
                )
        # units with a gap indicator, and whether they have its rate too
        self.gaps = [
            (name, "gap_rate" in s.variables)
            for name, s in slaves.items()
            if "gap_indicator" in s.variables
        ]
        # writes: per destination, values (and rates where it has them) in one call, and
        # the values alone for the feedthrough pass after a step
        dst = {}
        for i, (_, _, b, var) in enumerate(self.links):
            dest = slaves[b]
            rate = "d" + var
            rate_vr = dest.key(rate) if rate in dest.variables else None
            dst.setdefault(b, []).append((i, dest.key(var), rate_vr))
        self._writes, self._values = {}, {}
        for name, items in dst.items():
            idx = np.array([i for i, _, _ in items], dtype=int)
            ridx = np.array([i for i, _, r in items if r is not None], dtype=int)
            vrs = [vr for _, vr, _ in items] + [r for _, _, r in items if r is not None]
            self._writes[name] = (idx, ridx, slaves[name].port(vrs))
            self._values[name] = (idx, slaves[name].port([vr for _, vr, _ in items]))
        self._written = {
            name: {vr for _, vr, _ in items} | {r for _, _, r in items if r is not None}
            for name, items in dst.items()
        }
        self._observed = []
        self.order = self.names
        self._build_reads()

    def observe(self, variables) -> list:
        """Read ``[(unit, variable)]`` too, in the same call as the rest, after every step;
        returns their positions in :attr:`values` (observers read them from there)."""
        self._observed.extend(variables)
        self._build_reads()
        self.settle()  # the new reads start with the values now
        return [self._observed_y[(u, v)] for u, v in variables]

    @property
    def values(self) -> list:
        """Everything read after the last step (or settle), unit by unit."""
        return self._y

    def _build_reads(self):
        slaves = self.slaves
        reads = {name: [] for name in slaves}  # what is read from each unit: one port each

        def slot(name, var):
            vr = slaves[name].key(var)
            if vr not in reads[name]:
                reads[name].append(vr)
            return name, reads[name].index(vr)

        link_slots = [slot(a, b) for a, b, _, _ in self.links]
        gap_slots = [slot(name, "gap_indicator") for name, *_ in self.gaps]
        rate_slots = [slot(name, "gap_rate") if has_rate else None for name, has_rate in self.gaps]
        observed_slots = [slot(u, v) for u, v in self._observed]
        offset, self._reads = {}, {}
        total = 0
        for name, vrs in reads.items():
            offset[name] = total
            total += len(vrs)
            if vrs:
                self._reads[name] = (offset[name], offset[name] + len(vrs), slaves[name].port(vrs))
        self._y = [0.0] * total

        def flat(slots):
            return np.array([offset[n] + i for n, i in slots], dtype=int)

        self._link_y = flat(link_slots)
        self._gap_y = flat(gap_slots)
        self._gap_list = self._gap_y.tolist()
        self._link_list = self._link_y.tolist()
        self._rate_y = [None if r is None else offset[r[0]] + r[1] for r in rate_slots]
        self._observed_y = {
            key: offset[n] + i for key, (n, i) in zip(self._observed, observed_slots, strict=True)
        }
        self._through = self._feedthrough_units(reads)
        self._plan = self._feedthrough_plan(self._through)
        self.set_order(self.order)

    def _feedthrough_units(self, reads):
        through = set()
        for name, vrs in reads.items():
            deps = {
                (u.variable.type, u.variable.valueReference): u.dependencies
                for u in self.slaves[name].description.outputs
            }
            written = self._written.get(name, set())
            for vr in vrs:
                d = deps.get(vr, [])
                if (written if d is None else {(v.type, v.valueReference) for v in d}) & written:
                    through.add(name)
        return through

    def set_order(self, order):
        """The order of a Gauss-Seidel sweep (:meth:`sweep`): every unit, once. A link
        from a unit to one at or before it in the order carries a predicted value."""
        order = list(order)
        if sorted(order) != sorted(self.names):
            raise ValueError(f"order {order} must name each unit once: {self.names}")
        rank = {name: i for i, name in enumerate(order)}
        self.order = order
        self.predicted = np.array(
            [i for i, (a, _, b, _) in enumerate(self.links) if rank[a] >= rank[b]], dtype=int
        )
        self._sweep = []
        for name in order:
            write = self._writes.get(name)
            if write is not None:
                write = (write[0].tolist(), write[1].tolist(), write[2])
            values = self._values.get(name) if name in self._through else None
            if values is not None:
                values = (values[0].tolist(), values[1])
            read = self._reads.get(name)
            if read is not None:
                lo, hi, port = read
                out = [(i, int(k) - lo) for i, k in enumerate(self._link_y) if lo <= k < hi]
                read = (lo, hi, port, out)
            self._sweep.append((self.slaves[name], write, values, read))

    def _feedthrough_plan(self, through):
        """``(free units, feedthrough units in order)``, or None for a cycle."""
        free = [n for n in self._reads if n not in through]
        order, done = [], set()
        pending = [n for n in self._reads if n in through]
        while pending:
            ready = [
                n
                for n in pending
                if not any(a in through and a not in done for a, _, b, _ in self.links if b == n)
            ]
            if not ready:
                return None
            for n in ready:
                order.append(n)
                done.add(n)
                pending.remove(n)
        return free, order

    def _sources(self) -> np.ndarray:
        y = self._y
        return np.array([y[i] for i in self._link_list])

    def _read(self, name):
        lo, hi, port = self._reads[name]
        self._y[lo:hi] = port.get()

    def read(self) -> np.ndarray:
        """Every unit's outputs as they are (no inputs set): the coupling sources."""
        for name in self._reads:
            self._read(name)
        return self._sources()

    def write(self, u, du=None):
        for idx, ridx, port in self._writes.values():
            if ridx.size:
                rates = np.zeros(ridx.size) if du is None else du[ridx]
                port.set(np.concatenate([u[idx], rates]).tolist())
            else:
                port.set(u[idx].tolist())

    def _write_values(self, name, u):
        if name in self._values:
            idx, port = self._values[name]
            port.set(u[idx].tolist())

    def settle(self, max_passes=None):
        """The coupling sources at the end of a step, with the inputs of units whose
        outputs feed through set to the end values first; returns them."""
        if self._plan is not None:
            free, order = self._plan
            for name in free:
                self._read(name)
            for name in order:
                self._write_values(name, self._sources())
                self._read(name)
            return self._sources()
        u = self.read()
        for _ in range(max_passes or len(self.slaves) + 1):
            for name in self._values:
                self._write_values(name, u)
            new = self.read()
            if np.array_equal(new, u):
                return new
            u = new
        return u

    def sweep(self, t, h, u0, end, interpolate=True):
        """One Gauss-Seidel pass over a step of ``h`` from ``t`` [s]: each unit in turn gets
        its inputs as lines from ``u0`` to the end values (those of units already stepped
        in this pass, the guesses in ``end`` for the others), steps, and is read. ``u0``
        and ``end`` are lists (plain floats: quicker than numpy at this size); ``end`` is
        updated in place. Returns False when a unit discards the step."""
        y = self._y
        for slave, write, values, read in self._sweep:
            if write is not None:
                vidx, ridx, port = write
                if interpolate:
                    port.set([u0[i] for i in vidx] + [(end[i] - u0[i]) / h for i in ridx])
                else:
                    port.set([u0[i] for i in vidx] + [0.0] * len(ridx))
            if slave.do_step(t, h) is StepResult.DISCARDED:
                return False
            if values is not None:  # outputs that feed inputs through: inputs at the end
                values[1].set([end[i] for i in values[0]])
            if read is not None:
                lo, hi, port, out = read
                got = port.get()
                y[lo:hi] = got
                for i, j in out:
                    end[i] = got[j]
        return True

    def gap_values(self) -> list:
        """The gap indicators as read by the last :meth:`settle` or :meth:`sweep`."""
        y = self._y
        return [y[i] for i in self._gap_list]

    def gap_rates(self):
        return [np.nan if i is None else self._y[i] for i in self._rate_y]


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
    """

    # step-size control: safety factor, largest growth per step, and the PI controller
    # (Gustafsson) that damps the step-size oscillation a ringing signal would cause
    SAFETY, GROW, PI = 0.9, 1.2, True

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
    ):
        self.tolerance = tolerance
        self.max_ns, self.min_ns = int(max_step * NS), max(1, int(min_step * NS))
        self.initial_ns = int((initial_step or max_step / 10) * NS)
        self.time_tol_ns = max(1, int(time_tol * NS))
        self.iteration_tol = iteration_tol if iteration_tol is not None else tolerance * 0.3
        self.max_iterations = max_iterations
        self.interpolate = interpolate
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
        self._err_prev = 0.0
        self.gap = coupling.gap_values()
        self._checked = self.c.predicted.tolist()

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
        u0, scale, checked = self.u, self.scale, self._checked
        if self.slope is None:
            pred = list(u0)
        else:
            pred = [a + s * h for a, s in zip(u0, self.slope, strict=True)]
        if self.curvature is None:
            guess = pred
        else:  # the first guess: the parabola through the last three accepted points
            w = h * (h + self.last_h)
            guess = [p + c * w for p, c in zip(pred, self.curvature, strict=True)]
        for it in range(self.max_iterations):
            if it:
                self._restore(states)
            end = list(guess)
            if not self.c.sweep(t, h, u0, end, self.interpolate):
                self.stats.discarded += 1
                return None
            self.stats.iterations += 1
            change = max((abs(end[i] - guess[i]) / scale[i] for i in checked), default=0.0)
            if change <= self.iteration_tol:
                return end, pred
            guess = end
        return None

    def _error(self, u1, pred):
        """~ the error of a line through the step: |u1 - linear prediction| / 8, relative.
        The first step has no prediction and is taken as it is."""
        if self.slope is None or self.c.n == 0:
            return 0.0
        return max(abs(a - b) / s for a, b, s in zip(u1, pred, self.scale, strict=True)) / 8.0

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
                err = self._error(u1, pred)
                if err > self.tolerance and h_ns > self.min_ns:
                    self.stats.rejected_error += 1
                    self._restore(states)
                    self.h_ns = max(
                        self.min_ns,
                        int(h_ns * max(0.2, self.SAFETY * (self.tolerance / err) ** 0.5)),
                    )
                    continue
                gap = self.c.gap_values()
                crossed = _crossed(gap, self.gap)
                if crossed:
                    self.stats.rejected_event += 1
                    h_ns, u1, gap = self._locate(states, h_ns, u1, gap, crossed)
                    events = self._events(crossed, gap, h_ns)
                else:
                    events = []
                self._accept(h_ns, u1, gap, err, events)
                return events
        finally:
            self._free(states)

    def _length(self, limit_ns):
        """The trial step: never past the limit (a recording time), and the rest of the way
        to it split into equal steps no longer than the controller allows. The fewest
        steps that fit, and step lengths that repeat (the rest is the same after each
        recording time), so the units' transition matrices are reused."""
        rest = limit_ns - self.t_ns
        h = max(self.min_ns, min(self.h_ns, self.max_ns))
        if h >= rest:
            return rest
        n = -(-rest // h)
        return -(-rest // n)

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
            now = _crossed(gap, self.gap)
            if now:  # the earliest crossing is before x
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
        now = _crossed(gap, self.gap)
        return [Event(t, self.c.gaps[i][0], +1 if gap[i] < 0 else -1, rates[i]) for i in now]

    def _accept(self, h_ns, u1, gap, err, events=()):
        h = h_ns / NS
        slope = [(a - b) / h for a, b in zip(u1, self.u, strict=True)]
        if self.slope is not None and not events and not self._after_event:
            w = h + self.last_h
            self.curvature = [(a - b) / w for a, b in zip(slope, self.slope, strict=True)]
        else:  # a kink at an event: no curvature across it
            self.curvature = None
        self._after_event = bool(events)
        self.slope, self.last_h = slope, h
        self.u = list(u1)
        self.scale = [max(s, abs(a)) for s, a in zip(self.scale, u1, strict=True)]
        self.gap = gap
        self.stats.steps.append((self.t_ns, h_ns))
        self.t_ns += h_ns
        self.stats.accepted += 1
        # the controller's proposal evolves from its own value: a step cut short by an event
        # or a recording point says nothing about the step the error allows
        if self.PI and err > 0 and self._err_prev > 0:
            grow = (
                self.SAFETY
                * (self.tolerance / err) ** 0.35
                * (self._err_prev / self.tolerance) ** 0.2
            )
        else:
            grow = self.SAFETY * (self.tolerance / err) ** 0.5 if err > 0 else self.GROW
        grow = min(self.GROW, grow)
        self._err_prev = err
        self.h_ns = max(self.min_ns, min(self.max_ns, int(self.h_ns * max(grow, 0.2))))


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

"""Resolved connections of a co-simulation: where each coupling signal comes from and goes
to, and the reads and writes that move them, as plans with names.

The master algorithms (:mod:`orchestrator.master.algorithm`) step the units; this module only
reads, writes and orders them. No physics.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from floatover_fmu.errors import FloatoverError
from orchestrator.master.slave import Port, Slave, StepResult


class CapabilityError(FloatoverError, ValueError):
    """A unit lacks a capability the algorithm needs (a flag of its model description)."""


class Write(NamedTuple):
    """The inputs of one unit set in one call: link indices of the values, of the rates
    (``d<name>`` inputs of a unit that does not interpolate its inputs), and the port; the
    inputs' derivatives of a unit that interpolates its inputs (``canInterpolateInputs``),
    sent in one ``fmi2SetRealInputDerivatives`` call (:class:`Derivatives`; None: the unit
    takes none); and ``(position in values, link)`` of each input the unit holds over a
    step (neither a rate nor a derivative: FMI's default)."""

    values: list
    rates: list
    port: Port
    derivatives: Derivatives | None = None
    held: list = []


class Derivatives(NamedTuple):
    """What a unit that interpolates its inputs gets over a step through the standard call:
    each line link's slope (order 1), and, for each Hermite pair ``(value link, derivative
    link)``, the Taylor coefficients at the step's start of the cubic through both links'
    values at both ends: orders 1 to 3 of the value, 1 and 2 of its derivative
    (:meth:`values`); ``port`` sends them in that order."""

    lines: list
    cubics: list
    port: object

    def values(self, u0, end, h):
        out = [(end[i] - u0[i]) / h for i in self.lines]
        for i, j in self.cubics:
            b, d = u0[j], end[j]
            m = (end[i] - u0[i]) / h
            second = (6.0 * m - 4.0 * b - 2.0 * d) / h
            third = (6.0 * (b + d) - 12.0 * m) / (h * h)
            out += (b, second, third, second, third)
        return out


class EndValues(NamedTuple):
    """The value inputs alone (no rates) of a unit whose outputs feed through."""

    links: list
    port: Port


class Read(NamedTuple):
    """What is read from one unit in one call: its slice ``[lo, hi)`` of
    :attr:`Coupling.values`, the port, and ``(link, position)`` of each coupling source
    in the read."""

    lo: int
    hi: int
    port: Port
    sources: list


class SweepStep(NamedTuple):
    """One unit's part of a Gauss-Seidel pass: write its inputs, step, set the end values
    of inputs its outputs depend on (``end_values``; after a step with rates, the inputs
    the unit does not advance itself: ``after_rates``), read it; ``probe``: the unit holds
    inputs its outputs depend on, and may compute those outputs in its step (see
    :meth:`Coupling.sweep`)."""

    slave: Slave
    write: Write | None
    end_values: EndValues | None
    after_rates: EndValues | None
    read: Read | None
    probe: bool = False


#: the sub-steps in which a unit that holds inputs is stepped over one communication step,
#: each with its inputs' mean over it (:meth:`Coupling.sweep`): a held value's error over a
#: step is third order in its length, so four sub-steps cut it 64 times for four calls of
#: the unit, where four communication steps would step every unit four times
HELD_SUBSTEPS = 4

#: the step [s] by which a unit whose outputs lag its held inputs is advanced, with its
#: inputs at the step's end, to read its outputs there (:meth:`Coupling.sweep`); its
#: state is restored after. Its outputs move by their rate times this: 1 N for a force
#: changing by 1e9 N/s
PROBE_STEP = 1e-9


class FeedthroughPlan(NamedTuple):
    """Units read as they are, then units whose outputs feed through, in dependency order."""

    free: list
    ordered: list


def event_indicators(variables) -> list:
    """A unit's event indicators: every variable named ``gap_indicator`` or
    ``gap_indicator_<suffix>`` (contact while < 0), each with its rate ``gap_rate`` or
    ``gap_rate_<suffix>`` when the unit has it (else None); in name order."""
    out = []
    for name in sorted(variables):
        if name == "gap_indicator" or name.startswith("gap_indicator_"):
            rate = "gap_rate" + name[len("gap_indicator") :]
            out.append((name, rate if rate in variables else None))
    return out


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
        # Hermite pairs: (value link, derivative link) into inputs a unit declares it takes
        # as a cubic Hermite (orchestrator.master.slave.hermite_inputs); every other link is a line
        into = {(b, y): i for i, (_, _, b, y) in enumerate(self.links)}
        self.hermite = [
            (i, into[(b, d)])
            for i, (_, _, b, y) in enumerate(self.links)
            if (d := getattr(slaves[b], "hermite", {}).get(y)) is not None and (b, d) in into
        ]
        paired = {i for pair in self.hermite for i in pair}
        self.line = [i for i in range(self.n) if i not in paired]
        for b, y in into:
            d = getattr(slaves[b], "hermite", {}).get(y)
            if d is not None and (b, d) not in into:
                import warnings

                warnings.warn(
                    f"{b}.{y} is connected but its derivative {b}.{d} is not: the unit takes "
                    f"{y} as the cubic with derivative {d} = 0 at both ends of every step "
                    "(connect a line input instead, or the derivative too)",
                    stacklevel=2,
                )
        # every event indicator: (unit, indicator, its rate or None), see event_indicators;
        # of a component whose connectors the system lists, those it lists (its interface
        # in this system: a unit built for several DOF sets has indicators this one never
        # uses)
        self.gaps = []
        for name, s in slaves.items():
            comp = system.components.get(name)
            listed = comp.connectors if comp is not None else None
            for indicator, rate in event_indicators(s.variables):
                if listed and indicator not in listed:
                    continue
                self.gaps.append((name, indicator, rate if not listed or rate in listed else None))
        # writes: per destination, values (and rates where it has them) in one call, and
        # the values alone for the feedthrough pass after a step. A unit that interpolates
        # its inputs gets every Real input's derivatives through the standard call
        # (floatover's loader sets its rate inputs from them); the rate inputs (d<name>) of
        # any other unit are set with the values
        dst = {}
        for i, (_, _, b, var) in enumerate(self.links):
            dest = slaves[b]
            rate = "d" + var
            interpolates = getattr(dest, "interpolates_inputs", False)
            rate_vr = dest.key(rate) if rate in dest.variables and not interpolates else None
            dst.setdefault(b, []).append((i, dest.key(var), rate_vr))
        pair_of = dict(self.hermite)
        derivative_links = set(pair_of.values())
        self._writes, self._values, self._moved = {}, {}, {}
        for name, items in dst.items():
            idx = np.array([i for i, _, _ in items], dtype=int)
            ridx = np.array([i for i, _, r in items if r is not None], dtype=int)
            vrs = [vr for _, vr, _ in items] + [r for _, _, r in items if r is not None]
            derivatives = None
            if getattr(slaves[name], "interpolates_inputs", False):
                real = {i: vr[1] for i, vr, _ in items if vr[0] == "Real"}
                lines = [i for i in real if i not in pair_of and i not in derivative_links]
                cubics = [(i, pair_of[i]) for i in real if i in pair_of]
                refs = [real[i] for i in lines]
                orders = [1] * len(lines)
                for i, j in cubics:
                    refs += [real[i]] * 3 + [real[j]] * 2
                    orders += [1, 2, 3, 1, 2]
                if refs:
                    derivatives = Derivatives(
                        lines, cubics, slaves[name].derivative_port(refs, orders)
                    )
            self._writes[name] = Write(
                idx,
                ridx,
                slaves[name].port(vrs),
                derivatives,
                []
                if derivatives is not None
                else [
                    (k, i) for k, (i, vr, r) in enumerate(items) if r is None and vr[0] == "Real"
                ],
            )
            self._values[name] = EndValues(idx, slaves[name].port([vr for _, vr, _ in items]))
            # after a step with rates a unit's advanced inputs are at their end values
            # already (orchestrator.master.slave.advanced_inputs): only the others are set then
            moved = getattr(slaves[name], "advanced", set())
            if moved:
                rest = [(i, vr) for i, vr, _ in items if self.links[i][3] not in moved]
                self._moved[name] = (
                    EndValues(
                        np.array([i for i, _ in rest], dtype=int),
                        slaves[name].port([vr for _, vr in rest]),
                    )
                    if rest
                    else None
                )
        self._written = {
            name: {vr for _, vr, _ in items} | {r for _, _, r in items if r is not None}
            for name, items in dst.items()
        }
        self._observed = []
        #: per unit that holds inputs its outputs depend on: whether its outputs lag them
        #: (computed in its step from the held values), None while not yet seen
        self.lagging = {}
        #: per unit that holds inputs: the sub-steps it is stepped in (1: memoryless, its
        #: outputs a law of its inputs), None while not yet seen (:meth:`sweep`)
        self.substeps = {}
        self.order = self.names
        self._build_reads()
        self._say_undeclared_dependencies()

    def _say_undeclared_dependencies(self):
        """One line per unit with connected inputs whose coupling outputs declare no
        ``dependencies`` (FMI's default: each may depend on every input): the master then
        sets its inputs to the step's end before it reads them, every step."""
        undeclared = {}
        for a, x, _, _ in self.links:
            if a not in self._written:
                continue
            deps = {u.variable.name: u.dependencies for u in self.slaves[a].description.outputs}
            if x in deps and deps[x] is None:
                undeclared.setdefault(a, set()).add(x)
        for name, outputs in undeclared.items():
            import warnings

            warnings.warn(
                f"unit {name!r} declares no dependencies for its outputs "
                f"{', '.join(sorted(outputs))}: the master takes each to depend on every "
                "input and sets the inputs to the step's end before reading it, every step "
                "(the ModelStructure's dependencies, where an output depends on no input, "
                "save that pass)",
                stacklevel=3,
            )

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
        gap_slots = [slot(name, indicator) for name, indicator, _ in self.gaps]
        rate_slots = [slot(name, rate) if rate else None for name, _, rate in self.gaps]
        observed_slots = [slot(u, v) for u, v in self._observed]
        offset, self._reads = {}, {}
        total = 0
        for name, vrs in reads.items():
            offset[name] = total
            total += len(vrs)
            if vrs:
                self._reads[name] = Read(
                    offset[name], offset[name] + len(vrs), slaves[name].port(vrs), []
                )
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
                write = Write(
                    write.values.tolist(),
                    write.rates.tolist(),
                    write.port,
                    write.derivatives,
                    list(write.held),
                )
            values = self._values.get(name) if name in self._through else None
            after = self._moved.get(name, values) if name in self._through else None
            if values is not None:
                values = EndValues(values.links.tolist(), values.port)
            if after is not None:
                after = EndValues(after.links.tolist(), after.port)
            read = self._reads.get(name)
            if read is not None:
                lo, hi = read.lo, read.hi
                out = [(i, int(k) - lo) for i, k in enumerate(self._link_y) if lo <= k < hi]
                read = Read(lo, hi, read.port, out)
            probe = bool(
                write is not None
                and write.held
                and values is not None
                and read is not None
                and self.slaves[name].can_save_state
            )
            self._sweep.append(SweepStep(self.slaves[name], write, values, after, read, probe))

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
        return FeedthroughPlan(free, order)

    def _sources(self) -> np.ndarray:
        y = self._y
        return np.array([y[i] for i in self._link_list])

    def _read(self, name):
        read = self._reads[name]
        self._y[read.lo : read.hi] = read.port.get()

    def read(self) -> np.ndarray:
        """Every unit's outputs as they are (no inputs set): the coupling sources."""
        for name in self._reads:
            self._read(name)
        return self._sources()

    def write(self, u, du=None):
        for idx, ridx, port, *_ in self._writes.values():  # Write tuples (no derivatives)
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

    def sweep(self, t, h, u0, end, interpolate=True, curvature=None):
        """One Gauss-Seidel pass over a step of ``h`` from ``t`` [s]: each unit in turn gets
        its inputs as lines from ``u0`` to the end values (those of units already stepped
        in this pass, the guesses in ``end`` for the others), steps, and is read. ``u0``
        and ``end`` are lists (plain floats: quicker than numpy at this size); ``end`` is
        updated in place. Returns False when a unit discards the step.

        An input a unit holds over the step (no rate input, no input derivatives: FMI's
        default) is not held at its start value, which makes the unit's state first order
        in the step: the unit is stepped in :data:`HELD_SUBSTEPS` sub-steps, each holding
        the input's mean over it, of the parabola through the step's ends with the
        ``curvature`` (per link, half the second derivative) of the last accepted steps.
        The held values' integrals are then the input's to ``O(h^4)``, and what remains is
        the unit's own response over a sub-step, ``O(h^3)`` each. A unit whose outputs
        come out the same stepped once (a force law of its inputs, with no state) is
        stepped once from the first step that tells (:attr:`substeps`). A unit that holds inputs
        its outputs depend on, and computes those outputs in its step (from the last
        held values, behind the step's end), lags them; the first step in which its held
        inputs move tells (:attr:`lagging`), and from then on such a unit is advanced by
        :data:`PROBE_STEP` with its inputs at the step's end, read, and put back to its
        state after the step, so that its outputs are those at the step's end.
        ``interpolate=False`` (the fixed-step algorithm) holds every input at its start
        value over one step, as libcosim does."""
        y = self._y
        for slave, write, values, after, read, probe in self._sweep:
            held = None
            if write is not None:
                vidx, ridx, port, derivatives, holds = write
                if interpolate and holds:
                    n = self.substeps.get(slave.name)
                    if n is None and slave.can_save_state and read is not None:
                        n = self._measure_substeps(
                            slave, t, h, u0, end, write, curvature, values, read
                        )
                    held = self._held_steps(
                        slave, t, h, u0, end, write, curvature, n or HELD_SUBSTEPS
                    )
                    if held is None:
                        return False
                elif interpolate:
                    # the derivatives first: floatover's loader then sends the values with
                    # the rate inputs it sets from them, in one call into the unit
                    if derivatives is not None:
                        derivatives.port.set(derivatives.values(u0, end, h))
                    port.set([u0[i] for i in vidx] + [(end[i] - u0[i]) / h for i in ridx])
                else:
                    port.set([u0[i] for i in vidx] + [0.0] * len(ridx))
            if held is None and slave.do_step(t, h) is StepResult.DISCARDED:
                return False
            if interpolate:  # a unit's advanced inputs have moved to the end themselves
                values = after
            if values is not None:  # outputs that feed inputs through: inputs at the end
                values[1].set([end[i] for i in values[0]])
            if read is not None:
                lo, hi, port, out = read
                got = port.get()
                if probe and interpolate and self.lagging.get(slave.name) is not False:
                    got = self._probe(slave, t + h, port, got, held)
                y[lo:hi] = got
                for i, j in out:
                    end[i] = got[j]
        return True

    def _measure_substeps(self, slave, t, h, u0, end, write, curvature, values, read):
        """Whether a unit that holds inputs needs its sub-steps: stepped once and in
        :data:`HELD_SUBSTEPS` sub-steps from the same state, it is memoryless (a force law
        of its inputs: a contact, a linear mooring) where both give the same outputs, and
        is stepped once from then on (:attr:`substeps`). Returns the count to step it with
        now (None: the inputs did not move, nothing told)."""
        state = slave.get_state()
        try:
            outputs = []
            for n in (1, HELD_SUBSTEPS):
                slave.set_state(state)
                moved = self._held_steps(slave, t, h, u0, end, write, curvature, n)
                if moved is None:
                    return None
                if values is not None:
                    values[1].set([end[i] for i in values[0]])
                outputs.append(read.port.get())
        finally:
            slave.set_state(state)
            slave.free_state(state)
        if not any(moved):
            return None
        one, many = outputs
        same = all(abs(a - b) <= 1e-12 * (abs(a) + abs(b)) for a, b in zip(one, many, strict=True))
        self.substeps[slave.name] = 1 if same else HELD_SUBSTEPS
        return self.substeps[slave.name]

    def _held_steps(self, slave, t, h, u0, end, write, curvature, n):
        """Step a unit that holds inputs over ``[t, t + h]`` in ``n`` sub-steps
        (:meth:`sweep`); returns each held input's end value minus its last held value
        (what tells whether its outputs lag), or None when it discards a sub-step."""
        vidx, ridx, port, _, holds = write  # a unit that holds inputs takes no derivatives
        sent = [u0[i] for i in vidx]
        rates = [(end[i] - u0[i]) / h for i in ridx]
        for m in range(n):
            a, b = m / n, (m + 1) / n
            # the mean of u0 + s (u1 - u0) / h + c s (s - h) over s in [a h, b h]
            bend = (a * a + a * b + b * b) / 3.0 - 0.5 * (a + b)
            for k, i in holds:
                c = curvature[i] if curvature is not None else 0.0
                sent[k] = u0[i] + (end[i] - u0[i]) * 0.5 * (a + b) + c * h * h * bend
            port.set(sent + rates)
            if slave.do_step(t + a * h, h / n) is StepResult.DISCARDED:
                return None
        return [end[i] - sent[k] for k, i in holds]

    def _probe(self, slave, t_end, port, got, moved):
        """The outputs of a unit that may lag its held inputs, at the step's end: advanced
        by :data:`PROBE_STEP` with its inputs at the end, read, its state put back. Whether
        it lags is decided the first time its held inputs moved over a step (``moved``:
        end minus held value of each): by whether the probe's outputs differ from the
        plain read (a unit computing its outputs when read gives the same)."""
        known = self.lagging.get(slave.name)
        if known is None and not any(moved or ()):
            return got  # nothing moved: this step cannot tell
        state = slave.get_state()
        try:
            if slave.do_step(t_end, PROBE_STEP) is StepResult.DISCARDED:
                self.lagging[slave.name] = False
                return got
            probed = port.get()
        finally:
            slave.set_state(state)
            slave.free_state(state)
        if known is None:
            self.lagging[slave.name] = any(
                abs(a - b) > 1e-7 * (abs(a) + abs(b)) for a, b in zip(got, probed, strict=True)
            )
        return probed

    def gap_values(self) -> list:
        """The gap indicators as read by the last :meth:`settle` or :meth:`sweep`."""
        y = self._y
        return [y[i] for i in self._gap_list]

    def gap_rates(self):
        return [np.nan if i is None else self._y[i] for i in self._rate_y]

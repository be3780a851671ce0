"""The co-simulation loop: the algorithm steps, then the observers look. No physics."""

from __future__ import annotations

import contextlib
import math
import signal
import threading

from orchestrator.master.algorithm import NS, EventLocatingAlgorithm
from orchestrator.master.coupling import Coupling
from orchestrator.master.observers import StepObserver
from orchestrator.master.slave import Slave, UnitError, UnitTerminated
from orchestrator.master.system import System


class Execution:
    """A running co-simulation of an SSP system.

    Parameters
    ----------
    system : System
        From :func:`orchestrator.master.system.read_ssd`.
    algorithm : Algorithm
        :class:`~orchestrator.master.algorithm.EventLocatingAlgorithm` by default, or
        :class:`~orchestrator.master.algorithm.FixedStepAlgorithm`.
    observers : list of Observer
        :class:`~orchestrator.master.observers.Observer`; a
        :class:`~orchestrator.master.observers.StepObserver` is also called after every
        accepted step.
    parameters : dict, optional
        ``{unit: {name: value}}`` overriding the system file's parameter values.
    nominal : dict, optional
        ``{(unit, connector): magnitude}`` of coupling signals for the error control.
    """

    def __init__(
        self,
        system: System,
        algorithm=None,
        observers=(),
        *,
        parameters=None,
        start_time=0.0,
        nominal=None,
    ):
        self.system = system
        self.algorithm = algorithm or EventLocatingAlgorithm()
        self.observers = list(observers)
        self.slaves = {}
        try:
            for name, comp in system.components.items():
                params = {**comp.parameters, **(parameters or {}).get(name, {})}
                self.slaves[name] = Slave(comp.source, name, params)
            for s in self.slaves.values():
                s.initialize(start_time)
            self.coupling = Coupling(system, self.slaves)
            nominal_vec = None
            if nominal:
                nominal_vec = [
                    nominal.get((a, b), nominal.get((c, d), 1.0))
                    for a, b, c, d in self.coupling.links
                ]
            self.t0_ns = int(round(start_time * NS))
            self._nominal = nominal_vec
            self.algorithm.setup(self.coupling, self.t0_ns, nominal_vec)
        except BaseException:
            self.close()
            raise
        self._step_observers = [o for o in self.observers if isinstance(o, StepObserver)]
        #: the UnitTerminated that ended the run early, or None
        self.terminated = None
        self._recorded_ns = None
        self._interrupted = lambda: False
        for o in self.observers:
            o.start(self)

    @property
    def fmu_sha256(self) -> dict:
        """sha256 of each unit's ``.fmu`` file, as loaded."""
        return {name: s.sha256 for name, s in self.slaves.items()}

    @property
    def time(self) -> float:
        return self.algorithm.t_ns / NS

    def snapshot(self) -> dict:
        """Every unit's state now, serialized (``{unit: bytes}``): what :meth:`restore`
        takes, in this execution or in another one of the same system."""
        out = {}
        for name, s in self.slaves.items():
            state = s.get_state()
            try:
                out[name] = s.serialize_state(state)
            finally:
                s.free_state(state)
        return out

    def restore(self, states: dict):
        """Set every unit to a :meth:`snapshot` (taken at this execution's start time, in
        an execution of the same system) and start the algorithm from there."""
        for name, data in states.items():
            s = self.slaves[name]
            state = s.deserialize_state(data)
            try:
                s.set_state(state)
            finally:
                s.free_state(state)
        self.algorithm.setup(self.coupling, self.t0_ns, self._nominal)

    def step(self, limit_ns):
        events = self.algorithm.step(limit_ns)
        if events:
            for o in self.observers:
                o.events(events)
        if self._step_observers:
            t = self.time
            for o in self._step_observers:
                o.step(t, self)
        return events

    def simulate_until(self, stop_time: float, record_interval: float, *, progress=None):
        """Run to ``stop_time`` [s], recording at ``t0 + k * record_interval``.

        BLAS runs on one thread meanwhile: the units' matrices are tiny, and a second
        thread only adds synchronisation to every product (about 15 % of the run)."""
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"), deferred_interrupt() as hit:
            self._interrupted = hit
            self._simulate_until(stop_time, record_interval, progress)

    def _simulate_until(self, stop_time, record_interval, progress):
        rec_ns = int(round(record_interval * NS))
        stop_ns = int(round(stop_time * NS))
        k = math.ceil((self.algorithm.t_ns - self.t0_ns) / rec_ns)
        if self.t0_ns + k * rec_ns == self.algorithm.t_ns:
            if self._recorded_ns != self.algorithm.t_ns:  # a run continued: recorded there
                self._record()
            k += 1
        while self.algorithm.t_ns < stop_ns:
            target = min(self.t0_ns + k * rec_ns, stop_ns)
            while self.algorithm.t_ns < target:
                if self._interrupted():
                    raise Interrupted(f"interrupted at t = {self.time:g} s of {stop_time:g} s")
                try:
                    self.step(target)
                except UnitTerminated as exc:
                    # a unit's normal end: the run stops at the last accepted step, its
                    # results kept (recorded there, if it is not a recording time)
                    self.terminated = exc
                    if self.algorithm.t_ns != self._recorded_ns:
                        self._record()
                    return
            self._record()
            k += 1
            if progress is not None:
                progress(self.algorithm.t_ns / NS)

    def _record(self):
        self._recorded_ns = self.algorithm.t_ns
        t = self.algorithm.t_ns / NS
        for o in self.observers:
            o.record(t, self)

    def close(self):
        for s in self.slaves.values():
            s.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, taken between two steps: its message says where the run stopped."""


@contextlib.contextmanager
def deferred_interrupt():
    """Hold a Ctrl-C until the loop asks: yields a function that tells whether one came.

    A unit runs Python code inside its FMI calls; a KeyboardInterrupt raised there would be
    reported by the unit as a failed step (status Error or Fatal), not as an interruption.
    The first Ctrl-C is held and the loop stops at its next step; a second one interrupts
    at once (for a unit that never returns)."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is signal.SIG_IGN  # started in the background
    ):
        yield lambda: False
        return
    hits = []

    def hold(signum, frame):
        hits.append(signum)
        signal.signal(signal.SIGINT, previous)

    previous = signal.signal(signal.SIGINT, hold)
    try:
        yield lambda: bool(hits)
    finally:
        signal.signal(signal.SIGINT, previous)


__all__ = ["Execution", "Interrupted", "UnitError", "deferred_interrupt"]

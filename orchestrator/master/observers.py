"""Observers: they read the units after accepted steps and never step anything.

An observer has ``start(execution)``, ``record(t, execution)`` (at every recording time)
and ``events(list)`` (after a step that found events); one with a ``step(t, execution)``
method is also called after every accepted step."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import pandas as pd


class Observer(Protocol):
    """What the execution calls on an observer (libcosim's ``observer``): it reads the
    units and never steps them."""

    def start(self, execution) -> None:
        """Called once, after the units are initialised."""

    def record(self, t: float, execution) -> None:
        """Called at every recording time ``t`` [s]."""

    def events(self, events: list) -> None:
        """Called after a step that found events."""


@runtime_checkable
class StepObserver(Observer, Protocol):
    """An observer that is also called after every accepted step."""

    def step(self, t: float, execution) -> None:
        """Called after every accepted step, at its end ``t`` [s]."""


class TimeSeriesRecorder:
    """Values of chosen variables at the recording times, as a DataFrame indexed by ``t``.

    ``variables`` is a list of ``(unit, variable)``; by default every output of every unit.
    Columns are named ``unit.variable``.
    """

    def __init__(self, variables=None):
        self.variables = variables
        self.times, self.rows = [], []

    def start(self, execution):
        if self.variables is None:
            self.variables = [
                (name, v.name)
                for name, s in execution.slaves.items()
                for v in s.description.modelVariables
                if v.causality == "output"
            ]
        self._types = {f"{u}.{v}": execution.slaves[u].variables[v].type for u, v in self.variables}
        # read with the master's own reads after each step: no extra call into the units
        self._coupling = execution.coupling
        self._idx = self._coupling.observe(self.variables)

    def record(self, t, execution):
        y = self._coupling.values
        self.times.append(t)
        self.rows.append([y[i] for i in self._idx])

    def events(self, events):
        pass

    def frame(self) -> pd.DataFrame:
        """Integer and Boolean variables keep their types (read as floats)."""
        columns = [f"{u}.{v}" for u, v in self.variables]
        frame = pd.DataFrame(self.rows, columns=columns, index=pd.Index(self.times, name="t"))
        for column in columns:
            kind = self._types.get(column)
            if kind in ("Integer", "Enumeration"):
                frame[column] = frame[column].astype("int64")
            elif kind == "Boolean":
                frame[column] = frame[column].astype(bool)
        return frame


class StepRecorder(TimeSeriesRecorder):
    """Values of chosen variables at the start and after every accepted step: the
    co-simulation's own time grid, as fine as the coupling needs wherever the motion is
    fast, whatever the recording interval. Peaks are taken from it.

    ``variables`` is a list of ``(unit, variable)``; columns are named ``unit.variable``.
    ``after`` [s]: nothing is kept before it (a run's transient: at a tight tolerance its
    steps are millions).
    """

    def __init__(self, variables, after=-float("inf")):
        super().__init__(list(variables))
        self.after = after

    def start(self, execution):
        super().start(execution)
        self.step(execution.time, execution)

    def record(self, t, execution):
        pass

    def step(self, t, execution):
        if t >= self.after:
            super().record(t, execution)


class EventRecorder:
    """Every located event: time, unit, direction, the gap's rate at the event and which
    of the unit's event indicators it was."""

    def __init__(self):
        self.rows = []

    def start(self, execution):
        pass

    def record(self, t, execution):
        pass

    def events(self, events):
        for e in events:
            self.rows.append(
                {
                    "t": e.t,
                    "unit": e.unit,
                    "direction": e.direction,
                    "kind": "penetration" if e.direction > 0 else "separation",
                    "v": e.rate,
                    "indicator": e.indicator,
                }
            )

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows, columns=["t", "unit", "direction", "kind", "v", "indicator"])

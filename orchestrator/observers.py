"""Observers: they read the units after accepted steps and never step anything."""

from __future__ import annotations

import pandas as pd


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
        self._reads = {}
        for unit, var in self.variables:
            s = execution.slaves[unit]
            self._reads.setdefault(unit, (s, []))[1].append(s.vr(var))
        self._ports = [s.port(vrs) for s, vrs in self._reads.values()]

    def record(self, t, execution):
        row = []
        for port in self._ports:
            row.extend(port.get())
        self.times.append(t)
        self.rows.append(row)

    def events(self, events):
        pass

    def frame(self) -> pd.DataFrame:
        columns = [
            f"{u}.{v}"
            for u, (s, vrs) in self._reads.items()
            for v in [var for unit, var in self.variables if unit == u]
        ]
        return pd.DataFrame(self.rows, columns=columns, index=pd.Index(self.times, name="t"))


class EventRecorder:
    """Every located event: time, unit, direction and the gap's rate at the event."""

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
                }
            )

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows, columns=["t", "unit", "direction", "kind", "v"])

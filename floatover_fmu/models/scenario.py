"""One run's inputs as a typed, frozen object: a scenario.

A scenario CSV row (``scenarios/README.md``; validated as a whole file by
``orchestrator.scenario.schema``) is parsed once into a :class:`Scenario`. Its fields are the
parameters of :data:`floatover_fmu.models.parameters.PARAMETERS`, each with its default, or
``None`` where the value comes from elsewhere: A33(inf) and K33 from the hydro database, the
wave force from its excitation, the radiation model's order and cut-off from the automatic
fit, a mooring that is not there. A Scenario checks its own values when built (the same
one-line messages as the CSV, the field in ``ParameterError.column``). Everything that runs a
scenario reads this object: the monolithic run, the co-simulation (and through it the FMUs'
parameters), the batch and the command line.

The wave is either the paper's regular wave (``wave_height``, ``wave_period``,
``wave_phase``, or a ``force_amplitude`` given directly) or, through the Python API, a list
of components (``components``: ``(omega [rad/s], amplitude [m], phase [rad])`` each, in
the convention of :mod:`floatover_fmu.models.excitation`), or an irregular sea (``sea`` other
than ``regular``: a spectrum, components or an elevation from a file, realised by
:mod:`floatover_fmu.models.sea`), recorded over ``duration`` seconds after ``transient``.
"""

from __future__ import annotations

import dataclasses
import math

from floatover_fmu.models.defaults import ANDREAUS
from floatover_fmu.models.parameters import PARAMETERS, SYSTEMS, check

__all__ = ["SYSTEMS", "Scenario"]

_TYPES = {"float": float, "int": int, "str": str}


class _ScenarioMethods:
    """What a Scenario does beyond its fields (the fields come from the parameter table)."""

    def __post_init__(self):
        for p in PARAMETERS:
            if p.name != "scenario_id":  # checked as a file name by the CSV reader
                check(p.name, getattr(self, p.name))
        object.__setattr__(
            self, "components", tuple(tuple(float(x) for x in c) for c in self.components)
        )

    @classmethod
    def from_row(cls, row) -> Scenario:
        """A scenario from a validated row (a mapping of CSV columns; None or NaN for an
        empty cell). Columns this class does not know are kept in ``extra``."""
        if isinstance(row, Scenario):
            return row
        names = {f.name for f in dataclasses.fields(cls)} - {"extra"}
        values, extra = {}, {}
        for key, value in dict(row).items():
            if value is None or (isinstance(value, float) and math.isnan(value)):
                continue
            (values if key in names else extra)[key] = value
        return cls(**values, extra=extra)

    def as_row(self) -> dict:
        """The scenario as CSV columns (what was given or defaulted; None left out)."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "extra":
                out.update(value)
            elif value is not None and value != ():
                out[f.name] = list(map(list, value)) if f.name == "components" else value
        return out

    # -- derived ---------------------------------------------------------------------------
    @property
    def period(self) -> float:
        """The period runs are recorded and sampled on [s]: the wave period (the longest
        component's when only components are given), or ``2 pi / omega`` (Andreaus)."""
        if self.system == "andreaus":
            return 2 * math.pi / float(self.omega)
        if self.irregular:
            return float(self.tp) if self.tp is not None else 10.0
        if self.wave_period is not None:
            return float(self.wave_period)
        if self.components:
            return max(2 * math.pi / c[0] for c in self.components)
        raise ValueError("a floating system needs wave_period (or wave components)")

    @property
    def irregular(self) -> bool:
        """An irregular sea: recorded over ``duration`` after ``transient`` seconds, with the
        step set by ``tp`` (10 s when a file gives the sea and no tp is given)."""
        return self.sea != "regular"

    @property
    def record_time(self) -> tuple[float, float]:
        """``(transient, recorded)`` durations [s]: from ``transient``/``duration`` for an
        irregular sea (defaults 0 s and 1 hour), else whole periods."""
        if self.irregular:
            return float(self.transient or 0.0), float(
                3600.0 if self.duration is None else self.duration
            )
        return self.transient_periods * self.period, self.n_periods * self.period

    @property
    def body_mass(self) -> float:
        """Mass of the body the wave moves [kg]: MB for the two-body system; ``mass`` when
        given (the hemisphere, the Andreaus oscillator), else MB + MD (the one-body system)
        or the oscillator's default."""
        if self.system == "two_body":
            return float(self.m_barge)
        if self.mass is not None:
            return float(self.mass)
        if self.system == "andreaus":
            return float(ANDREAUS["mass"])
        return float(self.m_barge + self.m_deck)

    @property
    def positioned(self) -> bool:
        """LMUs and DSUs at their positions (several contacts): heave, roll and pitch, or a
        legs or DSU file (:mod:`floatover_fmu.models.layout`)."""
        return self.dofs != "heave" or self.legs_file is not None or self.dsu_file is not None

    @property
    def has_mooring(self) -> bool:
        return self.k_mooring is not None or self.c_mooring is not None


def _fields():
    """The dataclass fields: ``system`` first (positional), then the table's parameters in
    its order, then the Python-only ``components`` and ``extra``."""
    out = [("system", str)]
    for p in PARAMETERS:
        if p.name == "system":
            continue
        kind = _TYPES[p.kind]
        out.append((p.name, kind | None if p.default is None else kind, p.default))
    out.append(("components", tuple, ()))
    out.append(("extra", dict, dataclasses.field(default_factory=dict, compare=False)))
    return out


#: the inputs of one run; units in ``scenarios/README.md``; ``None``: from the hydro
#: database, automatic, or absent (see the module docstring)
Scenario = dataclasses.make_dataclass(
    "Scenario",
    _fields(),
    bases=(_ScenarioMethods,),
    frozen=True,
)
Scenario.__module__ = __name__
Scenario.__doc__ = (
    "The inputs of one run (fields: floatover_fmu.models.parameters.PARAMETERS; units in "
    "scenarios/README.md). None: from the hydro database, automatic, or absent."
)

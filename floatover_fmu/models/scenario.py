"""One run's inputs as a typed, frozen object: a scenario.

A scenario CSV row (``scenarios/README.md``; validated as a whole file by
``orchestrator.scenarios``) is parsed once into a :class:`Scenario`. Empty cells take the
defaults of :mod:`floatover_fmu.models.defaults`, or stay ``None`` where the value comes
from elsewhere: A33(inf) and K33 from the hydro database, the wave force from its
excitation, the radiation model's order and cut-off from the automatic fit, a mooring
that is not there. Everything that runs a scenario reads this object: the monolithic run,
the co-simulation (and through it the FMUs' parameters), the batch and the command line.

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
from dataclasses import dataclass, field

from floatover_fmu.models.defaults import (
    ANDREAUS,
    DECK_PLAN,
    HYDRO,
    MASS_3DOF,
    ROLL_DAMPING_RATIO,
    TABLE1,
)

SYSTEMS = ("one_body", "two_body", "andreaus", "free_decay")


@dataclass(frozen=True)
class Scenario:
    """The inputs of one run; units in ``scenarios/README.md``. ``None``: from the hydro
    database, automatic, or absent (see the module docstring)."""

    system: str
    scenario_id: str | None = None
    hydro: str = HYDRO
    # the wave
    wave_height: float = 0.0
    wave_period: float | None = None
    wave_phase: float = 0.0
    force_amplitude: float | None = None
    components: tuple = ()
    # an irregular sea (floatover_fmu.models.sea; durations in seconds)
    sea: str = "regular"
    hs: float | None = None
    tp: float | None = None
    gamma: float = 3.3
    seed: int = 0
    n_components: int = 200
    omega_min: float | None = None
    omega_max: float | None = None
    wave_file: str | None = None
    hs_swell: float | None = None
    tp_swell: float | None = None
    gamma_swell: float = 3.3
    wave_heading: float = 180.0
    duration: float | None = None
    transient: float | None = None
    # the barge
    mass: float | None = None  # a single body's mass (the hemisphere) instead of MB + MD
    m_barge: float = TABLE1["m_barge"]
    added_mass_inf: float | None = None
    k_hydrostatic: float | None = None
    ssm_order: int | None = None
    cutoff: float | None = None
    # the deck, its DSUs and the LMU
    m_deck: float = TABLE1["m_deck"]
    k_dsu: float = TABLE1["k_dsu"]
    dsu_damping_ratio: float = TABLE1["dsu_damping_ratio"]
    k_lmu: float = TABLE1["k_lmu"]
    b_lmu: float = TABLE1["b_lmu"]
    gap: float = TABLE1["gap"]
    # heave, roll and pitch; LMUs and DSUs at their positions (floatover_fmu.models.rigid)
    dofs: str = "heave"
    legs_file: str | None = None
    dsu_file: str | None = None
    roll_damping_ratio: float = ROLL_DAMPING_RATIO
    deck_length: float = DECK_PLAN["deck_length"]
    deck_width: float = DECK_PLAN["deck_width"]
    x_cog_barge: float = MASS_3DOF["x_cog_barge"]
    y_cog_barge: float = MASS_3DOF["y_cog_barge"]
    z_cog_barge: float = MASS_3DOF["z_cog_barge"]
    r_roll_barge: float = MASS_3DOF["r_roll_barge"]
    r_pitch_barge: float = MASS_3DOF["r_pitch_barge"]
    x_cog_deck: float = MASS_3DOF["x_cog_deck"]
    y_cog_deck: float = MASS_3DOF["y_cog_deck"]
    z_cog_deck: float = MASS_3DOF["z_cog_deck"]
    r_roll_deck: float = MASS_3DOF["r_roll_deck"]
    r_pitch_deck: float = MASS_3DOF["r_pitch_deck"]
    # a heave mooring (absent unless one of them is given)
    k_mooring: float | None = None
    c_mooring: float | None = None
    # the Andreaus oscillator
    omega: float | None = None
    k1: float = ANDREAUS["k1"]
    k2: float = ANDREAUS["k2"]
    b1: float = ANDREAUS["b1"]
    b2: float = ANDREAUS["b2"]
    delta: float = ANDREAUS["delta"]
    # the run
    z0: float = 0.0
    v0: float = 0.0
    n_periods: int = 50
    transient_periods: int = 0
    ssd: str | None = None
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        if self.system not in SYSTEMS:
            raise ValueError(f"system={self.system!r} is not one of {', '.join(SYSTEMS)}")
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

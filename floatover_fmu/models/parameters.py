"""One table of a scenario's inputs: name, type, SI unit, bounds, default and meaning.

Every other description of a scenario's inputs is made from :data:`PARAMETERS`:

* the scenario CSV schema and its cell checks (``orchestrator.scenario.schema``);
* the fields of :class:`~floatover_fmu.models.scenario.Scenario`, which checks its own
  values with :func:`check` when built, so a Python user gets the CSV's one-line messages;
* the column tables of ``scenarios/README.md`` (:func:`markdown_tables`; a test compares).

A default of ``None`` means "from the hydro database, automatic, or absent" (the text in
``default_text`` says which); ``required_for`` lists the systems that need a value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from floatover_fmu.errors import ParameterError
from floatover_fmu.models.defaults import (
    ANDREAUS,
    DECK_PLAN,
    HORIZONTAL_DAMPING_RATIO,
    HYDRO,
    MASS_3DOF,
    ROLL_DAMPING_RATIO,
    TABLE1,
)
from floatover_fmu.models.sea import SEAS

SYSTEMS = ("one_body", "two_body", "andreaus", "free_decay")
#: what a two-body run simulates: the deck at a fixed gap, or the mating operation in time
OPERATIONS = ("snapshot", "mating")
#: scenario ``dofs`` values and the DOFs they keep
DOF_SETS = {
    "heave": ("Heave",),
    "heave_roll_pitch": ("Heave", "Roll", "Pitch"),
    # heave, roll and pitch first: the three-DOF model's states are a prefix of these
    "six_dof": ("Heave", "Roll", "Pitch", "Surge", "Sway", "Yaw"),
}


@dataclass(frozen=True)
class Parameter:
    """One input of a scenario.

    ``kind`` is ``float``, ``int`` or ``str``; ``unit`` the SI unit (``-``: none);
    ``minimum`` (``strict``: excluded) and ``maximum`` bound a number, the maximum being
    where a value is a mistake rather than a case; ``choices`` the words a text takes;
    ``group`` the table of ``scenarios/README.md`` it is listed in, with ``systems`` and
    ``default_text`` as printed there."""

    name: str
    kind: str
    unit: str
    default: object
    description: str
    group: str
    minimum: float | None = None
    strict: bool = False
    maximum: float | None = None
    required_for: tuple = ()
    choices: tuple = ()
    systems: str = ""
    default_text: str | None = None


def _p(name, kind, unit, default, description, group, **kw):
    return Parameter(name, kind, unit, default, description, group, **kw)


_FLOAT, _INT, _STR = "float", "int", "str"
_FLOATING = "one/two body"
_BARGE = "barge systems"

PARAMETERS: tuple[Parameter, ...] = (
    # -- the run and the regular wave ----------------------------------------------------
    _p(
        "scenario_id",
        _STR,
        "-",
        None,
        "unique name of the run",
        "main",
        required_for=SYSTEMS,
        systems="all",
        default_text="required",
    ),
    _p(
        "system",
        _STR,
        "-",
        None,
        "`one_body` (eqs. 10-11), `two_body` (eqs. 12-16), `andreaus` (eqs. 7-9), "
        "`free_decay` (section 4.1)",
        "main",
        required_for=SYSTEMS,
        choices=SYSTEMS,
        systems="all",
        default_text="required",
    ),
    _p(
        "hydro",
        _STR,
        "-",
        HYDRO,
        "shipped database name or path (capytaine `.nc`, WAMIT `.1`)",
        "main",
        systems=_BARGE,
        default_text="`barge`",
    ),
    _p(
        "wave_height",
        _FLOAT,
        "m",
        0.0,
        "H; the force amplitude is abs(F_exc(omega)) H / 2 (give this or `force_amplitude`)",
        "main",
        minimum=0.0,
        maximum=50.0,
        systems=_FLOATING,
        default_text="-",
    ),
    _p(
        "wave_period",
        _FLOAT,
        "s",
        None,
        "T; omega = 2 pi / T",
        "main",
        minimum=0.0,
        maximum=1000.0,
        strict=True,
        systems=_FLOATING,
        default_text="required",
    ),
    _p(
        "wave_phase",
        _FLOAT,
        "rad",
        0.0,
        "theta of the force f sin(omega t + theta); phases of sections are measured from t = 0",
        "main",
        minimum=-1000.0,
        maximum=1000.0,
        systems="all",
    ),
    _p(
        "force_amplitude",
        _FLOAT,
        "N",
        None,
        "f, overrides the wave height (Fig. 13 holds it fixed); required for `andreaus`",
        "main",
        minimum=0.0,
        maximum=1e12,
        required_for=("andreaus",),
        systems="all",
        default_text="from `wave_height`",
    ),
    _p(
        "added_mass_inf",
        _FLOAT,
        "kg",
        None,
        "A33(inf); Table 1 prints 1.95e7 (see docs/paper_reproduction.md)",
        "main",
        minimum=0.0,
        maximum=1e12,
        systems=_BARGE,
        default_text="database (1.94e8 for the barge)",
    ),
    _p(
        "m_barge",
        _FLOAT,
        "kg",
        TABLE1["m_barge"],
        "MB",
        "main",
        minimum=0.0,
        strict=True,
        maximum=1e12,
        systems=_BARGE,
    ),
    _p(
        "m_deck",
        _FLOAT,
        "kg",
        TABLE1["m_deck"],
        "MD (the one-body mass is MB + MD)",
        "main",
        minimum=0.0,
        strict=True,
        maximum=1e12,
        systems=_BARGE,
    ),
    _p(
        "mass",
        _FLOAT,
        "kg",
        None,
        "the oscillator's mass, or a single floating body's mass",
        "main",
        minimum=0.0,
        strict=True,
        maximum=1e12,
        systems="`andreaus`, `one_body`, `free_decay`",
        default_text="1 (Andreaus) / MB + MD",
    ),
    _p(
        "k_hydrostatic",
        _FLOAT,
        "N/m",
        None,
        "K33 (Table 1: 9.37e7)",
        "main",
        minimum=0.0,
        maximum=1e15,
        systems=_BARGE,
        default_text="database (9.28e7 for the barge)",
    ),
    _p(
        "k_lmu",
        _FLOAT,
        "N/m",
        TABLE1["k_lmu"],
        "KLMU; 0 gives the linear barge of Fig. 9",
        "main",
        minimum=0.0,
        maximum=1e15,
        systems=_FLOATING,
    ),
    _p(
        "b_lmu",
        _FLOAT,
        "N s/m",
        TABLE1["b_lmu"],
        "BLMU",
        "main",
        minimum=0.0,
        maximum=1e15,
        systems=_FLOATING,
    ),
    _p(
        "gap",
        _FLOAT,
        "m",
        TABLE1["gap"],
        "g; contact while heave <= -g",
        "main",
        minimum=0.0,
        maximum=100.0,
        systems=_FLOATING,
    ),
    _p(
        "k_dsu",
        _FLOAT,
        "N/m",
        TABLE1["k_dsu"],
        "KDSU",
        "main",
        minimum=0.0,
        strict=True,
        maximum=1e15,
        systems="`two_body`",
    ),
    _p(
        "dsu_damping_ratio",
        _FLOAT,
        "-",
        TABLE1["dsu_damping_ratio"],
        "mu of eq. (14)",
        "main",
        minimum=0.0,
        maximum=10.0,
        systems="`two_body`",
    ),
    _p(
        "z0",
        _FLOAT,
        "m",
        0.0,
        "initial displacement (of x for Andreaus, of the barge otherwise)",
        "main",
        minimum=-100.0,
        maximum=100.0,
        systems="all",
    ),
    _p(
        "v0",
        _FLOAT,
        "m/s",
        0.0,
        "initial velocity (of x for Andreaus, of the barge otherwise)",
        "main",
        minimum=-100.0,
        maximum=100.0,
        systems="all",
    ),
    _p(
        "n_periods",
        _INT,
        "-",
        50,
        "wave periods recorded (and analysed)",
        "main",
        minimum=1,
        maximum=1_000_000,
        systems="all",
    ),
    _p(
        "transient_periods",
        _INT,
        "-",
        0,
        "wave periods simulated and discarded first",
        "main",
        minimum=0,
        maximum=1_000_000,
        systems="all",
    ),
    _p(
        "ssm_order",
        _INT,
        "-",
        None,
        "radiation state-space order",
        "main",
        minimum=1,
        maximum=40,
        systems=_BARGE,
        default_text="automatic",
    ),
    _p(
        "cutoff",
        _FLOAT,
        "rad/s",
        None,
        "cut-off of eq. (5)",
        "main",
        minimum=0.0,
        maximum=100.0,
        strict=True,
        systems=_BARGE,
        default_text="database's",
    ),
    _p(
        "k1",
        _FLOAT,
        "N/m",
        ANDREAUS["k1"],
        "spring always active",
        "main",
        minimum=0.0,
        maximum=1e15,
        systems="`andreaus`",
    ),
    _p(
        "k2",
        _FLOAT,
        "N/m",
        ANDREAUS["k2"],
        "contact spring",
        "main",
        minimum=0.0,
        maximum=1e15,
        systems="`andreaus`",
    ),
    _p(
        "b1",
        _FLOAT,
        "N s/m",
        ANDREAUS["b1"],
        "damper of k1",
        "main",
        minimum=0.0,
        maximum=1e15,
        systems="`andreaus`",
    ),
    _p(
        "b2",
        _FLOAT,
        "N s/m",
        ANDREAUS["b2"],
        "damper of k2",
        "main",
        minimum=0.0,
        maximum=1e15,
        systems="`andreaus`",
    ),
    _p(
        "delta",
        _FLOAT,
        "m",
        ANDREAUS["delta"],
        "obstacle position; contact while x >= delta",
        "main",
        minimum=-100.0,
        maximum=100.0,
        systems="`andreaus`",
    ),
    _p(
        "omega",
        _FLOAT,
        "rad/s",
        None,
        "forcing frequency",
        "main",
        minimum=0.0,
        maximum=1e4,
        strict=True,
        required_for=("andreaus",),
        systems="`andreaus`",
        default_text="required",
    ),
    # -- irregular seas (floatover_fmu.models.sea, docs/irregular_seas.md) ---------------
    _p(
        "sea",
        _STR,
        "-",
        "regular",
        "`regular` (the columns above), `jonswap`, `pierson_moskowitz`, `spectrum_file`, "
        "`components_file` or `elevation_file`",
        "sea",
        choices=SEAS,
        default_text="`regular`",
    ),
    _p(
        "hs",
        _FLOAT,
        "m",
        None,
        "significant wave height Hs (m0 = Hs² / 16)",
        "sea",
        minimum=0.0,
        maximum=30.0,
        default_text="required for spectra",
    ),
    _p(
        "tp",
        _FLOAT,
        "s",
        None,
        "peak period Tp; the grid step is Tp / 64 (or finer)",
        "sea",
        minimum=0.0,
        strict=True,
        maximum=100.0,
        default_text="required for spectra",
    ),
    _p(
        "gamma",
        _FLOAT,
        "-",
        3.3,
        "JONSWAP peak enhancement (>= 1; sigma 0.07 / 0.09)",
        "sea",
        minimum=1.0,
        maximum=20.0,
    ),
    _p(
        "seed",
        _INT,
        "-",
        0,
        "seed of the realisation (frequencies in their bins, then phases)",
        "sea",
        minimum=0,
        maximum=2**63 - 1,
    ),
    _p(
        "n_components",
        _INT,
        "-",
        200,
        "number of wave components (equal bins)",
        "sea",
        minimum=1,
        maximum=100000,
    ),
    _p(
        "omega_min",
        _FLOAT,
        "rad/s",
        None,
        "lower end of the realised band; must lie inside the database's range",
        "sea",
        minimum=0.0,
        maximum=100.0,
        strict=True,
        default_text="the 99.9 % band, clipped to the database",
    ),
    _p(
        "omega_max",
        _FLOAT,
        "rad/s",
        None,
        "upper end of the realised band; must lie inside the database's range",
        "sea",
        minimum=0.0,
        maximum=100.0,
        strict=True,
        default_text="the 99.9 % band, clipped to the database",
    ),
    _p(
        "wave_file",
        _STR,
        "-",
        None,
        "CSV relative to the scenario file: `omega,S` (spectrum_file), "
        "`omega,amplitude,phase` (components_file) or `t,eta` (elevation_file)",
        "sea",
        default_text="required for file seas",
    ),
    _p(
        "hs_swell",
        _FLOAT,
        "m",
        None,
        "Hs of a JONSWAP swell added to a spectral sea",
        "sea",
        minimum=0.0,
        maximum=30.0,
        default_text="no swell",
    ),
    _p(
        "tp_swell",
        _FLOAT,
        "s",
        None,
        "Tp of the swell",
        "sea",
        minimum=0.0,
        strict=True,
        maximum=100.0,
        default_text="no swell",
    ),
    _p(
        "gamma_swell",
        _FLOAT,
        "-",
        3.3,
        "the swell's peak enhancement",
        "sea",
        minimum=1.0,
        maximum=20.0,
    ),
    _p(
        "wave_heading",
        _FLOAT,
        "deg",
        180.0,
        "capytaine's wave direction; the heave database `barge` holds 180 only, `barge_3dof` "
        "(with `dofs=heave_roll_pitch`) 90 to 270 every 15, `barge_6dof` (`dofs=six_dof`) 0 to "
        "360 every 15 (beyond 180 by the hull's symmetry)",
        "sea",
        minimum=-360.0,
        maximum=360.0,
    ),
    _p(
        "duration",
        _FLOAT,
        "s",
        None,
        "recorded and analysed time (at least 10 tp)",
        "sea",
        minimum=0.0,
        maximum=1e7,
        strict=True,
        default_text="3600",
    ),
    _p(
        "transient",
        _FLOAT,
        "s",
        None,
        "simulated first and discarded",
        "sea",
        minimum=0.0,
        maximum=1e6,
        default_text="0",
    ),
    # -- heave, roll and pitch; LMUs and DSUs at their positions -------------------------
    _p(
        "dofs",
        _STR,
        "-",
        "heave",
        "`heave` (the paper's model; roll and pitch locked), `heave_roll_pitch` (hydro "
        "`barge_3dof` for the shipped barge) or `six_dof` (hydro `barge_6dof`; "
        "docs/six_dof.md)",
        "layout",
        choices=tuple(DOF_SETS),
        default_text="`heave`",
    ),
    _p(
        "legs_file",
        _STR,
        "-",
        None,
        "CSV `name,x,y,gap,k_lmu,b_lmu` [-, m, m, m, N/m, N s/m]",
        "layout",
        default_text="4 legs at x = ±30, y = ±30 m, a quarter of `k_lmu` and `b_lmu` each, "
        "the row's `gap`",
    ),
    _p(
        "dsu_file",
        _STR,
        "-",
        None,
        "CSV `name,x,y,k_dsu,dsu_damping_ratio` [-, m, m, N/m, -] (`two_body`)",
        "layout",
        default_text="6 DSUs at x = 0, ±30, y = ±18 m, a sixth of `k_dsu` each, the row's "
        "`dsu_damping_ratio`",
    ),
    _p(
        "roll_damping_ratio",
        _FLOAT,
        "-",
        ROLL_DAMPING_RATIO,
        "linear viscous roll damping of the hull, as a fraction of critical (of the roll mode "
        "of barge and deck together)",
        "layout",
        minimum=0.0,
        maximum=1.0,
    ),
    _p(
        "deck_length",
        _FLOAT,
        "m",
        DECK_PLAN["deck_length"],
        "the deck's plan along x, a rectangle centred on the origin (legs and DSUs must lie in it)",
        "layout",
        minimum=0.0,
        strict=True,
        maximum=1000.0,
    ),
    _p(
        "deck_width",
        _FLOAT,
        "m",
        DECK_PLAN["deck_width"],
        "the deck's plan along y",
        "layout",
        minimum=0.0,
        strict=True,
        maximum=1000.0,
    ),
    *(
        _p(
            f"{axis}_cog_{body}",
            _FLOAT,
            "m",
            MASS_3DOF[f"{axis}_cog_{body}"],
            f"the {text} centre of gravity, {axis} from the origin on the waterline",
            "layout",
            minimum=-500.0,
            maximum=500.0,
        )
        for body, text in (("barge", "barge's (with ballast)"), ("deck", "deck's"))
        for axis in "xyz"
    ),
    *(
        _p(
            f"r_{dof}_{body}",
            _FLOAT,
            "m",
            MASS_3DOF[f"r_{dof}_{body}"],
            f"the {body}'s {dof} radius of gyration about its centre of gravity",
            "layout",
            minimum=0.0,
            maximum=500.0,
        )
        for body in ("barge", "deck")
        for dof in ("roll", "pitch")
    ),
    # -- six DOFs: surge, sway and yaw with fenders, cone stops and moorings --------------
    *(
        _p(
            f"r_yaw_{body}",
            _FLOAT,
            "m",
            MASS_3DOF[f"r_yaw_{body}"],
            f"the {body}'s yaw radius of gyration about its centre of gravity (`six_dof`)",
            "six_dof",
            minimum=0.0,
            maximum=500.0,
        )
        for body in ("barge", "deck")
    ),
    _p(
        "fenders_file",
        _STR,
        "-",
        None,
        "CSV `name,x,y,z,gap,k_fender,b_fender` [-, m, m, m, m, N/m, N s/m]: sway fenders "
        "between the hull's sides and the legs (`six_dof`)",
        "six_dof",
        default_text="4 fenders at x = ±30 m on both sides, 0.5 m gap, 5e6 N/m",
    ),
    _p(
        "mooring_file",
        _STR,
        "-",
        None,
        "CSV `name,x,y,z,azimuth,k,pretension,length` [-, m, m, m, deg, N/m, N, m]: mooring "
        "lines from fairleads on the hull, linear in the horizontal plane (`six_dof`)",
        "six_dof",
        default_text="4 lines from the corners at ±45 deg off the axis, 5e5 N/m, 1 MN, 500 m",
    ),
    *(
        _p(
            f"{dof}_damping_ratio",
            _FLOAT,
            "-",
            HORIZONTAL_DAMPING_RATIO,
            f"linear viscous {dof} damping of the hull, as a fraction of critical of the moored "
            f"{dof} mode (`six_dof`; docs/six_dof.md)",
            "six_dof",
            minimum=0.0,
            maximum=1.0,
        )
        for dof in ("surge", "sway", "yaw")
    ),
    # -- the mating operation -------------------------------------------------------------
    _p(
        "operation",
        _STR,
        "-",
        "snapshot",
        "`snapshot`: the deck at a fixed gap over a stationary sea, forces the dynamic parts "
        "about the static ones; `mating`: the operation in time (hold, lowering, load "
        "transfer, separation) with total loads, DSUs that carry compression only "
        "(docs/mating.md)",
        "mating",
        choices=OPERATIONS,
        systems="`two_body`",
        default_text="`snapshot`",
    ),
    _p(
        "lowering",
        _STR,
        "-",
        "jacking",
        "`jacking`: the DSU tops lower at `jacking_rate`; `ballast`: water flows into the "
        "barge at `ballast_rate`, at the barge's centre of gravity",
        "mating",
        choices=("jacking", "ballast"),
        default_text="`jacking`",
    ),
    _p(
        "jacking_rate",
        _FLOAT,
        "m/min",
        0.1,
        "the jacks' stroke rate",
        "mating",
        minimum=0.0,
        maximum=60.0,
    ),
    _p(
        "jacking_stroke",
        _FLOAT,
        "m",
        None,
        "the stroke after which the jacks stop (held there)",
        "mating",
        minimum=0.0,
        strict=True,
        maximum=100.0,
        default_text="no limit",
    ),
    _p(
        "ballast_rate",
        _FLOAT,
        "t/min",
        50.0,
        "the ballast water's flow (1 t = 1,000 kg)",
        "mating",
        minimum=0.0,
        maximum=1e5,
    ),
    _p(
        "ballast_mass",
        _FLOAT,
        "t",
        None,
        "the water taken on after which the pumps stop",
        "mating",
        minimum=0.0,
        strict=True,
        maximum=1e7,
        default_text="no limit",
    ),
    _p(
        "lmu_curve",
        _STR,
        "-",
        None,
        "CSV `deflection,force[,damping]` [m, N, N s/m] relative to the scenario file: each "
        "LMU's elastomer as a piecewise-linear curve through the origin, up to 8 points "
        "(deflections increasing, slopes >= 0, the last slope continued; a damping per "
        "segment, else the LMU's `b_lmu`), in place of `k_lmu`",
        "mating",
        default_text="linear: `k_lmu`",
    ),
    _p(
        "hold",
        _FLOAT,
        "s",
        100.0,
        "the hold before the lowering can start (the transient of the sea's start dies out in it)",
        "mating",
        minimum=0.0,
        maximum=1e6,
    ),
    _p(
        "start",
        _STR,
        "-",
        "time",
        "when the lowering starts: `time` (at the end of `hold`), `max_wave` (at the "
        "largest crest of the elevation at the origin between `hold` and `hold` + "
        "`start_window`), `phase` (the first time after `hold` the regular wave's elevation "
        "has the phase `start_phase`: 0 a crest)",
        "mating",
        choices=("time", "max_wave", "phase"),
        default_text="`time`",
    ),
    _p(
        "start_window",
        _FLOAT,
        "s",
        600.0,
        "`start = max_wave`: the search window after `hold` (the latest start is its end)",
        "mating",
        minimum=0.0,
        strict=True,
        maximum=1e6,
    ),
    _p(
        "start_phase",
        _FLOAT,
        "rad",
        0.0,
        "`start = phase`: the elevation's phase omega t + p at the start (0: a crest, pi: a "
        "trough)",
        "mating",
        minimum=-100.0,
        maximum=100.0,
    ),
    _p(
        "lowering_duration",
        _FLOAT,
        "s",
        3600.0,
        "the longest the run goes on after the start",
        "mating",
        minimum=0.0,
        strict=True,
        maximum=1e6,
    ),
    _p(
        "end_clearance",
        _FLOAT,
        "m",
        None,
        "the run ends when every DSU is open by this clearance (`separated`); a run that "
        "does not reach it within `lowering_duration` says so (`separated = false`)",
        "mating",
        minimum=0.0,
        strict=True,
        maximum=100.0,
        default_text="none: the whole `lowering_duration`",
    ),
    # -- co-simulation and interop ---------------------------------------------------------
    _p(
        "k_mooring",
        _FLOAT,
        "N/m",
        None,
        "a linear heave mooring on the barge (the coupled mode adds the Mooring unit)",
        "cosim",
        minimum=0.0,
        maximum=1e15,
        systems="`two_body`",
        default_text="none",
    ),
    _p(
        "c_mooring",
        _FLOAT,
        "N s/m",
        None,
        "the mooring's damping",
        "cosim",
        minimum=0.0,
        maximum=1e15,
        systems="`two_body`",
        default_text="none",
    ),
    _p(
        "ssd",
        _STR,
        "-",
        None,
        "a system file of your own, for example with another vendor's deck: the impacting "
        "unit is the one with a `gap_indicator` output, its carrier the unit that feeds its "
        "inputs (outputs `z`, `v`); the scenario's parameters go to the units named Barge, "
        "Deck or LMU, Mooring",
        "cosim",
        systems="one/two body, coupled mode",
        default_text="the shipped system",
    ),
)

#: the parameters by name
BY_NAME = {p.name: p for p in PARAMETERS}


def problem(p: Parameter, value) -> str | None:
    """What is wrong with a parsed ``value`` of ``p`` (a number for a number, a text for a
    text), or None: the type, finiteness, a whole number, the bounds and the choices."""
    if p.kind == _STR:
        if not isinstance(value, str):
            return f"{value!r} is not a text"
        if p.choices and value not in p.choices:
            return f"{value!r} is not one of {', '.join(p.choices)}"
        return None
    if isinstance(value, bool | str) or not hasattr(value, "__float__"):
        return f"{value!r} is not a number"
    number = float(value)
    shown = repr(value) if type(value) in (int, float) else repr(number)
    if not math.isfinite(number):
        return f"{shown} must be finite"
    if p.kind == _INT and number != int(number):
        return f"{shown} must be a whole number"
    unit = f" {p.unit}" if p.unit != "-" else ""
    if p.minimum is not None:
        if p.strict and not number > p.minimum:
            return f"{shown} must be > {p.minimum:g}{unit}"
        if not p.strict and number < p.minimum:
            return f"{shown} must be >= {p.minimum:g}{unit}"
    if p.maximum is not None and number > p.maximum:
        return f"{shown} must be <= {p.maximum:g}{unit}"
    return None


def parse(p: Parameter, raw):
    """``(value, problem)`` of a CSV cell: the text as a number of ``p``'s kind, checked."""
    if p.kind == _STR:
        value = str(raw).strip()
        return value, problem(p, value)
    try:
        value = float(raw)
    except (TypeError, ValueError):
        return None, f"{raw!r} is not a number"
    if math.isfinite(value) and p.kind == _INT and value == int(value):
        value = int(value)
    issue = problem(p, value)
    if issue:
        return None, issue.replace(repr(value), repr(raw), 1)
    return value, None


def check(name: str, value) -> None:
    """ParameterError naming the parameter (``column``) unless ``value`` is None or valid."""
    if value is None:
        return
    issue = problem(BY_NAME[name], value)
    if issue:
        raise ParameterError.of(name, issue)


# -- the column tables of scenarios/README.md ----------------------------------------------
_HEADERS = {
    "main": ("column", "unit", "range", "systems", "default", "meaning"),
    "sea": ("column", "unit", "range", "default", "meaning"),
    "layout": ("column", "unit", "range", "default", "meaning"),
    "six_dof": ("column", "unit", "range", "default", "meaning"),
    "mating": ("column", "unit", "range", "default", "meaning"),
    "cosim": ("column", "unit", "range", "systems", "default", "meaning"),
}


def _number(value) -> str:
    text = f"{value:g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}e{int(exponent)}"
    return text


def _default_text(p: Parameter) -> str:
    if p.default_text is not None:
        return p.default_text
    return _number(p.default) if isinstance(p.default, float) else str(p.default)


def _range_text(p: Parameter) -> str:
    if p.kind == _STR:
        return "text"
    parts = []
    if p.minimum is not None:
        parts.append(f"{'>' if p.strict else '>='} {_number(p.minimum)}")
    if p.maximum is not None:
        parts.append(f"<= {_number(p.maximum)}")
    kind = "whole number" if p.kind == _INT else "number"
    return ", ".join(parts) if parts else kind


def markdown_tables() -> dict[str, str]:
    """The README's column table of each group, as markdown."""
    out = {}
    for group, headers in _HEADERS.items():
        lines = ["| " + " | ".join(headers) + " |", "|" + " --- |" * len(headers)]
        for p in (p for p in PARAMETERS if p.group == group):
            cells = {
                "column": f"`{p.name}`",
                "unit": p.unit,
                "range": _range_text(p),
                "systems": p.systems,
                "default": _default_text(p),
                "meaning": p.description,
            }
            lines.append("| " + " | ".join(cells[h] for h in headers) + " |")
        out[group] = "\n".join(lines)
    return out


def write_readme(path) -> bool:
    """Put the tables of :func:`markdown_tables` between their markers
    (``<!-- columns:GROUP -->`` and ``<!-- /columns -->``) in ``path``; True if it changed."""
    from pathlib import Path

    path = Path(path)
    text = path.read_text(encoding="utf-8")
    new = replace_tables(text)
    if new != text:
        path.write_text(new, encoding="utf-8")
    return new != text


def replace_tables(text: str) -> str:
    """``text`` with each marked table replaced by the generated one."""
    for group, table in markdown_tables().items():
        start, end = f"<!-- columns:{group} -->", "<!-- /columns -->"
        i = text.index(start) + len(start)
        j = text.index(end, i)
        text = text[:i] + "\n" + table + "\n" + text[j:]
    return text


if __name__ == "__main__":  # python -m floatover_fmu.models.parameters README.md
    import sys

    for arg in sys.argv[1:]:
        print(f"{arg}: {'written' if write_readme(arg) else 'unchanged'}")

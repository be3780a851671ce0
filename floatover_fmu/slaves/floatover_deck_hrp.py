"""DeckHRP: the deck in heave, roll and pitch on M DSUs with N LMUs below it."""

import numpy as np
from pythonfmu import Fmi2Causality
from pythonfmu.default_experiment import DefaultExperiment

from floatover_fmu.models import layout  # noqa: F401 - imported with the slave
from floatover_fmu.models.defaults import DSUS, LEGS, MASS_3DOF, TABLE1
from floatover_fmu.models.rigid import DOF_SETS, Leg, MassBody, Support
from floatover_fmu.models.units import RigidDeckUnit
from floatover_fmu.slaves.base import UnitSlave, format_layout, parse_layout

#: the LMU and DSU slots of the model description (a layout uses the first ones)
LEG_SLOTS = 8
DSU_SLOTS = 8
#: the gap indicator of an unused leg slot [m]: never crosses
UNUSED_GAP = 1e3
DOFS = DOF_SETS["heave_roll_pitch"]
BARGE = ("z", "phi", "theta", "v", "phi_rate", "theta_rate")
DECK_MOTION = tuple(f"{name}_deck" for name in BARGE)
_BARGE_UNITS = ("m", "rad", "rad", "m/s", "rad/s", "rad/s")


def deck_parameters(slave):
    """Register a deck unit's mass properties (``m_deck``, the centre of gravity, radii of
    gyration, product of inertia) and gravity ``g`` as its parameters."""
    slave.parameter("m_deck", TABLE1["m_deck"], "deck mass M_D [kg]", positive=True)
    for axis in "xyz":
        slave.parameter(
            f"{axis}_cog", MASS_3DOF[f"{axis}_cog_deck"], f"deck centre of gravity {axis} [m]"
        )
    slave.parameter(
        "r_roll", MASS_3DOF["r_roll_deck"], "deck roll radius of gyration [m]", nonnegative=True
    )
    slave.parameter(
        "r_pitch", MASS_3DOF["r_pitch_deck"], "deck pitch radius of gyration [m]", nonnegative=True
    )
    slave.parameter(
        "product_xy", 0.0, "deck product of inertia about its centre of gravity [kg m^2]"
    )
    slave.parameter("g", 9.81, "gravity [m/s^2]", positive=True)


def deck_body(slave) -> MassBody:
    """The deck's rigid body from its parameters (:func:`deck_parameters`)."""
    return MassBody(
        slave.m_deck,
        (slave.x_cog, slave.y_cog, slave.z_cog),
        slave.r_roll,
        slave.r_pitch,
        slave.product_xy,
    )


class DeckHRP(UnitSlave):
    """The deck on DSUs with LMUs, in heave, roll and pitch; inputs are the barge's motion."""

    advances_hermite = True  # its outputs depend on the barge's motion

    description = (
        "floatover DeckHRP: deck in heave, roll and pitch on DSUs at their positions, with "
        "LMUs at theirs (one gap indicator per leg for events)"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._frozen = None
        self._slots = None
        deck_parameters(self)
        self.string_parameter(
            "legs",
            format_layout(LEGS),
            f"LMUs 'name,x,y,gap,k_lmu,b_lmu;...' [-, m, m, m, N/m, N s/m], at most {LEG_SLOTS}",
        )
        self.string_parameter(
            "dsus",
            format_layout(DSUS),
            f"DSUs 'name,x,y,k_dsu,dsu_damping_ratio;...' [-, m, m, N/m, -], at most {DSU_SLOTS}",
        )
        for name, unit in zip(BARGE, _BARGE_UNITS, strict=True):
            self.input(f"{name}_barge", 0.0, f"barge {name} [{unit}]")
        for name, unit in zip(BARGE, _BARGE_UNITS, strict=True):
            rate = unit + "/s" if "/" not in unit else unit.replace("/s", "/s^2")
            self.input(
                f"d{name}_barge",
                0.0,
                f"rate of {name}_barge over the coming step [{rate}]; 0 holds it",
            )
        inputs = tuple(f"{n}_barge" for n in BARGE)
        for i in range(3):  # each position with its rate: the cubic per DOF
            self.hermite(f"{BARGE[i]}_barge", f"{BARGE[i + 3]}_barge")
        for i, (name, text) in enumerate(
            (
                ("F_heave", "heave force [N]"),
                ("M_roll", "roll moment [N m]"),
                ("M_pitch", "pitch moment [N m]"),
            )
        ):
            self.output(
                name,
                f"the DSUs' {text} on the barge, eq. (16) at each DSU",
                lambda i=i: float(self._generalised()[i]),
                inputs,
            )
        for i, (name, text) in enumerate(
            (
                ("F_heave_rate", "heave force [N/s]"),
                ("M_roll_rate", "roll moment [N m/s]"),
                ("M_pitch_rate", "pitch moment [N m/s]"),
            )
        ):
            self.output(
                name,
                f"time derivative of the DSUs' {text} on the barge at the end of the step",
                lambda i=i: float(self._values()["generalised_rate"][i]),
                inputs,
            )
        for i, (name, unit) in enumerate(
            zip(
                ("z_deck", "phi_deck", "theta_deck", "v_deck", "phi_rate_deck", "theta_rate_deck"),
                _BARGE_UNITS,
                strict=True,
            )
        ):
            self.output(
                name, f"deck {name[:-5]} [{unit}]", lambda i=i: float(self.unit.state[i]), ()
            )
        for k in range(1, LEG_SLOTS + 1):
            self.output(
                f"F_lmu_{k}",
                f"force of LMU {k} on the deck [N]",
                lambda k=k: self._leg(k, "force"),
                (),
            )
            self.output(
                f"gap_indicator_{k}",
                f"LMU {k}: w + gap [m]; contact while < 0 ({UNUSED_GAP:g} for an unused slot)",
                lambda k=k: self._leg(k, "gap"),
                (),
            )
            self.output(
                f"gap_rate_{k}",
                f"time derivative of gap_indicator_{k} [m/s]",
                lambda k=k: self._leg(k, "rate"),
                (),
            )
        for k in range(1, DSU_SLOTS + 1):
            self.output(
                f"F_dsu_{k}",
                f"force of DSU {k} on the barge [N] (0 for an unused slot)",
                lambda k=k: self._dsu(k),
                inputs,
            )

    def _barge(self):
        q = [getattr(self, f"{n}_barge") for n in BARGE[:3]]
        v = [getattr(self, f"{n}_barge") for n in BARGE[3:]]
        return q, v

    def _values(self):
        """Every output of the current state and inputs (within one read: computed once)."""
        if self._frozen is not None:
            return self._frozen
        q, v = self._barge()
        return self.unit.outputs(np.array(q), np.array(v))

    def get_real(self, vrs):
        # a read asks for many outputs of one state: compute them once, as arrays, and
        # answer the outputs from them (the parameters and inputs as every slave does)
        if self.unit is None:
            return super().get_real(vrs)
        if self._slots is None:
            self._slots = self._output_slots()
        values = self._values()
        state = self.unit.state.tolist()
        groups = {**values, "state": state, "unused_gap": [UNUSED_GAP], "zero": [0.0]}
        slots = self._slots
        try:
            return [groups[slots[vr][0]][slots[vr][1]] for vr in vrs]
        except KeyError:
            self._frozen = values
            try:
                return super().get_real(vrs)
            finally:
                self._frozen = None

    def _output_slots(self):
        """valueReference -> (group, index) of every output :meth:`get_real` answers from
        its arrays (used slots only: the others keep their getters)."""
        n_legs, n_dsus = len(self.unit.legs), len(self.unit.supports)
        slots = {}
        for v in self.vars.values():
            name = v.name
            if v.causality != Fmi2Causality.output:
                continue
            if name in ("F_heave", "M_roll", "M_pitch"):
                slots[v.value_reference] = (
                    "generalised",
                    ("F_heave", "M_roll", "M_pitch").index(name),
                )
            elif name in ("F_heave_rate", "M_roll_rate", "M_pitch_rate"):
                slots[v.value_reference] = (
                    "generalised_rate",
                    ("F_heave_rate", "M_roll_rate", "M_pitch_rate").index(name),
                )
            elif name.endswith("_deck"):
                slots[v.value_reference] = ("state", DECK_MOTION.index(name))
            else:
                for prefix, group, count in (
                    ("F_lmu_", "force", n_legs),
                    ("gap_indicator_", "gap", n_legs),
                    ("gap_rate_", "rate", n_legs),
                    ("F_dsu_", "dsu", n_dsus),
                ):
                    if name.startswith(prefix):
                        k = int(name[len(prefix) :])
                        unused = ("unused_gap", 0) if group == "gap" else ("zero", 0)
                        slots[v.value_reference] = (group, k - 1) if k <= count else unused
        return slots

    def _generalised(self):
        return self._values()["generalised"]

    def _leg(self, k, what):
        if k > len(self.unit.legs):
            return UNUSED_GAP if what == "gap" else 0.0
        return self._values()[what][k - 1]

    def _dsu(self, k):
        if k > len(self.unit.supports):
            return 0.0
        return self._values()["dsu"][k - 1]

    def build_unit(self, t0):
        legs = [Leg(*r) for r in parse_layout(self.legs, 6, "parameter legs:")]
        dsus = [Support(*r) for r in parse_layout(self.dsus, 5, "parameter dsus:")]
        if not 1 <= len(legs) <= LEG_SLOTS:
            raise ValueError(f"parameter legs: {len(legs)} LMUs; expected 1 to {LEG_SLOTS}")
        if not 3 <= len(dsus) <= DSU_SLOTS:
            raise ValueError(f"parameter dsus: {len(dsus)} DSUs; expected 3 to {DSU_SLOTS}")
        return RigidDeckUnit(deck_body(self), dsus, legs, DOFS, None, t0, g=self.g)

    def do_step(self, current_time, step_size):
        u0 = [getattr(self, f"{n}_barge") for n in BARGE]
        du = [getattr(self, f"d{n}_barge") for n in BARGE]
        self.unit.step(step_size, u0, du)
        self.advance_hermite(step_size)
        return True

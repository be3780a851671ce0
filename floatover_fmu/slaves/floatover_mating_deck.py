"""MatingDeck: the deck of the mating operation, on unilateral DSUs that the jacks lower,
over its LMUs, in heave or in heave, roll and pitch."""

import numpy as np
from pythonfmu import Fmi2Causality
from pythonfmu.default_experiment import DefaultExperiment

from floatover_fmu.models.defaults import DSUS, LEGS
from floatover_fmu.models.rigid import (
    DOF_SETS,
    DOF_VARIABLES,
    Leg,
    MassBody,
    Support,
    motion_units,
    state_names,
)
from floatover_fmu.models.units import MatingDeckUnit
from floatover_fmu.slaves.base import UnitSlave, format_layout, parse_layout
from floatover_fmu.slaves.floatover_deck import deck_body, deck_parameters

#: the LMU contact slots (four legs with curves of eight points) and the DSU slots
LEG_SLOTS = 32
DSU_SLOTS = 8
#: the gap indicator of an unused slot [m]: never crosses
UNUSED_GAP = 1e3
#: the DOFs of its ports: the largest DOF set it moves in
_DOF = DOF_SETS["heave_roll_pitch"]
MOTION = tuple(state_names(_DOF))
_UNITS = tuple(motion_units(_DOF))
FORCES = tuple(DOF_VARIABLES[d].force for d in _DOF)
_FORCE_TEXT = tuple(
    f"{DOF_VARIABLES[d].force_meaning} [{DOF_VARIABLES[d].force_unit}]" for d in _DOF
)
_RATE_TEXT = tuple(
    f"{DOF_VARIABLES[d].force_meaning} [{DOF_VARIABLES[d].force_unit}/s]" for d in _DOF
)


class MatingDeck(UnitSlave):
    """The deck on DSUs that carry compression only, lowered by the jacks' stroke, with the
    LMUs below it; inputs are the barge's motion and the stroke, each with its rate."""

    advances_hermite = True  # its outputs depend on the barge's motion and the stroke

    description = (
        "floatover MatingDeck: the deck of the mating operation on unilateral DSUs lowered by "
        "the jacks' stroke, over its LMUs (a gap indicator per LMU contact and per DSU)"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._slots = None
        self._frozen = None
        self._what = {}  # each output's (group, position) in _values
        self._dof_index = (0,)
        self.string_parameter(
            "dofs", "heave", "the DOF set: 'heave' or 'heave_roll_pitch' (the barge's)"
        )
        deck_parameters(self)
        self.string_parameter(
            "legs",
            format_layout(LEGS),
            "LMU contacts 'name,x,y,gap,k_lmu,b_lmu;...' [-, m, m, m, N/m, N s/m], at most "
            f"{LEG_SLOTS} (a curve's segments each one, closing at its own gap)",
        )
        self.string_parameter(
            "dsus",
            format_layout(DSUS),
            f"DSUs 'name,x,y,k_dsu,dsu_damping_ratio;...' [-, m, m, N/m, -], at most {DSU_SLOTS}",
        )
        for name, unit in zip(MOTION, _UNITS, strict=True):
            self.input(f"{name}_barge", 0.0, f"barge {name} [{unit}]")
        self.input("stroke", 0.0, "the jacks' stroke lowered so far [m]")
        self.input("stroke_rate", 0.0, "time derivative of stroke [m/s]")
        for name, unit in (
            *zip(MOTION, _UNITS, strict=True),
            ("stroke", "m"),
            ("stroke_rate", "m/s"),
        ):
            rate = unit + "/s" if "/" not in unit else unit.replace("/s", "/s^2")
            target = name if name.startswith("stroke") else f"{name}_barge"
            self.input(
                f"d{target}", 0.0, f"rate of {target} over the coming step [{rate}]; 0 holds it"
            )
        for i in range(3):  # each position with its rate: the cubic per DOF
            self.hermite(f"{MOTION[i]}_barge", f"{MOTION[i + 3]}_barge")
        self.hermite("stroke", "stroke_rate")
        inputs = (*(f"{n}_barge" for n in MOTION), "stroke", "stroke_rate")
        for i, (name, text) in enumerate(zip(FORCES, _FORCE_TEXT, strict=True)):
            self._out(
                name,
                f"the DSUs' {text} on the barge, the deck's weight at rest taken off",
                ("generalised", i),
                inputs,
            )
        for i, (name, text) in enumerate(zip(FORCES, _RATE_TEXT, strict=True)):
            self._out(
                f"{name}_rate",
                f"time derivative of the DSUs' {text} on the barge at the end of the step",
                ("generalised_rate", i),
                inputs,
            )
        for i, (name, unit) in enumerate(zip(MOTION, _UNITS, strict=True)):
            self._out(
                f"{name}_deck",
                f"deck {name} from its equilibrium at rest [{unit}]",
                ("motion", i),
                (),
            )
        self._out("F_lmu", "the LMUs' total force on the deck [N]", ("lmu", 0), ())
        self._out(
            "F_dsu",
            "the DSUs' total force on the deck, its weight included [N]",
            ("dsu", 0),
            inputs,
        )
        for k in range(1, LEG_SLOTS + 1):
            self._out(
                f"F_lmu_{k}",
                f"force of LMU contact {k} on the deck [N] (0 for an unused slot)",
                ("force", k - 1),
                (),
            )
            self._out(
                f"gap_indicator_{k}",
                f"LMU contact {k}: w + gap [m]; contact while < 0 ({UNUSED_GAP:g} unused)",
                ("gap", k - 1),
                (),
            )
            self._out(
                f"gap_rate_{k}",
                f"time derivative of gap_indicator_{k} [m/s]",
                ("rate", k - 1),
                (),
            )
        for k in range(1, DSU_SLOTS + 1):
            self._out(
                f"F_dsu_{k}",
                f"force of DSU {k} on the deck, its share of the weight included [N]",
                ("force", -k),
                inputs,
            )
            self._out(
                f"gap_indicator_dsu_{k}",
                f"DSU {k}: its gap [m] (negative: compressed); contact while < 0",
                ("gap", -k),
                inputs,
            )
            self._out(
                f"gap_rate_dsu_{k}",
                f"time derivative of gap_indicator_dsu_{k} [m/s]",
                ("rate", -k),
                inputs,
            )

    # -- outputs ------------------------------------------------------------------------
    def _carriers(self):
        """``[c, c']``: the barge's positions in the unit's DOFs and the stroke, then their
        rates."""
        idx = self._dof_index
        q = [getattr(self, f"{MOTION[i]}_barge") for i in idx]
        v = [getattr(self, f"{MOTION[i + 3]}_barge") for i in idx]
        return np.array((*q, self.stroke, *v, self.stroke_rate))

    def _values(self):
        if self._frozen is not None:
            return self._frozen
        unit = self.unit
        out = unit.outputs(self._carriers())
        n_legs = unit.n_legs
        out["lmu"] = [float(out["force"][:n_legs].sum())]
        out["dsu"] = [float(out["force"][n_legs:].sum())]
        return out

    def _slot(self, what):
        """``(group, position)`` of an output in :meth:`_values`, or a constant."""
        group, k = what
        unit = self.unit
        if group in ("generalised", "generalised_rate"):
            return (group, self._dof_index.index(k)) if k in self._dof_index else ("zero", 0)
        if group == "motion":
            i, rate = k % 3, k >= 3
            if i not in self._dof_index:
                return ("zero", 0)
            return ("state", self._dof_index.index(i) + (unit.n if rate else 0))
        if group in ("lmu", "dsu"):
            return (group, 0)
        if k >= 0:  # an LMU contact's slot
            if k >= unit.n_legs:
                return ("unused_gap", 0) if group == "gap" else ("zero", 0)
            return (group, k)
        j = -k - 1  # a DSU's slot
        if j >= len(unit.supports):
            return ("unused_gap", 0) if group == "gap" else ("zero", 0)
        return (group, unit.n_legs + j)

    def _answer(self, what):
        group, i = self._slot(what)
        if group == "zero":
            return 0.0
        if group == "unused_gap":
            return UNUSED_GAP
        if group == "state":
            return float(self.unit.state[i])
        return float(self._values()[group][i])

    def get_real(self, vrs):
        # a read asks for many outputs of one state: computed once, each output answered
        # from the arrays (parameters and inputs as every slave answers them)
        if self.unit is None:
            return super().get_real(vrs)
        if self._slots is None:
            self._slots = {
                v.value_reference: self._slot(self._what[v.name])
                for v in self.vars.values()
                if v.causality == Fmi2Causality.output and v.name in self._what
            }
        slots = self._slots
        if not all(vr in slots for vr in vrs):
            self._frozen = self._values()
            try:
                return super().get_real(vrs)
            finally:
                self._frozen = None
        values = self._values()
        groups = {
            **values,
            "state": self.unit.state.tolist(),
            "unused_gap": [UNUSED_GAP],
            "zero": [0.0],
        }
        return [float(groups[slots[vr][0]][slots[vr][1]]) for vr in vrs]

    def _out(self, name, description, what, depends):
        """An output answered from :meth:`_values` (``what``: its group and position)."""
        self._what[name] = what
        self.output(name, description, lambda: self._answer(what), depends)

    # -- life cycle -----------------------------------------------------------------------
    def build_unit(self, t0):
        if self.dofs not in ("heave", "heave_roll_pitch"):
            raise ValueError(
                f"parameter dofs={self.dofs!r}: expected 'heave' or 'heave_roll_pitch'"
            )
        dofs = DOF_SETS[self.dofs]
        self._dof_index = tuple(_DOF.index(d) for d in dofs)
        legs = [Leg(*r) for r in parse_layout(self.legs, 6, "parameter legs:")]
        dsus = [Support(*r) for r in parse_layout(self.dsus, 5, "parameter dsus:")]
        if not 1 <= len(legs) <= LEG_SLOTS:
            raise ValueError(f"parameter legs: {len(legs)} LMU contacts; expected 1 to {LEG_SLOTS}")
        if not 1 <= len(dsus) <= DSU_SLOTS:
            raise ValueError(f"parameter dsus: {len(dsus)} DSUs; expected 1 to {DSU_SLOTS}")
        deck = MassBody(self.m_deck) if len(dofs) == 1 else deck_body(self)
        return MatingDeckUnit(deck, dsus, legs, dofs, t0, g=self.g)

    def do_step(self, current_time, step_size):
        c = self._carriers()
        idx = self._dof_index
        dq = [getattr(self, f"d{MOTION[i]}_barge") for i in idx]
        dv = [getattr(self, f"d{MOTION[i + 3]}_barge") for i in idx]
        self.unit.step(step_size, c, np.array((*dq, self.dstroke, *dv, self.dstroke_rate)))
        self.advance_hermite(step_size)
        return True

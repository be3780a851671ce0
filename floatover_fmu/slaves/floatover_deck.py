"""Deck: the deck on its DSUs with the LMUs below it, for every DOF set and layout.

In heave with the lumped layout (``legs`` and ``dsus`` empty: one LMU and one DSU at the
reference point, from ``k_lmu``, ``b_lmu``, ``gap``, ``k_dsu`` and ``dsu_damping_ratio``)
it is the paper's deck, eqs. (12)-(14); with layouts it carries M DSUs and N LMUs at
their positions, in heave, in heave, roll and pitch, or in six DOFs (the LMUs' cones and
the DSUs' shear).

The heave variables come first, in the order and with the value references of the paper's
unit; then the heave, roll and pitch ones; then the six-DOF ones (the barge's surge, sway
and yaw in, the deck's out, the cones' forces and indicators per leg slot), 0 outside six
DOFs (an indicator 1000 m). The lumped LMU's event indicator is ``gap_indicator``, a
layout's are ``gap_indicator_<k>``: the other stays at 1000 m, so no crossing is seen
twice."""

import dataclasses
import operator

import numpy as np
from pythonfmu import Fmi2Causality
from pythonfmu.default_experiment import DefaultExperiment

from floatover_fmu.models import layout  # noqa: F401 - imported with the slave
from floatover_fmu.models.defaults import MASS_3DOF, TABLE1
from floatover_fmu.models.rigid import (
    DOF_SETS,
    DOF_VARIABLES,
    Leg,
    MassBody,
    Support,
    added_dofs,
    motion_meanings,
    motion_units,
    state_names,
)
from floatover_fmu.models.units import RigidDeckUnit
from floatover_fmu.slaves.base import (
    GENERALISED,
    UNUSED_GAP,
    UnitSlave,
    mass_parameters,
    parse_layout,
)

#: the LMU and DSU slots of the model description (a layout uses the first ones)
LEG_SLOTS = 8
DSU_SLOTS = 8
DOFS = DOF_SETS["heave_roll_pitch"]
#: the DOF sets the deck moves in (parameter ``dofs``)
DOF_CHOICES = tuple(DOF_SETS)
#: the paper's outputs (the heave block), answered together by :meth:`Deck._heave_outputs`
HEAVE_OUTPUTS = ("F_dsu", "F_dsu_rate", "z_deck", "v_deck", "F_lmu", "gap_indicator", "gap_rate")
#: the DOFs each DOF set adds to the one before (heave; roll and pitch; surge, sway, yaw)
ADDED = added_dofs()
HEAVE = DOF_SETS["heave"]
#: every DOF's position and rate name, in the models' DOF order
_NAMES = {d: (v.position, v.rate) for d, v in DOF_VARIABLES.items()}
#: a cone's sides, in the order of :meth:`~floatover_fmu.models.units.RigidDeckUnit.cones`
SIDES = ("xp", "xm", "yp", "ym")
#: the cone columns of the parameter ``cones``
CONE_FIELDS = ("name", "z", "k_x", "k_y", "clearance_x", "clearance_y", "cone_slope")


def deck_parameters(slave, mass=True):
    """Register a deck unit's mass properties (``m_deck`` unless not ``mass``, the centre
    of gravity, radii of gyration, product of inertia) and gravity ``g`` as its
    parameters."""
    if mass:
        slave.parameter("m_deck", TABLE1["m_deck"], "deck mass M_D [kg]", positive=True)
    mass_parameters(slave, "deck")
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


class Deck(UnitSlave):
    """The deck on DSUs with LMUs below it, in the barge's DOF set; inputs are the barge's
    motion (eqs. 12-14 in heave with the lumped layout)."""

    advances_hermite = True  # its outputs depend on the barge's motion

    description = (
        "floatover Deck: deck on DSUs with LMU contact, in heave (the lumped layout: one DSU "
        "and one LMU) or in heave, roll and pitch or six DOFs on DSUs and LMUs at their "
        "positions (gap indicators for events)"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._frozen = None
        self._slots = None
        self._picks = {}  # a read's value references -> positions in HEAVE_OUTPUTS (or False)
        self._vr = None  # value references by name, for :meth:`_read`
        # -- heave: the paper's unit (its names and value references) ----------------------
        self.parameter("m_deck", TABLE1["m_deck"], "deck mass M_D [kg]", positive=True)
        self.parameter("k_dsu", TABLE1["k_dsu"], "lumped DSU stiffness K_DSU [N/m]", positive=True)
        self.parameter(
            "dsu_damping_ratio",
            TABLE1["dsu_damping_ratio"],
            "lumped DSU: mu of eq. (14) [-]",
            nonnegative=True,
        )
        self.parameter(
            "k_lmu", TABLE1["k_lmu"], "lumped LMU stiffness K_LMU [N/m]", nonnegative=True
        )
        self.parameter(
            "b_lmu", TABLE1["b_lmu"], "lumped LMU damping B_LMU [N s/m]", nonnegative=True
        )
        self.parameter(
            "gap",
            TABLE1["gap"],
            "lumped LMU: initial gap g between cone and receptor [m]",
            nonnegative=True,
        )
        self.parameter("z0", 0.0, "initial deck heave [m]")
        self.parameter("v0", 0.0, "initial deck velocity [m/s]")
        self._dof_variables((), HEAVE, "", outputs=False)
        heave_in = ("z_barge", "v_barge")
        for name, text, depends in (
            ("F_dsu", "heave force of the DSUs on the barge, eq. (16) [N]", heave_in),
            ("F_dsu_rate", "time derivative of F_dsu at the end of the step [N/s]", heave_in),
            ("z_deck", "deck heave [m]", ()),
            ("v_deck", "deck heave velocity [m/s]", ()),
            ("F_lmu", "mating force of the LMUs on the deck, summed [N]", ()),
            (
                "gap_indicator",
                f"lumped LMU: z_deck + gap [m]; contact while < 0 ({UNUSED_GAP:g} with a "
                "legs layout)",
                (),
            ),
            ("gap_rate", "time derivative of gap_indicator [m/s]", ()),
        ):
            self.output(name, text, lambda name=name: self._heave_value(name), depends)
        # -- heave, roll and pitch; layouts ----------------------------------------------
        self.dof_set("heave_roll_pitch")
        deck_parameters(self, mass=False)
        self.string_parameter(
            "dofs", "heave", "the DOFs the deck moves in: " + ", ".join(DOF_CHOICES)
        )
        self.string_parameter(
            "legs",
            "",
            f"LMUs 'name,x,y,gap,k_lmu,b_lmu;...' [-, m, m, m, N/m, N s/m], at most {LEG_SLOTS}; "
            "empty: one LMU at the reference point (k_lmu, b_lmu, gap)",
        )
        self.string_parameter(
            "dsus",
            "",
            f"DSUs 'name,x,y,k_dsu,dsu_damping_ratio;...' [-, m, m, N/m, -], at most {DSU_SLOTS}; "
            "empty: one DSU at the reference point (k_dsu, dsu_damping_ratio)",
        )
        self._dof_variables(DOFS, ADDED[1], "")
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
                tuple(f"{n}_barge" for n in state_names(DOFS)),
            )

        self._six_variables()

    #: the DOFs whose barge motion is registered so far
    _registered = ()

    def _dof_variables(self, forces, added, note, outputs=True):
        """The barge's motion in the DOFs ``added`` as inputs ``<name>_barge`` (each with
        its rate over the coming step, ``d<name>_barge``; each position and its rate a
        Hermite pair: the cubic per DOF), the DSUs' generalised force on the barge in the
        DOFs ``forces`` with its rates, and the deck's motion in the DOFs ``added``."""
        names, units = state_names(added), motion_units(added)
        for name, unit in zip(names, units, strict=True):
            self.input(f"{name}_barge", 0.0, f"barge {name}{note} [{unit}]")
        for name, unit in zip(names, units, strict=True):
            rate = unit + "/s" if "/" not in unit else unit.replace("/s", "/s^2")
            self.input(
                f"d{name}_barge",
                0.0,
                f"rate of {name}_barge over the coming step [{rate}]; 0 holds it",
            )
        for d in added:
            self.hermite(f"{DOF_VARIABLES[d].position}_barge", f"{DOF_VARIABLES[d].rate}_barge")
        inputs = tuple(f"{n}_barge" for n in state_names(self._registered + tuple(added)))
        self._registered += tuple(added)
        if not outputs:
            return
        for suffix, per, text in (
            ("", "", "the DSUs' {} on the barge{}"),
            (
                "_rate",
                "/s",
                "time derivative of the DSUs' {} on the barge{}, at the end of the step",
            ),
        ):
            for d in forces:
                v = DOF_VARIABLES[d]
                self.output(
                    v.force + suffix,
                    text.format(v.force_meaning, note) + f" [{v.force_unit}{per}]",
                    lambda name=v.force + suffix: self._read(name),
                    inputs,
                )
        for name, meaning in zip(names, motion_meanings(added), strict=True):
            self.output(
                f"{name}_deck",
                f"deck {meaning}",
                lambda name=f"{name}_deck": self._read(name),
                (),
            )

    def _six_variables(self):
        """The six-DOF parameters, inputs and outputs, after the three-DOF ones."""
        self.dof_set("six_dof")
        self.parameter(
            "r_yaw",
            MASS_3DOF["r_yaw_deck"],
            "deck yaw radius of gyration (six DOFs) [m]",
            nonnegative=True,
        )
        self.string_parameter(
            "cones",
            "",
            "six DOFs: the legs' cones 'name,z,k_x,k_y,clearance_x,clearance_y,cone_slope;...' "
            "[-, m, N/m, N/m, m, m, -]; a leg not listed has none",
        )
        self._dof_variables(ADDED[2], ADDED[2], " (six DOFs)")
        for k in range(1, LEG_SLOTS + 1):
            for axis in "xy":
                self.output(
                    f"F_{axis}_{k}",
                    f"LMU {k}'s cone: its horizontal force on the deck along {axis} [N]",
                    lambda name=f"F_{axis}_{k}": self._read(name),
                    (),
                )
            for side in SIDES:
                self.output(
                    f"gap_indicator_{k}_{side}",
                    f"LMU {k}'s cone, side {side}: its clearance less its motion [m]; in "
                    f"contact while < 0 ({UNUSED_GAP:g} without a cone)",
                    lambda name=f"gap_indicator_{k}_{side}": self._read(name),
                    (),
                )
                self.output(
                    f"gap_rate_{k}_{side}",
                    f"time derivative of gap_indicator_{k}_{side} [m/s]",
                    lambda name=f"gap_rate_{k}_{side}": self._read(name),
                    (),
                )

    def _heave_outputs(self):
        """Every output of :data:`HEAVE_OUTPUTS` from one evaluation of the unit."""
        unit = self.unit
        if unit.n == 1:  # heave: the barge's heave and its rate
            values, force = unit.output_values((self.z_barge,), (self.v_barge,))
        else:
            values, force = unit.output_values(*self._barge())
        m, n = self._at_force
        z, vz = unit.motion(0)
        gap, rate = unit.gap_and_rate(0) if self._lumped else (UNUSED_GAP, 0.0)
        lmu = force[0] if self._one_leg else sum(force)
        return [values[m], values[m + n], z, vz, lmu, gap, rate]

    def _heave_value(self, name):
        return self._heave_outputs()[HEAVE_OUTPUTS.index(name)]

    def _read(self, name):
        """One output by name, as :meth:`get_real` answers it."""
        if self._vr is None:
            self._vr = {v.name: v.value_reference for v in self.vars.values()}
        return self.get_real([self._vr[name]])[0]

    def _barge(self):
        dofs = self.unit.dofs if self.unit is not None else DOFS
        q = [getattr(self, f"{_NAMES[d][0]}_barge") for d in dofs]
        v = [getattr(self, f"{_NAMES[d][1]}_barge") for d in dofs]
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
        key = tuple(vrs)
        picks = self._picks.get(key)
        if picks is None:  # the heave block's positions of a read, once per list
            heave = {vr: HEAVE_OUTPUTS.index(name) for vr, name in self._heave_vrs().items()}
            picks = [heave[vr] for vr in vrs] if all(vr in heave for vr in vrs) else False
            self._picks[key] = picks
        if picks:  # the paper's outputs alone: one evaluation, no arrays
            values = self._heave_outputs()
            return [values[k] for k in picks]
        if self._slots is None:
            self._slots = self._output_slots()
            self._reads = {}
        values = self._values()
        read = self._reads.get(key, False)
        if read is False:  # a new set of outputs: which groups it needs, and where
            try:
                read = self._read_plan(vrs)
            except KeyError:  # one without a slot: the getters answer
                read = None
            self._reads[key] = read
        if read is not None:
            groups, at = read
            flat = []
            for group in groups:
                flat += self._group(group, values)
            return [flat[i] for i in at]
        self._frozen = values
        try:
            return super().get_real(vrs)
        finally:
            self._frozen = None

    def _heave_vrs(self) -> dict:
        """valueReference -> name of the heave block's outputs."""
        return {v.value_reference: v.name for v in self.vars.values() if v.name in HEAVE_OUTPUTS}

    def _group(self, name, values):
        if name in values:
            return values[name]
        if name == "heave":
            return self._heave_outputs()
        if name == "state":
            return self.unit.state.tolist()
        if name == "unused_gap":
            return [UNUSED_GAP]
        if name == "zero":
            return [0.0]
        return self.unit.cones()[name]

    def _read_plan(self, vrs):
        """``(groups, positions)`` of a read: the groups its outputs come from, in order, and
        each output's position in them laid end to end (KeyError: one has no slot)."""
        slots = [self._slots[vr] for vr in vrs]
        values = self._values()
        groups, offset = [], {}
        for group, _ in slots:
            if group not in offset:
                offset[group] = sum(len(self._group(g, values)) for g in groups)
                groups.append(group)
        return groups, [offset[g] + i for g, i in slots]

    def _output_slots(self):
        """valueReference -> (group, index) of every output :meth:`get_real` answers from
        its arrays (an unused slot, or a DOF the deck does not move in: 0, or the unused
        gap for an indicator)."""
        unit = self.unit
        n_legs, n_dsus, dofs = len(unit.legs), len(unit.supports), unit.dofs
        if self._lumped:  # the lumped LMU is the heave block's: the slots stay unused
            n_legs = 0
        n = len(dofs)
        position = {f"{_NAMES[d][0]}_deck": i for i, d in enumerate(dofs)}
        position |= {f"{_NAMES[d][1]}_deck": n + i for i, d in enumerate(dofs)}
        force = {DOF_VARIABLES[d].force: i for i, d in enumerate(dofs)}
        zero, unused = ("zero", 0), ("unused_gap", 0)
        slots = {}
        for v in self.vars.values():
            name = v.name
            if v.causality != Fmi2Causality.output:
                continue
            if name in HEAVE_OUTPUTS:
                slot = ("heave", HEAVE_OUTPUTS.index(name))
            elif name in GENERALISED:  # rigid.SIX's forces
                slot = ("generalised", force[name]) if name in force else zero
            elif name.endswith("_rate") and name[: -len("_rate")] in GENERALISED:
                base = name[: -len("_rate")]
                slot = ("generalised_rate", force[base]) if base in force else zero
            elif name.endswith("_deck"):
                slot = ("state", position[name]) if name in position else zero
            elif name.startswith(("gap_indicator_", "gap_rate_")) and name.count("_") == 3:
                kind, k, side = name.rsplit("_", 2)
                k = int(k)
                group = "cone_gap" if kind == "gap_indicator" else "cone_rate"
                if k <= n_legs:
                    slot = (group, 4 * (k - 1) + SIDES.index(side))
                else:
                    slot = unused if group == "cone_gap" else zero
            elif name.startswith(("F_x_", "F_y_")):
                k = int(name[4:])
                slot = ("cone_force", 2 * (k - 1) + "xy".index(name[2])) if k <= n_legs else zero
            else:
                slot = None
                for prefix, group, count in (
                    ("F_lmu_", "force", n_legs),
                    ("gap_indicator_", "gap", n_legs),
                    ("gap_rate_", "rate", n_legs),
                    ("F_dsu_", "dsu", n_dsus),
                ):
                    if name.startswith(prefix):
                        k = int(name[len(prefix) :])
                        slot = (
                            (group, k - 1) if k <= count else (unused if group == "gap" else zero)
                        )
                if slot is None:
                    continue
            slots[v.value_reference] = slot
        return slots

    def _generalised(self):
        return self._values()["generalised"]

    def _leg(self, k, what):
        if self._lumped or k > len(self.unit.legs):
            return UNUSED_GAP if what == "gap" else 0.0
        return self._values()[what][k - 1]

    def _dsu(self, k):
        if k > len(self.unit.supports):
            return 0.0
        return self._values()["dsu"][k - 1]

    #: whether the LMU is the lumped one at the reference point (``legs`` empty)
    _lumped = True

    def acting(self, name):
        # the barge's motion in the deck's DOFs, and its rates
        return name.removeprefix("d") in self.moving

    def build_unit(self, t0):
        if self.dofs not in DOF_CHOICES:
            raise ValueError(
                f"parameter dofs={self.dofs!r}: expected one of {', '.join(DOF_CHOICES)}"
            )
        self._lumped = not self.legs.strip()
        if self._lumped:
            legs = [Leg("LMU", 0.0, 0.0, self.gap, self.k_lmu, self.b_lmu)]
        else:
            legs = [Leg(*r) for r in parse_layout(self.legs, 6, "parameter legs:")]
        if self.dsus.strip():
            dsus = [Support(*r) for r in parse_layout(self.dsus, 5, "parameter dsus:")]
        else:
            dsus = [Support("DSU", 0.0, 0.0, self.k_dsu, self.dsu_damping_ratio)]
        if not 1 <= len(legs) <= LEG_SLOTS:
            raise ValueError(f"parameter legs: {len(legs)} LMUs; expected 1 to {LEG_SLOTS}")
        least = 1 if self.dofs == "heave" else 3  # roll and pitch need three
        if not least <= len(dsus) <= DSU_SLOTS:
            raise ValueError(
                f"parameter dsus={self.dsus!r}: {len(dsus)} DSUs; expected {least} to "
                f"{DSU_SLOTS} in dofs={self.dofs}"
            )
        dofs = DOF_SETS[self.dofs]
        body = deck_body(self)
        if self.dofs == "six_dof" and self._lumped and self.cones.strip():
            raise ValueError(
                f"parameter cones={self.cones!r}: the cones sit on the legs of a legs layout "
                "(legs is empty: the lumped LMU)"
            )
        if self.dofs == "six_dof":
            legs = self._coned(legs)
            body = dataclasses.replace(body, r_yaw=self.r_yaw)
        elif self.cones.strip():
            raise ValueError(
                f"parameter cones={self.cones!r}: the cones act in six DOFs only (dofs=six_dof)"
            )
        self._inputs = [f"{_NAMES[d][0]}_barge" for d in dofs]
        self._inputs += [f"{_NAMES[d][1]}_barge" for d in dofs]
        self._rates = ["d" + name for name in self._inputs]
        self.moving, self._advanced = set(self._inputs), None  # its DOFs' Hermite inputs
        self._step_inputs = operator.itemgetter(*self._inputs)  # two or more: tuples
        self._step_rates = operator.itemgetter(*self._rates)
        q0 = np.zeros(2 * len(dofs))
        q0[0], q0[len(dofs)] = self.z0, self.v0
        # where the heave block's outputs are in the unit's (RigidDeckUnit.output_values)
        self._at_force, self._one_leg = (len(dsus), len(dofs)), len(legs) == 1
        return RigidDeckUnit(body, dsus, legs, dofs, q0, t0, g=self.g)

    def _coned(self, legs):
        """The legs with their cones from the parameter ``cones``."""
        rows = parse_layout(self.cones, len(CONE_FIELDS), "parameter cones:")
        names = [leg.name for leg in legs]
        by_name = {}
        for row in rows:
            if row[0] not in names:
                raise ValueError(
                    f"parameter cones: {row[0]!r} is not a leg (legs: {', '.join(names)})"
                )
            by_name[row[0]] = dict(zip(CONE_FIELDS[1:], row[1:], strict=True))
        return [dataclasses.replace(leg, **by_name.get(leg.name, {})) for leg in legs]

    _inputs = [f"{n}_barge" for n in state_names(DOFS)]
    _rates = [f"d{n}_barge" for n in state_names(DOFS)]

    def do_step(self, current_time, step_size):
        attrs = self.__dict__
        self.unit.step(step_size, self._step_inputs(attrs), self._step_rates(attrs))
        self.advance_hermite(step_size)
        return True

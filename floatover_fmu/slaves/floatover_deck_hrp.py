"""DeckHRP: the deck in heave, roll and pitch (or six DOFs, with the LMUs' cones and the
DSUs' shear) on M DSUs with N LMUs below it.

The six-DOF variables (the barge's surge, sway and yaw in, the deck's out, the cones'
forces and indicators per leg slot) come after the three-DOF ones, whose value references
stay; outside six DOFs they are 0 (an indicator 1000 m)."""

import dataclasses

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
#: six DOFs: surge, sway and yaw of the barge (inputs) and of the deck (outputs)
BARGE_SIX = ("surge", "sway", "psi", "surge_rate", "sway_rate", "psi_rate")
_SIX_UNITS = ("m", "m", "rad", "m/s", "m/s", "rad/s")
#: every DOF's position and rate name, in the models' DOF order
_NAMES = {
    "Heave": ("z", "v"),
    "Roll": ("phi", "phi_rate"),
    "Pitch": ("theta", "theta_rate"),
    "Surge": ("surge", "surge_rate"),
    "Sway": ("sway", "sway_rate"),
    "Yaw": ("psi", "psi_rate"),
}
GENERALISED = ("F_heave", "M_roll", "M_pitch", "F_surge", "F_sway", "M_yaw")
#: a cone's sides, in the order of :meth:`~floatover_fmu.models.units.RigidDeckUnit.cones`
SIDES = ("xp", "xm", "yp", "ym")
#: the cone columns of the parameter ``cones``
CONE_FIELDS = ("name", "z", "k_x", "k_y", "clearance_x", "clearance_y", "cone_slope")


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
        self._vr = None  # value references by name, for :meth:`_read`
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
        self._barge_inputs(BARGE, _BARGE_UNITS, "")
        inputs = tuple(f"{n}_barge" for n in BARGE)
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

        self._six_variables()

    def _barge_inputs(self, names, units, note):
        """The barge's positions and rates ``names`` as inputs ``<name>_barge``, each with
        its rate over the coming step ``d<name>_barge``; each position and its rate a
        Hermite pair (the cubic per DOF)."""
        for name, unit in zip(names, units, strict=True):
            self.input(f"{name}_barge", 0.0, f"barge {name}{note} [{unit}]")
        for name, unit in zip(names, units, strict=True):
            rate = unit + "/s" if "/" not in unit else unit.replace("/s", "/s^2")
            self.input(
                f"d{name}_barge",
                0.0,
                f"rate of {name}_barge over the coming step [{rate}]; 0 holds it",
            )
        for i in range(3):
            self.hermite(f"{names[i]}_barge", f"{names[i + 3]}_barge")

    def _six_variables(self):
        """The six-DOF parameters, inputs and outputs, after the three-DOF ones."""
        self.string_parameter(
            "dofs", "heave_roll_pitch", "the DOFs the deck moves in: heave_roll_pitch or six_dof"
        )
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
        self._barge_inputs(BARGE_SIX, _SIX_UNITS, " (six DOFs)")
        inputs = tuple(f"{n}_barge" for n in BARGE + BARGE_SIX)
        for name, text in (
            ("F_surge", "surge force [N]"),
            ("F_sway", "sway force [N]"),
            ("M_yaw", "yaw moment [N m]"),
        ):
            self.output(
                name,
                f"the DSUs' {text} on the barge (six DOFs: the pads' shear)",
                lambda name=name: self._read(name),
                inputs,
            )
        for name, text in (
            ("F_surge_rate", "surge force [N/s]"),
            ("F_sway_rate", "sway force [N/s]"),
            ("M_yaw_rate", "yaw moment [N m/s]"),
        ):
            self.output(
                name,
                f"time derivative of the DSUs' {text} on the barge at the end of the step",
                lambda name=name: self._read(name),
                inputs,
            )
        for name, unit in zip(BARGE_SIX, _SIX_UNITS, strict=True):
            self.output(
                f"{name}_deck",
                f"deck {name} (six DOFs) [{unit}]",
                lambda name=name: self._read(f"{name}_deck"),
                (),
            )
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
        if self._slots is None:
            self._slots = self._output_slots()
            self._reads = {}
        values = self._values()
        key = tuple(vrs)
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

    def _group(self, name, values):
        if name in values:
            return values[name]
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
        n = len(dofs)
        position = {f"{_NAMES[d][0]}_deck": i for i, d in enumerate(dofs)}
        position |= {f"{_NAMES[d][1]}_deck": n + i for i, d in enumerate(dofs)}
        force = {
            GENERALISED[("Heave", "Roll", "Pitch", "Surge", "Sway", "Yaw").index(d)]: i
            for i, d in enumerate(dofs)
        }
        zero, unused = ("zero", 0), ("unused_gap", 0)
        slots = {}
        for v in self.vars.values():
            name = v.name
            if v.causality != Fmi2Causality.output:
                continue
            if name in GENERALISED:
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
        if self.dofs not in ("heave_roll_pitch", "six_dof"):
            raise ValueError(f"parameter dofs={self.dofs!r}: expected heave_roll_pitch or six_dof")
        dofs = DOF_SETS[self.dofs]
        body = deck_body(self)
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
        return RigidDeckUnit(body, dsus, legs, dofs, None, t0, g=self.g)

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

    _inputs = [f"{n}_barge" for n in BARGE]
    _rates = [f"d{n}_barge" for n in BARGE]

    def do_step(self, current_time, step_size):
        u0 = [getattr(self, name) for name in self._inputs]
        du = [getattr(self, name) for name in self._rates]
        self.unit.step(step_size, u0, du)
        self.advance_hermite(step_size)
        return True

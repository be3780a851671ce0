"""LMUContact: one LMU under a carrier, for every DOF set: eq. (11) at the leg's point
(x, y), in heave alone (the paper's one-body system: the LMU at the reference point, the
carrier's roll and pitch left at 0), in heave, roll and pitch, or in six DOFs with its
cone's horizontal stiffness.

The heave variables come first, in the order and with the value references of the paper's
unit; then the leg's position and the carrier's roll and pitch; then the six-DOF variables
(the cone, the carrier's surge, sway and yaw)."""

import numpy as np
from pythonfmu.default_experiment import DefaultExperiment

from floatover_fmu.models.defaults import TABLE1
from floatover_fmu.models.rigid import (
    DOF_SETS,
    SIX,
    Leg,
    added_dofs,
    closed,
    cone_stops,
    engaged,
    point_row,
    state_names,
)
from floatover_fmu.slaves.base import GENERALISED, UNUSED_GAP, CarrierSlave

#: the DOFs each DOF set adds (heave; roll and pitch; surge, sway and yaw)
ADDED = added_dofs()
HEAVE = DOF_SETS["heave"]
#: the cone's sides: (indicator suffix, axis, direction)
SIDES = (("xp", 0, 1.0), ("xm", 0, -1.0), ("yp", 1, 1.0), ("ym", 1, -1.0))


class _LegLaw:
    """The unit of an LMUContact: eq. (11) at the leg's point and, in six DOFs, the cone's
    sides (:func:`~floatover_fmu.models.rigid.cone_stops`: sleeve and funnel each),
    evaluated on the inputs."""

    def __init__(self, leg):
        self.leg = leg
        self.stops = cone_stops([leg])
        self.vertical = [float(r) for r in point_row(SIX, leg.x, leg.y)]
        self.contacts = (leg, *self.stops)
        self.rows = np.array([c.row(SIX) for c in self.contacts])
        self.gaps = np.array([c.gap for c in self.contacts])
        self.k = np.array([c.stiffness for c in self.contacts])
        self.b = np.array([c.damping for c in self.contacts])
        # each side's sleeve and funnel: the rows of the contacts, by side
        self.sides = {}
        for i, stop in enumerate(self.stops, start=1):
            key = f"{'xy'[stop.axis]}{'p' if stop.direction > 0 else 'm'}"
            self.sides.setdefault(key, [None, None])[1 if stop.funnel else 0] = i

    def snapshot(self):
        return None

    def restore(self, snap):
        pass


class LMUContact(CarrierSlave):
    """The mating force of one LMU at (x, y) on a carrier (the one-body system's barge and
    deck): closed while ``w + gap < 0`` with ``w = z + y phi - x theta``. In six DOFs the
    cone at height ``z`` meets its receptacle's sides along x and y (``k_x``, ``k_y`` with
    their clearances; the receptacle's funnel above the LMU, ``cone_slope``): one event
    indicator per side, the sleeve's gap while the leg is closed and the funnel's while it
    is open (equal as it closes, so the indicator is continuous)."""

    description = (
        "floatover LMUContact: one LMU at (x, y) under a carrier in heave, in heave, roll "
        "and pitch, or in six DOFs with its cone's horizontal stiffness (gap indicators for "
        "events)"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # -- heave: the paper's unit (its names and value references) ----------------------
        self.parameter("k_lmu", TABLE1["k_lmu"], "LMU stiffness K_LMU [N/m]", nonnegative=True)
        self.parameter("b_lmu", TABLE1["b_lmu"], "LMU damping B_LMU [N s/m]", nonnegative=True)
        self.parameter("gap", TABLE1["gap"], "initial gap g [m]", nonnegative=True)
        self.carrier_inputs(state_names(HEAVE))
        self.output(
            "F_lmu",
            "mating force on the carrier at the leg, eq. (11) [N]",
            self._value("F_lmu"),
            ("z_carrier", "v_carrier", "phi_carrier", "theta_carrier")
            + ("phi_rate_carrier", "theta_rate_carrier"),
        )
        self.output(
            "gap_indicator",
            "w + gap [m]; contact while < 0",
            self._value("gap_indicator"),
            ("z_carrier", "phi_carrier", "theta_carrier"),
        )
        self.output(
            "gap_rate",
            "time derivative of gap_indicator [m/s]",
            self._value("gap_rate"),
            ("v_carrier", "phi_rate_carrier", "theta_rate_carrier"),
        )
        # -- heave, roll and pitch: the leg's position, the carrier's roll and pitch -------
        self.dof_set("heave_roll_pitch")
        self.parameter("x", 0.0, "leg position x, to the bow [m]")
        self.parameter("y", 0.0, "leg position y, to port [m]")
        self.carrier_inputs(state_names(ADDED[1]))
        self.generalised_outputs(DOF_SETS["heave_roll_pitch"])
        # -- six DOFs (after the three-DOF variables, whose references stay) -------------
        self.dof_set("six_dof")
        self.parameter("z", 0.0, "six DOFs: the cone's height [m]")
        for axis in "xy":
            self.parameter(
                f"k_{axis}",
                0.0,
                f"six DOFs: the cone's stiffness along {axis} [N/m]",
                nonnegative=True,
            )
            self.parameter(
                f"clearance_{axis}",
                0.0,
                f"six DOFs: the cone's clearance along {axis} in the sleeve [m]",
                nonnegative=True,
            )
        self.parameter(
            "cone_slope",
            1.0,
            "six DOFs: the funnel's widening per metre of the leg's gap [-]",
            nonnegative=True,
        )
        self.carrier_six_inputs()
        self.generalised_outputs(ADDED[2])
        for axis in "xy":
            self.output(
                f"F_{axis}",
                f"the cone's horizontal force on the carrier along {axis} [N]",
                self._value(f"F_{axis}"),
                self.INPUTS,
            )
        for key, axis, sign in SIDES:
            side = f"the cone's {'+' if sign > 0 else '-'}{'xy'[axis]} side"
            self.output(
                f"gap_indicator_{key}",
                f"{side}: its clearance less its motion [m]; in contact while < 0",
                self._value(f"gap_indicator_{key}"),
                self.INPUTS[:6],
            )
            self.output(
                f"gap_rate_{key}",
                f"time derivative of gap_indicator_{key} [m/s]",
                self._value(f"gap_rate_{key}"),
                self.INPUTS,
            )

    def _w(self):
        return self.z_carrier + self.y * self.phi_carrier - self.x * self.theta_carrier

    def _gap(self):
        return self._w() + self.gap

    def _rate(self):
        return self.v_carrier + self.y * self.phi_rate_carrier - self.x * self.theta_rate_carrier

    def evaluate(self, key):
        law = self.unit
        g, rate = self._gap(), self._rate()
        force = law.leg.contact_force(self._w(), rate)
        out = {"gap_indicator": g, "gap_rate": rate, "F_lmu": force, "F_x": 0.0, "F_y": 0.0}
        # the leg's force along its point's vertical motion, per DOF: its generalised force
        for name, row in zip(GENERALISED, law.vertical, strict=True):
            out[name] = row * force
        for name, _, _ in SIDES:
            out[f"gap_indicator_{name}"], out[f"gap_rate_{name}"] = UNUSED_GAP, 0.0
        if not law.stops:
            return out
        n = len(SIX)
        q, qd = np.array(key[:n]), np.array(key[n:])  # SIX's positions, then their rates
        gaps, rates = law.rows @ q + law.gaps, law.rows @ qd
        gaps[0], rates[0] = g, rate  # the leg's own, as above
        mask = 0
        for i in range(len(gaps)):
            if closed(gaps[i], rates[i]):
                mask |= 1 << i
        on = engaged(law.contacts, mask)
        general = np.zeros(n)
        for i in range(1, len(gaps)):
            if on[i]:
                general -= law.k[i] * gaps[i] * law.rows[i]
                stop = law.stops[i - 1]
                out[f"F_{'xy'[stop.axis]}"] += stop.direction * stop.k * gaps[i]
        for name, value in zip(GENERALISED, general, strict=True):
            out[name] += float(value)
        leg_closed = bool(mask & 1)
        for name, (sleeve, funnel) in law.sides.items():
            i = sleeve if leg_closed else funnel
            out[f"gap_indicator_{name}"] = float(gaps[i])
            out[f"gap_rate_{name}"] = float(rates[i])
        out["F_x"], out["F_y"] = float(out["F_x"]), float(out["F_y"])
        return out

    def build_unit(self, t0):
        leg = Leg(
            self.instance_name,
            self.x,
            self.y,
            self.gap,
            self.k_lmu,
            self.b_lmu,
            z=self.z,
            k_x=self.k_x,
            k_y=self.k_y,
            clearance_x=self.clearance_x,
            clearance_y=self.clearance_y,
            cone_slope=self.cone_slope,
        )
        return _LegLaw(leg)

    def do_step(self, current_time, step_size):
        return True

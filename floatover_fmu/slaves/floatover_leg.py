"""LegContact: one LMU on a jacket leg under a carrier in heave, roll and pitch."""

from pythonfmu.default_experiment import DefaultExperiment

from floatover_fmu.models.defaults import TABLE1
from floatover_fmu.models.rigid import Leg, point_row
from floatover_fmu.slaves.base import UnitSlave

CARRIER = ("z", "phi", "theta", "v", "phi_rate", "theta_rate")


class _LegLaw:
    """The unit of a LegContact: eq. (11) at the leg's point, evaluated on the inputs."""

    def __init__(self, leg):
        self.leg = leg
        self.row = point_row(("Heave", "Roll", "Pitch"), leg.x, leg.y)

    def snapshot(self):
        return None

    def restore(self, snap):
        pass


class LegContact(UnitSlave):
    """The mating force of one LMU at (x, y) on a carrier (the one-body system's barge and
    deck): closed while ``w + gap < 0`` with ``w = z + y phi - x theta``."""

    description = (
        "floatover LegContact: one LMU at (x, y) under a carrier in heave, roll and pitch "
        "(gap indicator for events)"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("x", 30.0, "leg position x, to the bow [m]")
        self.parameter("y", 30.0, "leg position y, to port [m]")
        self.parameter("gap", TABLE1["gap"], "initial gap g [m]", nonnegative=True)
        self.parameter("k_lmu", TABLE1["k_lmu"] / 4, "LMU stiffness [N/m]", nonnegative=True)
        self.parameter("b_lmu", TABLE1["b_lmu"], "LMU damping [N s/m]", nonnegative=True)
        units = ("[m]", "[rad]", "[rad]", "[m/s]", "[rad/s]", "[rad/s]")
        for name, unit in zip(CARRIER, units, strict=True):
            self.input(f"{name}_carrier", 0.0, f"carrier {name} {unit}")
        inputs = tuple(f"{n}_carrier" for n in CARRIER)
        self.output(
            "F_lmu", "mating force on the carrier at the leg, eq. (11) [N]", self._force, inputs
        )
        self.output("F_heave", "its heave force on the carrier [N]", self._force, inputs)
        self.output("M_roll", "its roll moment y F [N m]", lambda: self.y * self._force(), inputs)
        self.output(
            "M_pitch", "its pitch moment -x F [N m]", lambda: -self.x * self._force(), inputs
        )
        self.output("gap_indicator", "w + gap [m]; contact while < 0", self._gap, inputs[:3])
        self.output("gap_rate", "time derivative of gap_indicator [m/s]", self._rate, inputs[3:])

    def _w(self):
        return self.z_carrier + self.y * self.phi_carrier - self.x * self.theta_carrier

    def _gap(self):
        return self._w() + self.gap

    def _rate(self):
        return self.v_carrier + self.y * self.phi_rate_carrier - self.x * self.theta_rate_carrier

    def _force(self):
        return self.unit.leg.contact_force(self._w(), self._rate())

    def build_unit(self, t0):
        return _LegLaw(Leg("leg", self.x, self.y, self.gap, self.k_lmu, self.b_lmu))

    def do_step(self, current_time, step_size):
        return True

"""LMUContact: the one-body system's mating force (deck rigid on the barge), eq. (11)."""

from pythonfmu.default_experiment import DefaultExperiment

from floatover_fmu.models.defaults import TABLE1
from floatover_fmu.models.rigid import Leg
from floatover_fmu.slaves.base import Law, UnitSlave


class LMUContact(UnitSlave):
    """Mating force on a carrier from its heave and velocity; no state."""

    description = "floatover LMUContact: piecewise-linear LMU force (gap indicator for events)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("k_lmu", TABLE1["k_lmu"], "LMU stiffness K_LMU [N/m]", nonnegative=True)
        self.parameter("b_lmu", TABLE1["b_lmu"], "LMU damping B_LMU [N s/m]", nonnegative=True)
        self.parameter("gap", TABLE1["gap"], "initial gap g [m]", nonnegative=True)
        self.input("z_carrier", 0.0, "carrier heave [m]")
        self.input("v_carrier", 0.0, "carrier heave velocity [m/s]")
        self.output(
            "F_lmu",
            "mating force on the carrier, eq. (11) [N]",
            self._force,
            ("z_carrier", "v_carrier"),
        )
        self.output(
            "gap_indicator",
            "z_carrier + gap [m]; contact while < 0",
            lambda: self.z_carrier + self.gap,
            ("z_carrier",),
        )
        self.output(
            "gap_rate",
            "time derivative of gap_indicator [m/s]",
            lambda: self.v_carrier,
            ("v_carrier",),
        )

    def _force(self):
        return self.unit.law.contact_force(self.z_carrier, self.v_carrier)

    def build_unit(self, t0):
        return Law(Leg("LMU", 0.0, 0.0, self.gap, self.k_lmu, self.b_lmu))

    def do_step(self, current_time, step_size):
        return True

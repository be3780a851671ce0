"""Mooring: a heave spring-damper, linear or slack/taut, feeding the barge's mooring input."""

from pythonfmu.default_experiment import DefaultExperiment

from floatover_fmu.models.defaults import MOORING
from floatover_fmu.models.systems import Mooring as MooringLaw
from floatover_fmu.slaves.base import Law, UnitSlave


class Mooring(UnitSlave):
    """Heave mooring force from the barge's heave and velocity; no state."""

    description = "floatover Mooring: heave spring-damper, optional slack band"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter(
            "k_mooring", MOORING["k_mooring"], "mooring heave stiffness [N/m]", nonnegative=True
        )
        self.parameter(
            "c_mooring", MOORING["c_mooring"], "mooring heave damping [N s/m]", nonnegative=True
        )
        self.parameter(
            "slack",
            MOORING["slack"],
            "half-width of the slack band [m]; 0: linear",
            nonnegative=True,
        )
        self.input("z", 0.0, "barge heave [m]")
        self.input("v", 0.0, "barge heave velocity [m/s]")
        self.output("F_mooring", "mooring force on the barge [N]", self._force, ("z", "v"))

    def _force(self):
        return self.unit.law.force(self.z, self.v)

    def build_unit(self, t0):
        return Law(MooringLaw(self.k_mooring, self.c_mooring, self.slack))

    def do_step(self, current_time, step_size):
        return True

"""A mooring unit that ends its process at t >= 1 s, as a unit whose native library crashes
would: the test of worker deaths in a batch (not shipped)."""

import os

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


class CrashingMooring(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.z = self.v = 0.0
        self.k_mooring, self.c_mooring, self.slack = 5e6, 0.0, 0.0
        for name, start in (("k_mooring", 5e6), ("c_mooring", 0.0), ("slack", 0.0)):
            self.register_variable(
                Real(
                    name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.tunable,
                    start=start,
                )
            )
        self.register_variable(Real("z", causality=Fmi2Causality.input, start=0.0))
        self.register_variable(Real("v", causality=Fmi2Causality.input, start=0.0))
        self.register_variable(
            Real(
                "F_mooring",
                causality=Fmi2Causality.output,
                initial=Fmi2Initial.exact,
                getter=lambda: -self.k_mooring * self.z,
            )
        )

    def do_step(self, current_time, step_size):
        if current_time + step_size >= 1.0:
            os._exit(70)
        return True

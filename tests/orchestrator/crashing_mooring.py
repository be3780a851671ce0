"""A mooring unit that ends its process at t >= 1 s, as a unit whose native library crashes
would: the test of worker deaths in a batch (not shipped; built with faulty_mooring.py as a
project file)."""

import os

from faulty_mooring import FaultyMooring


class CrashingMooring(FaultyMooring):
    def do_step(self, current_time, step_size):
        if current_time + step_size >= 1.0:
            os._exit(70)
        return True

"""Jacking: the jacks' stroke under the deck's DSUs in time, feeding the MatingDeck's stroke
input. Another tool's jacking or ballast controller replaces it by feeding that input."""

from pythonfmu.default_experiment import DefaultExperiment

from floatover_fmu.models.units import JackingUnit
from floatover_fmu.slaves.base import UnitSlave


class Jacking(UnitSlave):
    """``stroke = rate (t - start)`` from ``start`` until ``stroke_limit`` when
    ``limited``; no inputs."""

    description = "floatover Jacking: the jacks' stroke lowering the DSU tops at a rate"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("rate", 0.1 / 60.0, "stroke rate [m/s]", nonnegative=True)
        self.parameter("start", 0.0, "when the lowering starts [s]", nonnegative=True)
        self.boolean_parameter("limited", False, "whether the stroke stops at stroke_limit")
        self.parameter(
            "stroke_limit", 1.0, "the stroke at which the jacks stop [m]", nonnegative=True
        )
        self.output("stroke", "the stroke lowered so far [m]", lambda: self.unit.stroke(), ())
        self.output(
            "stroke_rate",
            "time derivative of stroke [m/s] (the coming one at a kink)",
            lambda: self.unit.stroke_rate(),
            (),
        )

    def build_unit(self, t0):
        limit = float(self.stroke_limit) if self.limited else None
        return JackingUnit(self.rate, self.start, limit, t0)

    def do_step(self, current_time, step_size):
        self.unit.step(step_size)
        return True

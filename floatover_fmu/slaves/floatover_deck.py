"""Deck: deck mass on the DSU spring-damper with the LMU contact below it: the heave case
of the rigid deck unit (one DSU and one LMU at the reference point)."""

from pythonfmu.default_experiment import DefaultExperiment

from floatover_fmu.models.defaults import TABLE1
from floatover_fmu.models.rigid import Leg, MassBody, Support
from floatover_fmu.models.units import RigidDeckUnit
from floatover_fmu.slaves.base import UnitSlave

HEAVE = ("Heave",)


class Deck(UnitSlave):
    """Eqs. (12)-(14); inputs are the barge's heave and velocity."""

    advances_hermite = True  # its outputs depend on the barge's motion

    description = "floatover Deck: deck on DSUs with LMU contact (gap indicator for events)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._picks = {}  # a read's value references -> positions in OUTPUTS (or False)
        self.parameter("m_deck", TABLE1["m_deck"], "deck mass M_D [kg]", positive=True)
        self.parameter("k_dsu", TABLE1["k_dsu"], "DSU stiffness K_DSU [N/m]", positive=True)
        self.parameter(
            "dsu_damping_ratio", TABLE1["dsu_damping_ratio"], "mu of eq. (14) [-]", nonnegative=True
        )
        self.parameter("k_lmu", TABLE1["k_lmu"], "LMU stiffness K_LMU [N/m]", nonnegative=True)
        self.parameter("b_lmu", TABLE1["b_lmu"], "LMU damping B_LMU [N s/m]", nonnegative=True)
        self.parameter(
            "gap", TABLE1["gap"], "initial gap g between cone and receptor [m]", nonnegative=True
        )
        self.parameter("z0", 0.0, "initial deck heave [m]")
        self.parameter("v0", 0.0, "initial deck velocity [m/s]")
        self.input("z_barge", 0.0, "barge heave [m]")
        self.input("v_barge", 0.0, "barge heave velocity [m/s]")
        self.input("dz_barge", 0.0, "rate of z_barge over the coming step [m/s]; 0 holds it")
        self.input("dv_barge", 0.0, "rate of v_barge over the coming step [m/s^2]")
        self.hermite("z_barge", "v_barge")
        self.output(
            "F_dsu",
            "force of the DSUs on the barge, eq. (16) [N]",
            lambda: self._outputs()[0],
            ("z_barge", "v_barge"),
        )
        self.output(
            "F_dsu_rate",
            "time derivative of F_dsu at the end of the step [N/s]",
            lambda: self._outputs()[1],
            ("z_barge", "v_barge"),
        )
        self.output("z_deck", "deck heave [m]", lambda: float(self.unit.state[0]), ())
        self.output("v_deck", "deck heave velocity [m/s]", lambda: float(self.unit.state[1]), ())
        self.output("F_lmu", "LMU mating force on the deck [N]", lambda: self._outputs()[4], ())
        self.output(
            "gap_indicator",
            "z_deck + gap [m]; contact while < 0",
            lambda: float(self.unit.state[0] + self.gap),
            (),
        )
        self.output(
            "gap_rate",
            "time derivative of gap_indicator [m/s]",
            lambda: float(self.unit.state[1]),
            (),
        )

    #: the outputs :meth:`get_real` answers from one evaluation (:meth:`_outputs`' order)
    OUTPUTS = ("F_dsu", "F_dsu_rate", "z_deck", "v_deck", "F_lmu", "gap_indicator", "gap_rate")

    def _outputs(self):
        """Every output of :data:`OUTPUTS` from one evaluation of the unit."""
        unit = self.unit
        # one DSU: its force, the generalised force (the same) and its rate
        (_, force, rate), (lmu,) = unit.output_values((self.z_barge,), (self.v_barge,))
        z, v = unit.motion(0)
        return [force, rate, z, v, lmu, *unit.gap_and_rate(0)]

    def get_real(self, vrs):
        # a read asks for several outputs of one state: computed once; anything else (a
        # parameter, an input) as every slave answers it
        if self.unit is not None:
            key = tuple(vrs)
            picks = self._picks.get(key)
            if picks is None:  # the positions of a read, once per list of references
                fast = self._output_positions()
                picks = [fast[vr] for vr in vrs] if all(vr in fast for vr in vrs) else False
                self._picks[key] = picks
            if picks:
                values = self._outputs()
                return [values[k] for k in picks]
        return super().get_real(vrs)

    def build_unit(self, t0):
        return RigidDeckUnit(
            MassBody(self.m_deck),
            [Support("DSU", 0.0, 0.0, self.k_dsu, self.dsu_damping_ratio)],
            [Leg("LMU", 0.0, 0.0, self.gap, self.k_lmu, self.b_lmu)],
            HEAVE,
            (self.z0, self.v0),
            t0,
        )

    def do_step(self, current_time, step_size):
        self.unit.step(step_size, (self.z_barge, self.v_barge), (self.dz_barge, self.dv_barge))
        self.advance_hermite(step_size)
        return True

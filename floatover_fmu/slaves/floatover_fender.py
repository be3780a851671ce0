"""Fender: one sway fender between the hull's side and a jacket leg, in six DOFs."""

from pythonfmu.default_experiment import DefaultExperiment

from floatover_fmu.models.rigid import SIX, closed
from floatover_fmu.models.rigid import Fender as FenderLaw
from floatover_fmu.slaves.base import CARRIER, CarrierSlave, Law


class Fender(CarrierSlave):
    """A compression-only spring and damper at (x, y, z) on the carrier's side, ``gap``
    from the leg outboard of it (:class:`~floatover_fmu.models.rigid.Fender`:
    frictionless, it pushes along y only): closed while ``gap - side u_y < 0``, u_y the
    point's motion along y and side +1 on the port side (y > 0), -1 on starboard."""

    description = (
        "floatover Fender: a sway fender between the hull's side and a leg, compression "
        "only, frictionless (gap indicator for events)"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("x", 30.0, "fender position x, to the bow [m]")
        self.parameter("y", 23.0, "fender position y on the hull's side, to port [m]")
        self.parameter("z", 0.0, "fender height [m]")
        self.parameter("gap", 0.5, "gap to the leg at rest [m]", nonnegative=True)
        self.parameter("k_fender", 2e7, "fender stiffness [N/m]", positive=True)
        self.parameter("b_fender", 0.0, "fender damping [N s/m]", nonnegative=True)
        self.carrier_inputs(CARRIER)
        self.carrier_six_inputs()
        self.output(
            "F_fender",
            "the fender's compression force, pushing the hull inboard [N]",
            self._value("F_fender"),
            self.INPUTS,
        )
        self.generalised_outputs(SIX)
        self.output(
            "gap_indicator",
            "gap less the point's motion outboard [m]; in contact while < 0",
            self._value("gap_indicator"),
            self.INPUTS[:6],
        )
        self.output(
            "gap_rate",
            "time derivative of gap_indicator [m/s]",
            self._value("gap_rate"),
            self.INPUTS[6:],
        )

    def evaluate(self, key):
        f = self.unit.law
        side = f.side
        (_, phi, _, _, sway, psi), rates = key[:6], key[6:]
        # the point's motion along y: sway - z phi + x psi
        u = sway - f.z * phi + f.x * psi
        du = rates[4] - f.z * rates[1] + f.x * rates[5]
        g, rate = f.gap - side * u, -side * du
        force = -f.k_fender * g - f.b_fender * rate if closed(g, rate) else 0.0
        push = -side * force  # along y on the hull: inboard
        return {
            "F_fender": force,
            "F_heave": 0.0,
            "M_roll": -f.z * push,
            "M_pitch": 0.0,
            "F_surge": 0.0,
            "F_sway": push,
            "M_yaw": f.x * push,
            "gap_indicator": g,
            "gap_rate": rate,
        }

    def build_unit(self, t0):
        return Law(
            FenderLaw(
                self.instance_name, self.x, self.y, self.z, self.gap, self.k_fender, self.b_fender
            )
        )

    def do_step(self, current_time, step_size):
        return True

"""BargeHRP: the Cummins equation in heave, roll and pitch with the radiation model of
several inputs and outputs, under a wave at a heading."""

import numpy as np
from pythonfmu.default_experiment import DefaultExperiment

# every module a unit needs is imported with the slave, while this FMU's folder exists
from floatover_fmu import files  # noqa: F401
from floatover_fmu.hydro import identification, load, multidof, wamit  # noqa: F401
from floatover_fmu.hydro.cache import cached_matrix_fit
from floatover_fmu.hydro.multidof import SHIPPED_MULTIDOF
from floatover_fmu.models import assembly, layout, rigid, sea  # noqa: F401  # noqa: F401 - imported with the slave
from floatover_fmu.models.defaults import BARGE_DATABASE, HYDRO_3DOF, MASS_3DOF, TABLE1
from floatover_fmu.models.units import RigidBargeUnit
from floatover_fmu.slaves.base import (
    UnitSlave,
    order_parameters,
    sea_scenario,
    wave_parameters,
)

#: the generalised-force input ports (one per LMU or deck unit connected)
PORTS = 8
DOFS = rigid.DOF_SETS["heave_roll_pitch"]
MOTION = (
    ("z", "heave, positive up [m]"),
    ("phi", "roll about x, right-handed (port up) [rad]"),
    ("theta", "pitch about y, right-handed (bow down) [rad]"),
    ("v", "heave velocity [m/s]"),
    ("phi_rate", "roll rate [rad/s]"),
    ("theta_rate", "pitch rate [rad/s]"),
)
FORCES = (
    ("F_heave", "heave force [N]"),
    ("M_roll", "roll moment about x [N m]"),
    ("M_pitch", "pitch moment about y [N m]"),
)


class BargeHRP(UnitSlave):
    """A barge in heave, roll and pitch about the origin on the waterline, midships; inputs
    are generalised forces on PORTS ports, summed."""

    description = (
        "floatover BargeHRP: Cummins heave, roll and pitch + radiation state-space model "
        "(several inputs and outputs), wave excitation at a heading"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=200.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._elevation = None
        self._port_of, self._ports, self._names = None, [], []
        self.string_parameter("hydro", HYDRO_3DOF, "heave-roll-pitch hydro database (.nc)")
        self.parameter(
            "mass", TABLE1["m_barge"], "rigid mass carried by the hull [kg]", positive=True
        )
        for axis in "xyz":
            self.parameter(
                f"{axis}_cog", MASS_3DOF[f"{axis}_cog_barge"], f"centre of gravity {axis} [m]"
            )
        self.parameter(
            "r_roll", MASS_3DOF["r_roll_barge"], "roll radius of gyration [m]", nonnegative=True
        )
        self.parameter(
            "r_pitch", MASS_3DOF["r_pitch_barge"], "pitch radius of gyration [m]", nonnegative=True
        )
        self.parameter("product_xy", 0.0, "product of inertia about the centre of gravity [kg m^2]")
        self.parameter("roll_damping", 0.0, "viscous roll damping [N m s/rad]", nonnegative=True)
        order_parameters(self, BARGE_DATABASE["ssm_order_3dof"])
        wave_parameters(self)
        for name, text in MOTION:
            self.parameter(f"{name}0", 0.0, f"initial {text}")
        for k in range(1, PORTS + 1):
            for name, text in FORCES:
                self.input(f"{name}_{k}", 0.0, f"{text}, port {k}")
                unit = text.rsplit("[", 1)[1].rstrip("]")
                self.input(
                    f"d{name}_{k}",
                    0.0,
                    f"rate of {name}_{k} over the coming step [{unit}/s]; 0 holds it",
                )
        # the Hermite port: generalised forces that come with their time derivatives
        for name, text in FORCES:
            unit = text.rsplit("[", 1)[1].rstrip("]")
            self.input(f"{name}_hermite", 0.0, f"{text} that comes with its derivative")
            self.input(f"{name}_hermite_rate", 0.0, f"time derivative of {name}_hermite [{unit}/s]")
            self.input(
                f"d{name}_hermite", 0.0, f"rate of {name}_hermite over the coming step [{unit}/s]"
            )
            self.input(
                f"d{name}_hermite_rate",
                0.0,
                f"rate of {name}_hermite_rate over the coming step [{unit}/s^2]",
            )
            self.hermite(f"{name}_hermite", f"{name}_hermite_rate")
        for i, (name, text) in enumerate(MOTION):
            self.output(name, text, lambda i=i: float(self.unit.state[i]), ())
        self.output("eta", "wave elevation at the database's origin [m]", self._eta, ())

    def build_unit(self, t0):
        hydro = self.hydro
        if hydro in SHIPPED_MULTIDOF:  # this instance's own copy (another's may be gone)
            hydro = str(self.shipped_file(SHIPPED_MULTIDOF[hydro]))
        try:
            order = None if self.ssm_order_automatic else int(self.ssm_order)
            db, fit = cached_matrix_fit(hydro, order)
        except ValueError as exc:
            raise ValueError(f"parameter hydro={self.hydro!r}: {exc}") from None
        viscous = np.zeros((3, 3))
        viscous[1, 1] = self.roll_damping
        hull = rigid.Hull(DOFS, db.added_mass_inf, db.hydrostatic_stiffness, fit.model, viscous)
        body = rigid.MassBody(
            self.mass,
            (self.x_cog, self.y_cog, self.z_cog),
            self.r_roll,
            self.r_pitch,
            self.product_xy,
        )
        sc = sea_scenario(
            self,
            dofs="heave_roll_pitch",
            wave_height=self.wave_height,
            wave_period=self.wave_period,
            wave_phase=self.wave_phase,
        )
        try:
            excitation, _ = layout.excitation(sc, db, DOFS, 2 * np.pi / self.wave_period)
        except ValueError as exc:
            column = getattr(exc, "column", None) or "sea"
            value = getattr(self, column, self.sea)
            raise ValueError(
                f"parameter {column}={value!r}: {getattr(exc, 'detail', exc)}"
            ) from None
        self._elevation = excitation
        q0 = [getattr(self, f"{name}0") for name, _ in MOTION]
        return RigidBargeUnit(hull, [body], excitation, PORTS, q0, t0, g=db.g)

    def _eta(self):
        return float(self._elevation.elevation(self.unit.time)) if self._elevation else 0.0

    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        # the ports a host writes: only they are read at each step (the others stay 0)
        if self._port_of is None:
            self._port_of = {
                v.value_reference: int(v.name.rsplit("_", 1)[1])
                for v in self.vars.values()
                if v.name.rsplit("_", 1)[0].lstrip("d") in dict(FORCES)
                and v.name.rsplit("_", 1)[1].isdigit()
            }
        for vr in vrs:
            port = self._port_of.get(vr)
            if port is not None and port not in self._ports:
                self._ports = sorted({*self._ports, port})
                self._names = [(f"{n}_{k}", f"d{n}_{k}") for k in self._ports for n, _ in FORCES]

    def do_step(self, current_time, step_size):
        u0 = [getattr(self, a) for a, _ in self._names]
        du = [getattr(self, b) for _, b in self._names]
        hermite = [
            [getattr(self, f"{prefix}{n}_hermite{suffix}") for n, _ in FORCES]
            for prefix, suffix in (("", ""), ("d", ""), ("", "_rate"), ("d", "_rate"))
        ]
        self.unit.step(step_size, u0, du, [hermite])
        return True

"""BargeHRP: the Cummins equation in heave, roll and pitch, or in all six DOFs
(``dofs``), with the radiation model of several inputs and outputs, under a wave at a
heading.

One unit for both DOF sets: the heave, roll and pitch variables come first (their value
references are those of the three-DOF unit), then surge, sway and yaw, which stay 0 in
heave, roll and pitch. In six DOFs the hull's mooring lines (``moorings``, linear in the
horizontal plane) and the surge, sway and yaw damping are the unit's own: they are linear
in its state, so inside it they cost no coupling error; a vendor's mooring model connects
to a force port instead."""

import numpy as np
from pythonfmu.default_experiment import DefaultExperiment

# every module a unit needs is imported with the slave, while this FMU's folder exists
from floatover_fmu import files  # noqa: F401
from floatover_fmu.hydro import identification, load, multidof, wamit  # noqa: F401
from floatover_fmu.hydro.cache import cached_matrix_fit
from floatover_fmu.hydro.multidof import SHIPPED_MULTIDOF
from floatover_fmu.models import assembly, layout, rigid, sea  # noqa: F401  # noqa: F401 - imported with the slave
from floatover_fmu.models.defaults import (
    BARGE_DATABASE,
    HYDRO_3DOF,
    HYDRO_6DOF,
    MASS_3DOF,
    TABLE1,
)
from floatover_fmu.models.units import RigidBargeUnit
from floatover_fmu.slaves.base import (
    UnitSlave,
    order_parameters,
    parse_layout,
    sea_scenario,
    wave_parameters,
)

#: the generalised-force input ports (one per LMU, fender or deck unit connected)
PORTS = 8
#: the DOF sets the unit moves in (parameter ``dofs``)
DOF_CHOICES = ("heave_roll_pitch", "six_dof")
DOFS = rigid.DOF_SETS["heave_roll_pitch"]
#: the mooring lines' fields in the parameter ``moorings`` (name, fairlead, azimuth, k, T, L)
MOORING_FIELDS = 8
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
#: six DOFs: surge, sway and yaw, registered after the three-DOF variables
MOTION_SIX = (
    ("surge", "surge, to the bow [m]"),
    ("sway", "sway, to port [m]"),
    ("psi", "yaw about z, right-handed (bow to port) [rad]"),
    ("surge_rate", "surge velocity [m/s]"),
    ("sway_rate", "sway velocity [m/s]"),
    ("psi_rate", "yaw rate [rad/s]"),
)
FORCES_SIX = (
    ("F_surge", "surge force [N]"),
    ("F_sway", "sway force [N]"),
    ("M_yaw", "yaw moment about z [N m]"),
)
#: every motion output and force input by DOF, in the models' DOF order (rigid.SIX)
_POSITION = {d: MOTION[i][0] for i, d in enumerate(DOFS)} | {
    d: MOTION_SIX[i][0] for i, d in enumerate(("Surge", "Sway", "Yaw"))
}
_RATE = {d: MOTION[i + 3][0] for i, d in enumerate(DOFS)} | {
    d: MOTION_SIX[i + 3][0] for i, d in enumerate(("Surge", "Sway", "Yaw"))
}
_FORCE = {d: FORCES[i][0] for i, d in enumerate(DOFS)} | {
    d: FORCES_SIX[i][0] for i, d in enumerate(("Surge", "Sway", "Yaw"))
}


class BargeHRP(UnitSlave):
    """A barge in heave, roll and pitch (or six DOFs) about the origin on the waterline,
    midships; inputs are generalised forces on PORTS ports, summed."""

    description = (
        "floatover BargeHRP: Cummins heave, roll and pitch (or six DOFs, with mooring lines) + "
        "radiation state-space model (several inputs and outputs), wave excitation at a heading"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=200.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._elevation = None
        self._port_of, self._ports, self._names = None, [], None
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
        self._force_ports(FORCES)
        for name, text in MOTION:
            self.output(name, text, self._reader(name), ())
        self.output("eta", "wave elevation at the database's origin [m]", self._eta, ())
        # -- six DOFs (after the three-DOF variables, whose references stay) -------------
        self._dofs = DOFS
        self.string_parameter(
            "dofs", DOF_CHOICES[0], "the DOFs the hull moves in: " + " or ".join(DOF_CHOICES)
        )
        self.parameter(
            "r_yaw",
            MASS_3DOF["r_yaw_barge"],
            "yaw radius of gyration (six DOFs) [m]",
            nonnegative=True,
        )
        for name in ("surge", "sway", "yaw"):
            unit = "N m s/rad" if name == "yaw" else "N s/m"
            self.parameter(
                f"{name}_damping",
                0.0,
                f"viscous {name} damping (six DOFs) [{unit}]",
                nonnegative=True,
            )
        self.string_parameter(
            "moorings",
            "",
            "six DOFs: mooring lines 'name,x,y,z,azimuth,k,pretension,length;...' [m, deg, "
            "N/m, N, m], each a linear spring in the horizontal plane with its pretension; "
            "empty: none",
        )
        for name, text in MOTION_SIX:
            self.parameter(f"{name}0", 0.0, f"initial {text}")
        self._force_ports(FORCES_SIX)
        for name, text in MOTION_SIX:
            self.output(name, text, self._reader(name), ())

    def _force_ports(self, forces):
        """Each of ``forces`` on PORTS ports (``<name>_<k>`` with its rate ``d<name>_<k>``),
        then on the Hermite port: generalised forces that come with their time derivatives
        (``<name>_hermite``, ``<name>_hermite_rate`` and their rates)."""
        for k in range(1, PORTS + 1):
            for name, text in forces:
                self.input(f"{name}_{k}", 0.0, f"{text}, port {k}")
                unit = text.rsplit("[", 1)[1].rstrip("]")
                self.input(
                    f"d{name}_{k}",
                    0.0,
                    f"rate of {name}_{k} over the coming step [{unit}/s]; 0 holds it",
                )
        for name, text in forces:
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

    def _reader(self, name):
        """The output ``name``'s getter: its DOF's position or rate in the unit's state, 0
        for a DOF the unit does not move in."""

        def read():
            at = self._index.get(name)
            return 0.0 if at is None else float(self.unit.state[at])

        return read

    _index = {}  # an output's position in the unit's state, set at initialisation

    def _layout_moorings(self):
        try:
            rows = parse_layout(self.moorings, MOORING_FIELDS, "parameter moorings:")
            return tuple(rigid.MooringLine(*r) for r in rows)
        except (ValueError, rigid.ParameterError) as exc:
            raise ValueError(f"parameter moorings={self.moorings!r}: {exc}") from None

    def build_unit(self, t0):
        if self.dofs not in DOF_CHOICES:
            raise ValueError(
                f"parameter dofs={self.dofs!r}: expected one of {', '.join(DOF_CHOICES)}"
            )
        dofs = rigid.DOF_SETS[self.dofs]
        six = rigid.is_six(dofs)
        moorings = self._layout_moorings()
        if moorings and not six:
            raise ValueError(
                f"parameter moorings={self.moorings!r}: mooring lines act in six DOFs only "
                "(dofs=six_dof)"
            )
        hydro = self.hydro
        if six and hydro == HYDRO_3DOF:  # the default database: the shipped barge's six DOFs
            hydro = HYDRO_6DOF
        if hydro in SHIPPED_MULTIDOF:  # this instance's own copy (another's may be gone)
            hydro = str(self.shipped_file(SHIPPED_MULTIDOF[hydro]))
        try:
            order = None if self.ssm_order_automatic else int(self.ssm_order)
            db, fit = cached_matrix_fit(hydro, order, dofs=dofs)
        except ValueError as exc:
            raise ValueError(f"parameter hydro={self.hydro!r}: {exc}") from None
        n = len(dofs)
        viscous = np.zeros((n, n))
        viscous[1, 1] = self.roll_damping
        if six:
            for name in ("surge", "sway", "yaw"):
                i = dofs.index(name.capitalize())
                viscous[i, i] = getattr(self, f"{name}_damping")
        hull = rigid.Hull(dofs, db.added_mass_inf, db.hydrostatic_stiffness, fit.model, viscous)
        body = rigid.MassBody(
            self.mass,
            (self.x_cog, self.y_cog, self.z_cog),
            self.r_roll,
            self.r_pitch,
            self.product_xy,
            self.r_yaw if six else None,
        )
        sc = sea_scenario(
            self,
            dofs=self.dofs,
            wave_height=self.wave_height,
            wave_period=self.wave_period,
            wave_phase=self.wave_phase,
        )
        try:
            excitation, _ = layout.excitation(sc, db, dofs, 2 * np.pi / self.wave_period)
        except ValueError as exc:
            column = getattr(exc, "column", None) or "sea"
            value = getattr(self, column, self.sea)
            raise ValueError(
                f"parameter {column}={value!r}: {getattr(exc, 'detail', exc)}"
            ) from None
        self._elevation = excitation
        names = [_POSITION[d] for d in dofs] + [_RATE[d] for d in dofs]
        self._dofs = dofs
        self._index = {name: i for i, name in enumerate(names)}
        self._names = None  # the ports' inputs, in the DOFs' order (set_real)
        q0 = [getattr(self, f"{name}0") for name in names]
        try:
            return RigidBargeUnit(
                hull, [body], excitation, PORTS, q0, t0, g=db.g, moorings=moorings
            )
        except rigid.ParameterError as exc:
            detail = getattr(exc, "detail", exc)
            raise ValueError(f"parameter moorings={self.moorings!r}: {detail}") from None

    def _eta(self):
        return float(self._elevation.elevation(self.unit.time)) if self._elevation else 0.0

    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        # the ports a host writes: only they are read at each step (the others stay 0)
        if self._port_of is None:
            forces = dict(FORCES) | dict(FORCES_SIX)
            self._port_of = {
                v.value_reference: int(v.name.rsplit("_", 1)[1])
                for v in self.vars.values()
                if v.name.rsplit("_", 1)[0].lstrip("d") in forces
                and v.name.rsplit("_", 1)[1].isdigit()
            }
        for vr in vrs:
            port = self._port_of.get(vr)
            if port is not None and port not in self._ports:
                self._ports = sorted({*self._ports, port})
                self._names = None

    def do_step(self, current_time, step_size):
        if self._names is None:  # each port's forces in the DOFs' order
            forces = [_FORCE[d] for d in self._dofs]
            self._names = [(f"{n}_{k}", f"d{n}_{k}") for k in self._ports for n in forces]
            self._hermite_names = [
                [f"{prefix}{n}_hermite{suffix}" for n in forces]
                for prefix, suffix in (("", ""), ("d", ""), ("", "_rate"), ("d", "_rate"))
            ]
        u0 = [getattr(self, a) for a, _ in self._names]
        du = [getattr(self, b) for _, b in self._names]
        hermite = [[getattr(self, n) for n in names] for names in self._hermite_names]
        self.unit.step(step_size, u0, du, [hermite])
        return True

"""Barge: the Cummins equation with the radiation state-space model under waves, for
every DOF set (``dofs``): heave (the paper's barge: the heave database and its one-input
fit), heave, roll and pitch, or six DOFs (the several-DOF databases and their matrix fits,
with the hull's mooring lines in six DOFs).

The heave variables come first, in the order and with the value references of the paper's
unit: its heave force inputs (``F_deck``, ``F_mooring``, the Hermite ``F_hermite``) act
in heave in every DOF set. Then the heave, roll and pitch variables (the mass properties,
the generalised-force ports ``<force>_<k>`` on PORTS ports and the Hermite port), then
surge, sway and yaw, which stay 0 outside six DOFs. In six DOFs the hull's mooring lines
(``moorings``, linear in the horizontal plane) and the surge, sway and yaw damping are the
unit's own: they are linear in its state, so inside it they cost no coupling error; a
vendor's mooring model connects to a force port instead."""

import operator

import numpy as np
from pythonfmu.default_experiment import DefaultExperiment

# every module a unit needs is imported with the slave, while this FMU's folder exists
from floatover_fmu import files  # noqa: F401
from floatover_fmu.hydro import identification, load, multidof, wamit  # noqa: F401
from floatover_fmu.hydro.cache import cached_matrix_fit
from floatover_fmu.hydro.database import SHIPPED
from floatover_fmu.hydro.multidof import SHIPPED_MULTIDOF
from floatover_fmu.models import assembly, layout, rigid, sea  # noqa: F401 - imported with the slave
from floatover_fmu.models.assembly import heave_hull, radiation, sea_state, wave
from floatover_fmu.models.defaults import (
    BARGE_DATABASE,
    HYDRO,
    HYDRO_3DOF,
    HYDRO_6DOF,
    MASS_3DOF,
    TABLE1,
)
from floatover_fmu.models.excitation import parse_components
from floatover_fmu.models.rigid import MassBody
from floatover_fmu.models.units import RigidBargeUnit
from floatover_fmu.slaves.base import (
    UnitSlave,
    mass_parameters,
    order_parameters,
    parse_layout,
    sea_scenario,
    wave_parameters,
)

#: the generalised-force input ports (one per LMU, fender or deck unit connected)
PORTS = 8
#: the DOF sets the unit moves in (parameter ``dofs``)
DOF_CHOICES = tuple(rigid.DOF_SETS)
DOFS = rigid.DOF_SETS["heave_roll_pitch"]
#: the DOFs each DOF set adds to the one before (heave; roll and pitch; surge, sway, yaw)
ADDED = rigid.added_dofs()
#: the mooring lines' fields in the parameter ``moorings`` (name, fairlead, azimuth, k, T, L)
MOORING_FIELDS = 8


def _motion(dofs):
    """``(name, meaning)`` of the positions of ``dofs``, then of their rates."""
    return tuple(zip(rigid.state_names(dofs), rigid.motion_meanings(dofs), strict=True))


def _forces(dofs):
    """``(name, meaning)`` of the generalised force over ``dofs``."""
    v = [rigid.DOF_VARIABLES[d] for d in dofs]
    return tuple((x.force, f"{x.force_meaning} [{x.force_unit}]") for x in v)


MOTION, FORCES = _motion(DOFS), _forces(DOFS)
#: six DOFs: the DOFs they add, registered after the three-DOF variables
MOTION_SIX, FORCES_SIX = _motion(ADDED[2]), _forces(ADDED[2])
_POSITION = {d: v.position for d, v in rigid.DOF_VARIABLES.items()}
_RATE = {d: v.rate for d, v in rigid.DOF_VARIABLES.items()}
_FORCE = {d: v.force for d, v in rigid.DOF_VARIABLES.items()}


#: the heave force inputs of the paper's unit (each with its rate ``d<name>``)
HEAVE_PORTS = ("F_deck", "F_mooring")
#: its Hermite heave input: (value, derivative) and their rates
HEAVE_HERMITE = ("F_hermite", "dF_hermite", "F_hermite_rate", "dF_hermite_rate")
#: each of the paper's heave inputs -> the input it belongs to (a line's, or the Hermite's)
_HEAVE_INPUTS = {p: p for p in HEAVE_PORTS} | {"d" + p: p for p in HEAVE_PORTS}
_HEAVE_INPUTS |= dict.fromkeys(HEAVE_HERMITE, "F_hermite")


class Barge(UnitSlave):
    """A floating barge, eq. (15), in its DOF set about the origin on the waterline,
    midships; inputs are heave forces and generalised forces on PORTS ports, summed."""

    description = (
        "floatover Barge: the Cummins equation in heave, in heave, roll and pitch, or in six "
        "DOFs (with mooring lines) + radiation state-space model, wave excitation at a heading"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=220.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._elevation = None
        self._ports, self._names = [], None
        self._vr_names = None  # value reference -> name, for new_inputs
        #: each generalised-force input's force and port (a number, or "hermite")
        self._port_inputs = {}
        self._written = set()  # the heave block's force inputs a host wrote (several DOFs)
        self._rows = None  # the outputs' rows (get_real), once initialized
        self.string_parameter(
            "hydro",
            HYDRO,
            "hydro database: shipped name or path (.nc, .1); the shipped barge's "
            "(barge) is read for the DOF set (barge_3dof, barge_6dof)",
        )
        self.parameter(
            "mass", TABLE1["m_barge"], "rigid mass carried by the hull [kg]", positive=True
        )
        for name, text, unit in (
            ("added_mass_inf", "A33(inf)", "kg"),
            ("k_hydrostatic", "K33", "N/m"),
        ):
            self.parameter(
                name,
                BARGE_DATABASE[name],
                f"{text} [{unit}], used when {name}_from_database is false (dofs=heave)",
                nonnegative=True,
            )
            self.boolean_parameter(f"{name}_from_database", True, f"{text} from the database")
        order_parameters(self, BARGE_DATABASE["ssm_order"])
        wave_parameters(self)
        self.parameter("z0", 0.0, "initial heave [m]")
        self.parameter("v0", 0.0, "initial heave velocity [m/s]")
        self.input("F_deck", 0.0, "heave force from the deck / DSUs / LMU [N]")
        self.input("F_mooring", 0.0, "heave force from moorings [N]")
        self.input("dF_deck", 0.0, "rate of F_deck over the coming step [N/s]; 0 holds it")
        self.input("dF_mooring", 0.0, "rate of F_mooring over the coming step [N/s]")
        self.input("F_hermite", 0.0, "heave force that comes with its derivative [N]")
        self.input("F_hermite_rate", 0.0, "time derivative of F_hermite [N/s]")
        self.input("dF_hermite", 0.0, "rate of F_hermite over the coming step [N/s]")
        self.input("dF_hermite_rate", 0.0, "rate of F_hermite_rate over the coming step [N/s^2]")
        self.hermite("F_hermite", "F_hermite_rate")
        self.output("z", "heave displacement, positive up [m]", lambda: self.unit.z, ())
        self.output("v", "heave velocity [m/s]", lambda: self.unit.v, ())
        self.output(
            "F_radiation",
            "radiation force -(C xi + D v) [N]",
            lambda: self._row(2, self.unit.radiation_force),
            (),
        )
        self.output(
            "F_excitation",
            "wave excitation force [N]",
            lambda: self._row(3, lambda: self.unit.excitation_force(0)),
            (),
        )
        self.output(
            "eta",
            "wave elevation at the database's origin [m]",
            lambda: self._row(4, self._eta),
            (),
        )
        # -- heave, roll and pitch ---------------------------------------------------------
        self.dof_set("heave_roll_pitch")
        self._dofs = ("Heave",)
        self.string_parameter(
            "dofs", "heave", "the DOFs the hull moves in: " + ", ".join(DOF_CHOICES)
        )
        mass_parameters(self, "barge")
        self.parameter("roll_damping", 0.0, "viscous roll damping [N m s/rad]", nonnegative=True)
        for name, text in MOTION:
            if name not in ("z", "v"):  # the heave block's
                self.parameter(f"{name}0", 0.0, f"initial {text}")
        self._force_ports(FORCES)
        for name, text in MOTION:
            if name not in ("z", "v"):
                self.output(name, text, self._reader(name), ())
        # -- six DOFs (after the three-DOF variables, whose references stay) -------------
        self.dof_set("six_dof")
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

    def _row(self, k, otherwise):
        """Output k of OUTPUTS as get_real gives it with the others (the same float)."""
        if self._rows is None:
            return otherwise()
        return float(self._rows[k] @ self.unit.state)

    #: the outputs :meth:`get_real` answers at once (RigidBargeUnit.output_rows' order): the
    #: forces and the elevation from one product
    OUTPUTS = ("z", "v", "F_radiation", "F_excitation", "eta")

    def get_real(self, vrs):
        # the outputs are linear in the state: one product for a read of several
        if self.unit is not None and self._rows is not None:
            fast = self._output_positions()
            if all(vr in fast for vr in vrs):
                unit = self.unit
                if all(fast[vr] < 2 for vr in vrs):  # z and v alone: no product
                    values = [unit.z, unit.v]
                else:
                    values = (self._rows @ unit.state).tolist()
                    values[0], values[1] = unit.z, unit.v
                return [values[fast[vr]] for vr in vrs]
        return super().get_real(vrs)

    def exit_initialization_mode(self):
        super().exit_initialization_mode()
        self._rows = self.unit.output_rows(elevation=self._elevation is not None)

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
                for what in (f"{name}_{k}", f"d{name}_{k}"):
                    self._port_inputs[what] = (name, k)
        for name, text in forces:
            for what in (f"{name}_hermite", f"{name}_hermite_rate"):
                self._port_inputs[what] = self._port_inputs["d" + what] = (name, "hermite")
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
        self._dofs, self._names = dofs, None
        if self.dofs == "heave":
            return self._heave_unit(t0)
        for name in ("added_mass_inf", "k_hydrostatic"):
            if not getattr(self, f"{name}_from_database"):
                raise ValueError(
                    f"parameter {name}_from_database=false: the database's value is replaced "
                    f"in heave only (dofs=heave); dofs={self.dofs}"
                )
        if not self.force_from_wave:
            raise ValueError(
                "parameter force_from_wave=false: a wave force of its own amplitude is a "
                f"heave input (dofs=heave); dofs={self.dofs}"
            )
        six = rigid.is_six(dofs)
        moorings = self._layout_moorings()
        if moorings and not six:
            raise ValueError(
                f"parameter moorings={self.moorings!r}: mooring lines act in six DOFs only "
                "(dofs=six_dof)"
            )
        hydro = self.hydro
        if hydro == HYDRO:  # the shipped barge: its database of the DOF set
            hydro = HYDRO_3DOF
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
        self._index = {name: i for i, name in enumerate(names)}
        q0 = [getattr(self, f"{name}0") for name in names]
        try:
            return RigidBargeUnit(
                hull, [body], excitation, PORTS, q0, t0, g=db.g, moorings=moorings
            )
        except rigid.ParameterError as exc:
            detail = getattr(exc, "detail", exc)
            raise ValueError(f"parameter moorings={self.moorings!r}: {detail}") from None

    def _heave_unit(self, t0):
        """Heave: the paper's hull (the heave database, its one-input fit, eq. 15)."""
        hydro = self.hydro
        if hydro in SHIPPED:
            hydro = str(self.shipped_file(SHIPPED[hydro]))
        try:
            db, fit = radiation(hydro, None if self.ssm_order_automatic else int(self.ssm_order))
        except ValueError as exc:
            raise ValueError(f"parameter hydro={self.hydro!r}: {exc}") from None
        hull = heave_hull(
            db,
            fit,
            None if self.added_mass_inf_from_database else self.added_mass_inf,
            None if self.k_hydrostatic_from_database else self.k_hydrostatic,
        )
        body = [MassBody(self.mass)]
        if self.sea != "regular":
            try:
                excitation, _ = sea_state(db, sea_scenario(self))
            except ValueError as exc:
                raise ValueError(f"parameter sea={self.sea!r}: {exc}") from None
            self._elevation = excitation
            return self._unit(hull, body, excitation, db, t0)
        components = ()
        if self.wave_components.strip():
            components = tuple(zip(*parse_components(self.wave_components), strict=True))
        try:
            excitation = wave(
                db,
                omega=2 * np.pi / self.wave_period,
                wave_height=self.wave_height,
                wave_phase=self.wave_phase,
                force_amplitude=None if self.force_from_wave else self.force_amplitude,
                components=components,
            )
        except ValueError as exc:
            raise ValueError(f"parameter hydro={self.hydro!r}: {exc}") from None
        self._elevation = excitation if self.force_from_wave else None
        return self._unit(hull, body, excitation, db, t0)

    def _unit(self, hull, body, excitation, db, t0):
        return RigidBargeUnit(hull, body, excitation, 2, (self.z0, self.v0), t0, g=db.g)

    def _eta(self):
        if self._elevation is None:
            return 0.0
        return float(self._elevation.elevation(self.unit.time))

    def acting(self, name):
        # the paper's heave inputs, and the generalised forces of the hull's DOFs
        force = self._port_inputs.get(name, (None,))[0]
        return force is None or force in {_FORCE[d] for d in self._dofs}

    tracks_inputs = True  # the ports a host writes are the ones a step reads

    def new_inputs(self, vrs):
        # the ports a host writes: only they are read at each step (the others stay 0)
        if self._vr_names is None:
            self._vr_names = {v.value_reference: v.name for v in self.vars.values()}
        for vr in vrs:
            name = self._vr_names.get(vr)
            port = self._port_inputs.get(name, (None, None))[1]
            heave = _HEAVE_INPUTS.get(name)
            if port == "hermite":
                heave = "hermite"
            elif port is not None and port not in self._ports:
                self._ports = sorted({*self._ports, port})
                self._names = None
            if heave is not None and heave not in self._written:
                self._written.add(heave)
                self._names = None

    def _inputs(self):
        """Each written port's force inputs and their rates in the DOFs' order, and the
        Hermite inputs: the paper's heave inputs as a heave port of their own."""
        dofs = self._dofs
        forces = [_FORCE[d] for d in dofs]
        n = len(dofs)
        if n == 1:  # heave: the paper's inputs first, always (as the paper's unit)
            lines = [(p, "d" + p) for p in HEAVE_PORTS]
            hermite = [HEAVE_HERMITE]
        else:  # the heave inputs a host wrote, as ports with zero roll and pitch
            lines = [(p, "d" + p) for p in HEAVE_PORTS if p in self._written]
            hermite = [HEAVE_HERMITE] if "F_hermite" in self._written else []
        self._heave_lines, self._heave_hermite = len(lines), len(hermite)
        lines += [(f"{f}_{k}", f"d{f}_{k}") for k in self._ports for f in forces]
        if "hermite" in self._written:
            hermite.append(
                tuple(
                    tuple(f"{prefix}{f}_hermite{suffix}" for f in forces)
                    for prefix, suffix in (("", ""), ("d", ""), ("", "_rate"), ("d", "_rate"))
                )
            )
        return lines, hermite

    def _heave_getters(self, lines, hermite):
        """Heave: each step's inputs as one ``itemgetter`` each (the lines' values, their
        rates, each Hermite input's four values): a few floats read per step."""
        cubics = [hermite[0]] + [tuple(names[0] for names in part) for part in hermite[1:]]
        return (
            operator.itemgetter(*(name for name, _ in lines)),
            operator.itemgetter(*(rate for _, rate in lines)),
            [operator.itemgetter(*names) for names in cubics],
        )

    def do_step(self, current_time, step_size):
        a = self.__dict__
        unit = self.unit
        if self._names is None:
            lines, hermite = self._names = self._inputs()
            if unit.n_dofs == 1:
                self._heave_step = self._heave_getters(lines, hermite)
        if unit.n_dofs == 1:  # the lines are two or more: itemgetter gives tuples
            values, rates, cubics = self._heave_step
            unit.step(step_size, values(a), rates(a), [get(a) for get in cubics])
            return True
        lines, hermite = self._names
        n = unit.n_dofs
        pad = [0.0] * (n - 1)
        k = self._heave_lines
        u0 = [x for name, _ in lines[:k] for x in (a[name], *pad)]
        du = [x for _, rate in lines[:k] for x in (a[rate], *pad)]
        u0 += [a[name] for name, _ in lines[k:]]
        du += [a[rate] for _, rate in lines[k:]]
        cubics = []
        if self._heave_hermite:
            cubics.append([[a[name], *pad] for name in hermite[0]])
        cubics += [
            [[a[name] for name in names] for names in part]
            for part in hermite[self._heave_hermite :]
        ]
        unit.step(step_size, u0, du, cubics)
        return True

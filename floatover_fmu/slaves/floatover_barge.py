"""Barge: Cummins heave with the radiation state-space model in regular or multi-component
waves."""

import numpy as np
from pythonfmu.default_experiment import DefaultExperiment

# every module a unit needs is imported with the slave, while this FMU's folder exists
from floatover_fmu.hydro.database import SHIPPED
from floatover_fmu.models.assembly import heave_hull, radiation, sea_state, wave
from floatover_fmu.models.defaults import BARGE_DATABASE, HYDRO, TABLE1
from floatover_fmu.models.excitation import parse_components
from floatover_fmu.models.rigid import MassBody
from floatover_fmu.models.sea import realisation  # noqa: F401 - imported with the slave
from floatover_fmu.models.units import RigidBargeUnit
from floatover_fmu.slaves.base import (
    UnitSlave,
    order_parameters,
    sea_scenario,
    wave_parameters,
)


class Barge(UnitSlave):
    """Heave of a floating barge, eq. (15): the heave case of the rigid barge unit; inputs
    are external heave forces."""

    description = "floatover Barge: Cummins heave + radiation state-space model, wave excitation"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=220.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._elevation = None
        self._rows = None  # the outputs' rows (get_real), once initialized
        self.string_parameter("hydro", HYDRO, "hydro database: shipped name or path (.nc, .1)")
        self.parameter("mass", TABLE1["m_barge"], "rigid mass moving in heave [kg]", positive=True)
        for name, text, unit in (
            ("added_mass_inf", "A33(inf)", "kg"),
            ("k_hydrostatic", "K33", "N/m"),
        ):
            self.parameter(
                name,
                BARGE_DATABASE[name],
                f"{text} [{unit}], used when {name}_from_database is false",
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

    def build_unit(self, t0):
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

    def do_step(self, current_time, step_size):
        self.unit.step(
            step_size,
            (self.F_deck, self.F_mooring),
            (self.dF_deck, self.dF_mooring),
            ((self.F_hermite, self.dF_hermite, self.F_hermite_rate, self.dF_hermite_rate),),
        )
        return True

"""Barge: Cummins heave with the radiation state-space model in regular waves."""

import numpy as np
from pythonfmu.default_experiment import DefaultExperiment

# every module a unit needs is imported with the slave, while this FMU's folder exists
import floatover_fmu.hydro.wamit  # noqa: F401 - read by load_database for WAMIT files
from floatover_fmu.hydro import fit_radiation, load_database
from floatover_fmu.hydro.database import SHIPPED
from floatover_fmu.models.units import BargeUnit
from floatover_fmu.slaves.base import UnitSlave


class Barge(UnitSlave):
    """Heave of a floating barge, eq. (15); inputs are external heave forces."""

    description = "floatover Barge: Cummins heave + radiation state-space model, regular waves"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=220.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.string_parameter("hydro", "barge", "hydro database: shipped name or path (.nc, .1)")
        self.parameter("mass", 4.59e7, "rigid mass moving in heave [kg]", positive=True)
        self.parameter("added_mass_inf", -1.0, "A33(inf) [kg]; < 0: the database's")
        self.parameter("k_hydrostatic", -1.0, "K33 [N/m]; < 0: the database's")
        self.parameter("ssm_order", 0.0, "radiation model order; 0: automatic", nonnegative=True)
        self.parameter("wave_height", 1.5, "regular wave height H [m]", nonnegative=True)
        self.parameter("wave_period", 22.0, "wave period T [s]", positive=True)
        self.parameter("wave_phase", 0.0, "phase theta of f sin(omega t + theta) [rad]")
        self.parameter("force_amplitude", -1.0, "wave force f [N]; < 0: |F_exc(omega)| H / 2")
        self.parameter("z0", 0.0, "initial heave [m]")
        self.parameter("v0", 0.0, "initial heave velocity [m/s]")
        self.input("F_deck", 0.0, "heave force from the deck / DSUs / LMU [N]")
        self.input("F_mooring", 0.0, "heave force from moorings [N]")
        self.input("dF_deck", 0.0, "rate of F_deck over the coming step [N/s]; 0 holds it")
        self.input("dF_mooring", 0.0, "rate of F_mooring over the coming step [N/s]")
        self.output("z", "heave displacement, positive up [m]", lambda: self.unit.z, ())
        self.output("v", "heave velocity [m/s]", lambda: self.unit.v, ())
        self.output(
            "F_radiation",
            "radiation force -(C xi + D v) [N]",
            lambda: self.unit.radiation_force,
            (),
        )
        self.output(
            "F_excitation", "wave excitation force [N]", lambda: self.unit.excitation_force, ()
        )

    def build_unit(self, t0):
        hydro = self.hydro
        if hydro in SHIPPED:
            hydro = self.shipped_file(SHIPPED[hydro])
        try:
            db = load_database(hydro)
        except ValueError as exc:
            raise ValueError(f"parameter hydro={self.hydro!r}: {exc}") from None
        order = int(round(self.ssm_order)) or None
        fit = fit_radiation(db, order=order)
        a_inf = fit.report.A_inf if self.added_mass_inf < 0 else self.added_mass_inf
        k33 = db.hydrostatic_stiffness if self.k_hydrostatic < 0 else self.k_hydrostatic
        omega = 2 * np.pi / self.wave_period
        force = self.force_amplitude
        if force < 0:
            if db.excitation_force is None:
                raise ValueError(
                    f"parameter hydro={self.hydro!r} has no excitation_force; set force_amplitude"
                )
            force = float(np.interp(omega, db.omega, np.abs(db.excitation_force))) * (
                self.wave_height / 2
            )
        return BargeUnit(
            self.mass, a_inf, k33, fit.model, force, omega, self.wave_phase, self.z0, self.v0, t0
        )

    def do_step(self, current_time, step_size):
        self.unit.step(step_size, (self.F_deck, self.F_mooring), (self.dF_deck, self.dF_mooring))
        return True

"""Barge: Cummins heave with the radiation state-space model in regular or multi-component
waves."""

import numpy as np
from pythonfmu.default_experiment import DefaultExperiment

# every module a unit needs is imported with the slave, while this FMU's folder exists
from floatover_fmu.hydro.database import SHIPPED
from floatover_fmu.models.assembly import floating, radiation, wave
from floatover_fmu.models.defaults import HYDRO, TABLE1, WAVE
from floatover_fmu.models.excitation import parse_components
from floatover_fmu.models.units import BargeUnit
from floatover_fmu.slaves.base import UnitSlave


class Barge(UnitSlave):
    """Heave of a floating barge, eq. (15); inputs are external heave forces."""

    description = "floatover Barge: Cummins heave + radiation state-space model, wave excitation"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=220.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.string_parameter("hydro", HYDRO, "hydro database: shipped name or path (.nc, .1)")
        self.parameter("mass", TABLE1["m_barge"], "rigid mass moving in heave [kg]", positive=True)
        self.parameter("added_mass_inf", -1.0, "A33(inf) [kg]; < 0: the database's")
        self.parameter("k_hydrostatic", -1.0, "K33 [N/m]; < 0: the database's")
        self.parameter("ssm_order", 0.0, "radiation model order; 0: automatic", nonnegative=True)
        self.parameter(
            "wave_height", WAVE["wave_height"], "regular wave height H [m]", nonnegative=True
        )
        self.parameter("wave_period", WAVE["wave_period"], "wave period T [s]", positive=True)
        self.parameter("wave_phase", 0.0, "phase theta of f sin(omega t + theta) [rad]")
        self.parameter("force_amplitude", -1.0, "wave force f [N]; < 0: |F_exc(omega)| H / 2")
        self.string_parameter(
            "wave_components",
            "",
            "wave components 'omega,amplitude,phase;...' [rad/s, m, rad] with eta = sum a "
            "cos(omega t + phase); empty: the regular wave above",
        )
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
            hydro = str(self.shipped_file(SHIPPED[hydro]))
        try:
            db, fit = radiation(hydro, int(round(self.ssm_order)) or None)
        except ValueError as exc:
            raise ValueError(f"parameter hydro={self.hydro!r}: {exc}") from None
        body = floating(
            db,
            fit,
            self.mass,
            None if self.added_mass_inf < 0 else self.added_mass_inf,
            None if self.k_hydrostatic < 0 else self.k_hydrostatic,
        )
        components = ()
        if self.wave_components.strip():
            components = tuple(zip(*parse_components(self.wave_components), strict=True))
        try:
            excitation = wave(
                db,
                omega=2 * np.pi / self.wave_period,
                wave_height=self.wave_height,
                wave_phase=self.wave_phase,
                force_amplitude=None if self.force_amplitude < 0 else self.force_amplitude,
                components=components,
            )
        except ValueError as exc:
            raise ValueError(f"parameter hydro={self.hydro!r}: {exc}") from None
        return BargeUnit(body, excitation, self.z0, self.v0, t0)

    def do_step(self, current_time, step_size):
        self.unit.step(step_size, (self.F_deck, self.F_mooring), (self.dF_deck, self.dF_mooring))
        return True

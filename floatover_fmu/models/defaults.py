"""Default values, each defined once: Table 1 of the paper, the Andreaus oscillator of
section 3, the shipped mooring, and the regular wave a unit starts with.

The monolithic models, the scenario reader and the FMUs' start values all read these.
A33(inf) and K33 default to the hydro database's own values (see the README on Table 1's
A33(inf)).
"""

#: Table 1 of the paper [kg, kg, N/m, N/m, N s/m, m, -]
TABLE1 = {
    "m_barge": 4.59e7,
    "m_deck": 2.02e7,
    "k_dsu": 3.97e9,
    "k_lmu": 6.5e8,
    "b_lmu": 0.0,
    "gap": 0.0,
    "dsu_damping_ratio": 0.05,
}

#: the Andreaus oscillator, eqs. (7)-(9) [kg, N/m, N/m, N s/m, N s/m, m]
ANDREAUS = {"mass": 1.0, "k1": 1.0, "k2": 1e3, "b1": 6.2e-4, "b2": 6.2, "delta": 1.0}

#: the regular wave of a unit that is given none: the paper's Fig. 11 T = 22 s case [m, s]
WAVE = {"wave_height": 1.5, "wave_period": 22.0}

#: the heave mooring of the shipped system two_body_mooring.ssd [N/m, N s/m, m]
MOORING = {"k_mooring": 5e6, "c_mooring": 0.0, "slack": 0.0}

#: the shipped hydro database a barge reads unless told otherwise
HYDRO = "barge"

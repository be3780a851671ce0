"""Default values, each defined once: Table 1 of the paper, the Andreaus oscillator of
section 3, the shipped mooring, and the regular wave a unit starts with.

The monolithic models, the scenario reader and the FMUs' start values all read these.
A33(inf) and K33 default to the hydro database's own values (see the README on Table 1's
A33(inf)).
"""

import math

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

#: what the shipped barge databases give, as the FMUs' real defaults of the values a unit
#: takes from its database unless told otherwise (``*_from_database`` and the like): A33(inf)
#: [kg] and K33 [N/m] of ``barge``, its automatic radiation model order, its frequency range
#: [rad/s], the automatic order of ``barge_3dof``'s fit, and the wave force |F_exc| H / 2 [N]
#: of the default wave (a test checks each against the databases)
BARGE_DATABASE = {
    "added_mass_inf": 193940725.4072243,
    "k_hydrostatic": 92837508.88500002,
    "ssm_order": 9,
    "omega_min": 0.02,
    "omega_max": 2.47,
    "ssm_order_3dof": 30,
    "force_amplitude": 4.319313e7,
}

#: the heave mooring of the shipped system two_body_mooring.ssd [N/m, N s/m, m]
MOORING = {"k_mooring": 5e6, "c_mooring": 0.0, "slack": 0.0}

#: the shipped hydro database a barge reads unless told otherwise
HYDRO = "barge"

# -- heave, roll and pitch (an example layout, not data of the paper) ----------------------
#: the shipped database of heave, roll and pitch with headings 90..180 deg
HYDRO_3DOF = "barge_3dof"

#: mass distribution [m]: centres of gravity (x, y, z) from the origin on the waterline,
#: midships, and radii of gyration about the body's own centre of gravity (x: roll, y: pitch).
#: The barge's centre (with its ballast) lies 2 m below the waterline; the deck's 25 m above.
MASS_3DOF = {
    "x_cog_barge": 0.0,
    "y_cog_barge": 0.0,
    "z_cog_barge": -2.0,
    "r_roll_barge": 16.0,
    "r_pitch_barge": 50.0,
    "x_cog_deck": 0.0,
    "y_cog_deck": 0.0,
    "z_cog_deck": 25.0,
    "r_roll_deck": 20.0,
    "r_pitch_deck": 25.0,
    # six DOFs: about sqrt(r_roll^2 + r_pitch^2), a flat plate's (a box 198 m x 47 m gives 59 m)
    "r_yaw_barge": 52.5,
    "r_yaw_deck": 32.0,
}

# -- six DOFs (an example slot, not data of the paper) -------------------------------------
#: the shipped database of all six DOFs with headings 0..180 deg (360 by the symmetry)
HYDRO_6DOF = "barge_6dof"

#: linear viscous damping of surge, sway and yaw, as a fraction of critical of the moored
#: mode [-] (docs/six_dof.md)
HORIZONTAL_DAMPING_RATIO = 0.05

#: the LMU cones' height and horizontal stiffness of the default legs in six DOFs: the cones
#: 20 m above the waterline (under the deck), each as stiff across as along (a quarter of
#: Table 1's k_lmu) beyond 0.05 m of clearance, the receptacles' funnels with faces at
#: 45 deg [m, N/m, m, -]
LEG_HORIZONTAL = {
    "z": 20.0,
    "k_x": TABLE1["k_lmu"] / 4,
    "k_y": TABLE1["k_lmu"] / 4,
    "clearance_x": 0.05,
    "clearance_y": 0.05,
    "cone_slope": 1.0,
}

#: four sway fenders on the hull's sides abreast the legs (x = ±30 m), 0.5 m from the
#: legs: (name, x [m], y [m], z [m], gap [m], k_fender [N/m], b_fender [N s/m]); the sides'
#: half-beams there are 22.62 m (bow side) and 24.01 m (stern side)
FENDERS = (
    ("FA1", 30.0, 22.62, 0.0, 0.5, 5e6, 0.0),
    ("FA2", 30.0, -22.62, 0.0, 0.5, 5e6, 0.0),
    ("FB1", -30.0, 24.01, 0.0, 0.5, 5e6, 0.0),
    ("FB2", -30.0, -24.01, 0.0, 0.5, 5e6, 0.0),
)

#: four mooring lines from fairleads near the corners, each 45 deg off the barge's axis:
#: (name, x, y, z [m], azimuth [deg], k [N/m], pretension [N], length [m]); moored periods
#: about 52 s in surge, 61 s in sway and 38 s in yaw with the shipped mass
MOORING_LINES = (
    ("M1", 95.0, 20.0, 0.0, 45.0, 5e5, 1e6, 500.0),
    ("M2", 95.0, -20.0, 0.0, -45.0, 5e5, 1e6, 500.0),
    ("M3", -95.0, 20.0, 0.0, 135.0, 5e5, 1e6, 500.0),
    ("M4", -95.0, -20.0, 0.0, -135.0, 5e5, 1e6, 500.0),
)

#: linear viscous roll damping of the hull, as a fraction of critical [-]
ROLL_DAMPING_RATIO = 0.05

#: the deck's plan [m]: a rectangle centred on the origin, length along x and width along y
DECK_PLAN = {"deck_length": 80.0, "deck_width": 70.0}

#: four LMUs on jacket legs outboard of the barge sides (half-beam 23.3 m midships), each a
#: quarter of Table 1's lumped LMU: (name, x [m], y [m], gap [m], k_lmu [N/m], b_lmu [N s/m])
LEGS = (
    ("A1", 30.0, 30.0, 0.0, TABLE1["k_lmu"] / 4, 0.0),
    ("A2", 30.0, -30.0, 0.0, TABLE1["k_lmu"] / 4, 0.0),
    ("B1", -30.0, 30.0, 0.0, TABLE1["k_lmu"] / 4, 0.0),
    ("B2", -30.0, -30.0, 0.0, TABLE1["k_lmu"] / 4, 0.0),
)

#: six DSUs in two rows on the barge deck, each a sixth of Table 1's DSU stiffness:
#: (name, x [m], y [m], k_dsu [N/m], dsu_damping_ratio [-])
DSUS = tuple(
    (f"D{i + 1}", x, y, TABLE1["k_dsu"] / 6, TABLE1["dsu_damping_ratio"])
    for i, (x, y) in enumerate(
        [(30.0, 18.0), (30.0, -18.0), (0.0, 18.0), (0.0, -18.0), (-30.0, 18.0), (-30.0, -18.0)]
    )
)


def nominal_by_unit(force, k_heave, omega, arm=None, angle=None, moment=None) -> dict:
    """A coupling signal's nominal size by its SI unit: a force of ``force`` [N] (a wave's
    force on the barge), the heave it causes on the hydrostatic spring ``k_heave`` [N/m]
    and the velocity of that heave at ``omega`` [rad/s]; with a lever ``arm`` [m] (the
    legs' from the centre), an angle (``angle``, or the heave over the lever), a moment
    (``moment``, or the force times the lever), and each one's rates: what the master
    holds a coupling error relative to, and what a model description's ``nominal``
    says."""
    force = max(float(force), 1.0)
    heave = force / float(k_heave)
    sizes = {"m": heave, "N": force}
    if arm is not None:
        sizes["rad"] = heave / arm if angle is None else angle
        sizes["N m"] = force * arm if moment is None else moment
    for unit, size in list(sizes.items()):
        sizes[f"{unit}/s"] = size * omega
        if unit in ("N", "N m"):  # a force's rate of change of rate (its Hermite input's)
            sizes[f"{unit}/s^2"] = size * omega**2
    return sizes


#: the nominal sizes of the units' coupling variables in their model descriptions: those of
#: the default wave on the shipped barge, with the legs' lever (:data:`LEGS`)
NOMINAL = nominal_by_unit(
    BARGE_DATABASE["force_amplitude"],
    BARGE_DATABASE["k_hydrostatic"],
    2 * math.pi / WAVE["wave_period"],
    arm=abs(LEGS[0][1]),
)

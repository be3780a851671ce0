"""Irregular seas: spectra, their realisation, the exact solver with many components, and
the linear barge's response statistics against its transfer function."""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from floatover_fmu.models import rigid, sea, systems
from floatover_fmu.models.assembly import heave_hull, radiation, sea_state
from floatover_fmu.models.excitation import WaveExcitation, excitation_per_unit_amplitude
from floatover_fmu.models.reference import run_reference
from floatover_fmu.models.scenario import Scenario

LIMITS = (0.02, 2.47)  # the barge database's frequency range [rad/s]


@pytest.mark.parametrize(("gamma", "tp"), [(1.0, 8.0), (3.3, 12.0), (7.0, 16.0)])
def test_jonswap_m0_is_hs_squared_over_16(gamma, tp):
    """The normalisation: the spectrum's integral over (0, inf) (adaptive quadrature, apart
    from the normalising code) is Hs^2 / 16 to 1e-8."""
    s = sea.spectral_sea("jonswap", 2.0, tp, gamma)
    wp = 2 * np.pi / tp
    total = sum(quad(s, a, b, limit=200, epsrel=1e-12)[0] for a, b in ((0, wp), (wp, 5 * wp)))
    total += quad(s, 5 * wp, np.inf, limit=200)[0]
    assert total == pytest.approx(2.0**2 / 16, rel=1e-8)


@pytest.mark.parametrize("kind", ["jonswap", "pierson_moskowitz"])
def test_discretised_m0_is_the_band_integral(kind):
    """sum a_k^2 / 2 equals the quadrature of S over the band within 1e-6 (the bins'
    integrals are exact whatever frequencies are drawn), and with the default band that is
    Hs^2 / 16 (1 - lost_energy_fraction)."""
    spectrum = sea.spectral_sea(kind, 1.5, 12.0)
    real = sea.realise(spectrum, 200, 7, None, LIMITS)
    lo, hi = real.band
    band = quad(spectrum, lo, hi, limit=400, epsrel=1e-12)[0]
    assert real.m0 == pytest.approx(band, rel=1e-6)
    assert band == pytest.approx(1.5**2 / 16 * (1 - real.lost_energy_fraction), rel=1e-6)
    # the band is the 99.9 % band, clipped at the database's 2.47 rad/s for Tp = 12 s
    assert hi == LIMITS[1]
    assert 1e-3 < real.lost_energy_fraction < 1e-2


def test_peak_is_at_tp_within_one_bin():
    real = sea.realise(sea.spectral_sea("jonswap", 1.5, 10.0), 200, 1, None, LIMITS)
    width = (real.band[1] - real.band[0]) / 200
    k = int(np.argmax(real.amplitude))
    centre = real.band[0] + (k + 0.5) * width
    assert abs(centre - 2 * np.pi / 10.0) <= width


def test_components_sit_in_their_bins_and_change_with_the_seed():
    a = sea.realise(sea.spectral_sea("jonswap", 1.5, 12.0), 100, 1, None, LIMITS)
    b = sea.realise(sea.spectral_sea("jonswap", 1.5, 12.0), 100, 2, None, LIMITS)
    edges = np.linspace(*a.band, 101)
    assert np.all((a.omega >= edges[:-1]) & (a.omega <= edges[1:]))
    np.testing.assert_array_equal(a.amplitude, b.amplitude)  # the bins' energies
    assert not np.allclose(a.phase, b.phase) and not np.allclose(a.omega, b.omega)
    # not evenly spaced: the record does not repeat after 2 pi / d omega
    assert np.std(np.diff(a.omega)) > 0.1 * np.diff(edges).mean()


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_three_hour_elevation_std(seed):
    """Over 3 hours the realised std of eta is within 3 % of sqrt(m0) for each seed."""
    real = sea.realise(sea.spectral_sea("jonswap", 1.5, 12.0), 200, seed, None, LIMITS)
    t = np.arange(0.0, 3 * 3600.0, 0.25)
    assert np.std(real.elevation(t)) == pytest.approx(math.sqrt(real.m0), rel=0.03)


def test_pierson_moskowitz_is_jonswap_with_gamma_one():
    w = np.linspace(0.1, 3.0, 500)
    np.testing.assert_allclose(
        sea.spectral_sea("pierson_moskowitz", 2.0, 9.0)(w),
        sea.spectral_sea("jonswap", 2.0, 9.0, 1.0)(w),
        rtol=1e-13,
        atol=0,
    )
    a = sea.realise(sea.spectral_sea("pierson_moskowitz", 2.0, 9.0), 50, 3, None, LIMITS)
    b = sea.realise(sea.spectral_sea("jonswap", 2.0, 9.0, 1.0), 50, 3, None, LIMITS)
    np.testing.assert_allclose(a.amplitude, b.amplitude, rtol=1e-13)
    np.testing.assert_array_equal(a.omega, b.omega)


def test_swell_adds_its_energy():
    wind = sea.spectral_sea("jonswap", 1.5, 8.0)
    both = sea.spectral_sea("jonswap", 1.5, 8.0, swell=(1.0, 16.0, 3.3))
    assert both.m0 == pytest.approx((1.5**2 + 1.0**2) / 16)
    w = np.linspace(0.2, 2.0, 2000)
    peaks = np.flatnonzero((both(w)[1:-1] > both(w)[:-2]) & (both(w)[1:-1] > both(w)[2:]))
    assert len(peaks) == 2  # a two-peaked sea
    assert np.all(both(w) >= wind(w))


def test_heave_force_phase_tends_to_the_elevation_phase(barge):
    """As omega -> 0 the heave force per unit amplitude tends to the hydrostatic rho g A_wp
    = K33 in phase with the elevation (capytaine's convention): at the database's lowest
    frequency, arg X is within 1e-3 rad of 0 and |X| within 1 % of K33."""
    magnitude, phase = excitation_per_unit_amplitude(barge, [barge.omega[0]])
    assert abs(phase[0]) < 1e-3
    assert magnitude[0] == pytest.approx(barge.hydrostatic_stiffness, rel=0.01)
    # the realised force's phase is the elevation's minus arg X
    exc = WaveExcitation.from_database(barge, [0.05], [1.0], [0.3])
    t = np.linspace(0, 200, 2001)
    eta = np.cos(0.05 * t + 0.3)
    shift = np.angle(np.sum(exc.force(t) * np.exp(-1j * 0.05 * t))) - np.angle(
        np.sum(eta * np.exp(-1j * 0.05 * t))
    )
    assert abs(shift) < 1e-3


def test_elevation_file_round_trips():
    """A record of components on its own Fourier grid (periodic over the record) comes
    back as those components, to round-off; energy outside the database's range is
    dropped and reported."""
    duration, dt = 1800.0, 0.5
    t = np.arange(0.0, duration, dt)
    k = np.arange(60, 400, 7)
    omega = 2 * np.pi * k / duration
    amplitude = 0.1 + 0.05 * np.sin(k)
    phase = np.mod(1.3 * k, 2 * np.pi)
    eta = np.cos(np.multiply.outer(t + 100.0, omega) + phase) @ amplitude
    back = sea.components_from_elevation(t + 100.0, eta, LIMITS, "test")
    np.testing.assert_allclose(back.omega, omega, rtol=1e-12)
    np.testing.assert_allclose(back.amplitude, amplitude, rtol=1e-9)
    np.testing.assert_allclose(back.elevation(t + 100.0), eta, atol=1e-9)
    assert back.lost_energy_fraction < 1e-12
    slow = eta + 0.2 * np.cos(2 * np.pi * 2 / duration * t)  # 0.007 rad/s: below the data
    clipped = sea.components_from_elevation(t, slow, LIMITS, "test")
    lost = 0.2**2 / 2 / (0.2**2 / 2 + np.sum(amplitude**2) / 2)
    assert clipped.lost_energy_fraction == pytest.approx(lost, rel=1e-9)


# -- the exact solver with many components ------------------------------------------------
def _one_body(excitation, *, superposed=None, k_lmu=6.5e8, gap=0.0):
    db, fit = radiation("barge")
    sc = Scenario("one_body")
    leg = rigid.Leg("LMU", 0.0, 0.0, gap, k_lmu, 0.0)
    body = [rigid.MassBody(sc.body_mass)]
    model = rigid.one_body_model(heave_hull(db, fit), body, [leg], excitation)
    return rigid.solver(model, excitation, superposed=superposed), leg


def test_superposed_form_equals_the_augmented_one(barge):
    """The same 3-component sea through both exact forms (the forcing states in the
    state, and the particular solutions superposed): states to 1e-10 of their range and
    event times to the 1e-9 s time tolerance."""
    exc = WaveExcitation.from_database(barge, [0.45, 0.52, 0.6], [0.5, 0.6, 0.4], [0.1, 2.0, 4.0])
    runs = []
    for superposed in (False, True):
        system, _ = _one_body(exc, superposed=superposed)
        runs.append(system.simulate(np.zeros(system.n), 600.0, 12 / 64, record_from=100.0))
    a, b = runs
    assert len(a.events) == len(b.events) > 50
    np.testing.assert_allclose(b.x, a.x, atol=1e-10 * np.ptp(a.x, axis=0).max())
    assert max(abs(p.t - q.t) for p, q in zip(a.events, b.events, strict=True)) < 3e-9


def test_contact_in_irregular_sea_against_solve_ivp(barge):
    """600 s of a 50-component JONSWAP sea with LMU contact: the exact solver against
    DOP853 (rtol 1e-10, restarted at every event). The same impact count, impact times
    within 1e-6 s and peak LMU force within 1e-6 relative."""
    real = sea.realise(sea.spectral_sea("jonswap", 1.5, 12.0), 50, 11, None, LIMITS)
    exc = WaveExcitation.from_database(barge, real.omega, real.amplitude, real.phase)
    system, contact = _one_body(exc)
    assert isinstance(system, systems.SuperposedSystem)
    h = 12 / 64
    traj = system.simulate(np.zeros(system.n), 600.0, h)
    hits = [e for e in traj.events if e.direction > 0]
    peaks = system.maxima(
        np.array([e.state for e in hits]),
        np.array([e.t for e in hits]),
        np.array([nxt.t - e.t for e, nxt in zip(hits, traj.events[1::2], strict=False)]),
        1,
        system.layout.leg_rows(system.n, 0)[0][:1],
    )[:, 0]

    def rhs(mode):
        a = system.physical(mode)
        const = -a @ system.modes[mode].const
        return lambda t, x: a @ x + const + system.e_force * exc.force(t)

    def gap(t, x):
        return x[0] + contact.gap

    t, x, mode = 0.0, np.zeros(system.n), 0
    times, forces = [], []
    while t < 600.0:
        gap.terminal, gap.direction = True, (-1 if mode == 0 else 1)
        sol = solve_ivp(
            rhs(mode),
            (t, 600.0),
            x,
            method="DOP853",
            rtol=1e-10,
            atol=1e-12,
            events=gap,
            dense_output=True,
        )
        if mode == 1:  # the peak LMU force of this contact, from the dense output
            tt = np.linspace(t, sol.t[-1], 2001)
            forces.append(np.max(-contact.k_lmu * (sol.sol(tt)[0] + contact.gap)))
        if sol.status != 1:
            break
        t, x = sol.t_events[0][0], sol.y_events[0][0]
        if mode == 0:
            times.append(t)
        mode = 1 - mode
    assert len(times) == len(hits) > 20
    np.testing.assert_allclose([e.t for e in hits], times, atol=1e-6, rtol=0)
    # the dense output sampled at 2001 points is within (w dt)^2 / 8 ~ 1e-7 of the peak
    n = min(len(forces), len(peaks))
    np.testing.assert_allclose(peaks[:n], forces[:n], rtol=1e-6)


def _transfer(system, omega, row):
    """The model's own response per unit force at omega: row . (i w I - A)^-1 e."""
    a = system.physical(0)
    return np.array(
        [row @ np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, system.e_force) for w in omega]
    )


@pytest.fixture(scope="module")
def linear_barge_runs():
    recs = []
    for seed in range(10):
        sc = Scenario(
            "one_body",
            sea="jonswap",
            hs=1.5,
            tp=12.0,
            seed=seed,
            k_lmu=0.0,
            duration=3 * 3600.0,
            transient=600.0,
        )
        recs.append((sc, run_reference(sc)))
    return recs


def test_linear_barge_heave_std_from_the_rao(linear_barge_runs):
    """k_lmu = 0, 3 hours of Hs 1.5 m, Tp 12 s: the heave and heave-velocity std equal
    sqrt(sum a_k^2 |RAO(omega_k)|^2 / 2) within 2 % for each seed, and within 0.5 % in
    the mean over 10 seeds (a 3-hour record's std scatters by about 0.5 %: fixed seeds
    0-9, not chosen)."""
    db, _ = radiation("barge")
    ratios_z, ratios_v = [], []
    for sc, rec in linear_barge_runs:
        excitation, real = sea_state(db, sc)
        system, _ = _one_body(excitation, k_lmu=0.0)
        n = system.n
        force = real.amplitude * np.abs(excitation.X[:, 0])
        rz = _transfer(system, real.omega, np.eye(n)[0])
        rv = _transfer(system, real.omega, np.eye(n)[1])
        expected_z = math.sqrt(np.sum(force**2 * np.abs(rz) ** 2) / 2)
        expected_v = math.sqrt(np.sum(force**2 * np.abs(rv) ** 2) / 2)
        ratios_z.append(rec.series["z"].std(ddof=0) / expected_z)
        ratios_v.append(rec.series["v"].std(ddof=0) / expected_v)
    np.testing.assert_allclose(ratios_z, 1.0, atol=0.02)
    np.testing.assert_allclose(ratios_v, 1.0, atol=0.02)
    assert abs(np.mean(ratios_z) - 1) < 0.005
    assert abs(np.mean(ratios_v) - 1) < 0.005


def test_linear_barge_rao_is_the_frequency_domain_one(barge):
    """The model's transfer function against the database's own RAO (A(omega), B(omega)):
    within 3 % over the band of a Tp = 12 s sea (the radiation fit's 2 % target and the
    heave resonance's sensitivity)."""
    db, fit = radiation("barge")
    sc = Scenario("one_body")
    hull = heave_hull(db, fit)
    exc = WaveExcitation.from_database(barge, [0.5], [1.0], [0.0])
    system, _ = _one_body(exc, k_lmu=0.0, superposed=True)
    omega = np.linspace(0.35, 1.2, 30)
    model = np.abs(_transfer(system, omega, np.eye(system.n)[0]))
    a = np.interp(omega, barge.omega, barge.added_mass)
    b = np.interp(omega, barge.omega, barge.radiation_damping)
    mass, k33 = sc.body_mass, hull.buoyancy[0, 0]
    direct = 1 / np.abs(-(omega**2) * (mass + a) - 1j * omega * b + k33)
    np.testing.assert_allclose(model, direct, rtol=0.03)

"""Kung's realization, balanced truncation and the fits of the shipped databases."""

import numpy as np
import pytest
from scipy import linalg

from floatover_fmu.errors import IdentificationError
from floatover_fmu.hydro import fit_radiation
from floatover_fmu.hydro.identification import StateSpace, balanced_truncation, kung, to_continuous


def random_stable_system(poles, seed):
    """A real system with the given poles (conjugate pairs), random input and output maps."""
    rng = np.random.default_rng(seed)
    blocks = []
    for p in poles:
        if p.imag > 0:
            blocks.append(np.array([[p.real, p.imag], [-p.imag, p.real]]))
        elif p.imag == 0:
            blocks.append(np.array([[p.real]]))
    a = linalg.block_diag(*blocks)
    t = rng.normal(size=a.shape)
    a = t @ a @ np.linalg.inv(t)
    return StateSpace(a, rng.normal(size=(a.shape[0], 1)), rng.normal(size=(1, a.shape[0])))


@pytest.mark.parametrize(
    "poles",
    [
        [-0.3 + 1.2j, -0.3 - 1.2j],
        [-0.2 + 0.7j, -0.2 - 0.7j, -1.1 + 2.5j, -1.1 - 2.5j],
    ],
)
def test_kung_recovers_poles(poles):
    """Exact samples of a 2- and 4-state impulse response: the Hankel matrix has rank n, so
    Kung's realization and the matrix logarithm return the poles to round-off; 1e-6 is
    the issue's acceptance, far above round-off (~1e-12 here)."""
    system = random_stable_system(np.array(poles), seed=len(poles))
    dt = 0.1
    h = system.impulse(np.arange(120) * dt)
    a_d, b_d, c_d, sv = kung(h, dt, len(poles))
    a, b, c = to_continuous(a_d, b_d, c_d, dt)
    found = np.sort_complex(np.linalg.eigvals(a))
    np.testing.assert_allclose(found, np.sort_complex(np.array(poles)), atol=1e-6)
    # rank n: the next Hankel singular value is round-off
    assert sv[len(poles)] < 1e-10 * sv[0]
    # and the continuous model reproduces the impulse response
    np.testing.assert_allclose(
        StateSpace(a, b, c).impulse(np.arange(120) * dt), h, atol=1e-9 * np.abs(h).max()
    )


def test_balanced_truncation_error_bound():
    """Moore's balanced truncation: the H-infinity error is at most twice the sum of the
    discarded Hankel singular values (Glover 1984), and the reduced model is stable."""
    poles = np.array([-0.1 + 1j, -0.1 - 1j, -0.5 + 3j, -0.5 - 3j, -2.0 + 0j, -4 + 6j, -4 - 6j])
    full = random_stable_system(poles, seed=7)
    w = np.r_[0.0, np.geomspace(1e-3, 1e3, 4000)]
    for r in (2, 3, 5):
        a, b, c, hsv = balanced_truncation(full.A, full.B, full.C, r)
        reduced = StateSpace(a, b, c)
        assert np.all(reduced.poles.real < 0)
        err = np.max(np.abs(full.frequency_response(w) - reduced.frequency_response(w)))
        assert err <= 2 * hsv[r:].sum() * (1 + 1e-9)
    # full order: the transfer function is kept to round-off
    a, b, c, _ = balanced_truncation(full.A, full.B, full.C, 7)
    np.testing.assert_allclose(
        StateSpace(a, b, c).frequency_response(w), full.frequency_response(w), rtol=1e-8, atol=1e-10
    )


def test_kung_rejects_too_high_order():
    with pytest.raises(IdentificationError, match="order=30 must be between 1 and 10"):
        kung(np.ones(20), 0.1, 30)


def test_hemisphere_order5(hemisphere):
    """The issue's acceptance for `floatover hydro fit hemisphere --order 5`, and the paper's
    statement (section 4.1, Fig. 5) that order 5 reproduces h33(t)."""
    fit = fit_radiation(hemisphere, order=5)
    rep = fit.report
    assert rep.order == 5 and rep.stable and rep.passive
    assert rep.irf_r2 > 0.999
    assert rep.B_max_rel_err < 0.01
    assert rep.A_max_rel_err < 0.03


def test_irf_r2_alone_misleads(hemisphere):
    """Order 3 matches h(t) with R^2 > 0.999 but its added mass is off by > 20 %: why the
    automatic choice looks at the frequency-domain errors."""
    rep = fit_radiation(hemisphere, order=3).report
    assert rep.irf_r2 > 0.999
    assert rep.A_max_rel_err > 0.2
    auto = fit_radiation(hemisphere).report
    assert auto.order > 3 and max(auto.A_max_rel_err, auto.B_max_rel_err) < 0.02


def test_barge_automatic(barge):
    """The issue's acceptance for `floatover hydro fit barge` (automatic order, at most 10)."""
    rep = fit_radiation(barge).report
    assert rep.order <= 10 and rep.stable and rep.passive
    assert rep.B_max_rel_err < 0.03 and rep.A_max_rel_err < 0.03


def test_passivity_is_enforced_and_reported(hemisphere):
    """A fit whose Re K(jw) dips below zero is made passive by a feedthrough D = -min Re K;
    afterwards Re K >= 0 on a dense grid reaching far beyond the data, and the note says
    what changed."""
    fit = fit_radiation(hemisphere, order=3)
    rep = fit.report
    assert rep.passivity_enforced and rep.feedthrough_added > 0
    assert fit.model.D == pytest.approx(rep.feedthrough_added)
    w = np.r_[np.linspace(0.0, 50.0, 20001)[1:], np.geomspace(50, 1e4, 500)]
    assert fit.model.frequency_response(w).real.min() >= 0
    assert "feedthrough D" in rep.notes[0]


def test_overrides(hemisphere):
    """An A(inf) override is used as given and a lower cut-off moves the tail."""
    fit = fit_radiation(hemisphere, order=5, added_mass_inf=9000.0, cutoff=4.0)
    assert fit.report.A_inf == 9000.0 and fit.report.A_inf_source == "override"
    assert fit.report.cutoff == 4.0 and fit.irf.tail.cutoff == 4.0


def test_missing_added_mass_inf_is_estimated(hemisphere):
    """Without A(inf) in the data it is estimated from eq. (3a); for the hemisphere the
    estimate is within 1 % of the BEM value (the IRF is converged, and eq. 3a is exact)."""
    from dataclasses import replace

    fit = fit_radiation(replace(hemisphere, added_mass_inf=None), order=5)
    assert fit.report.A_inf_source == "eq. (3a)"
    assert fit.report.A_inf == pytest.approx(hemisphere.added_mass_inf, rel=0.01)


def test_a_fit_is_the_same_whatever_the_callers_blas_threads():
    """The radiation fits pin BLAS to one thread: the heave fit of the shipped barge and the
    3 x 3 fit of barge_3dof (order 30) made under one and under two threads are equal to the
    last bit. Unpinned, the 3 x 3 fits differed in their passivity feedthrough (2e-4 N s/m
    on D) and in the state basis the SVDs chose, and the fit cache keeps whichever came
    first."""
    from threadpoolctl import threadpool_limits

    from floatover_fmu.hydro import load_database
    from floatover_fmu.hydro.identification import fit_radiation, fit_radiation_matrix
    from floatover_fmu.hydro.multidof import read_multidof

    three, heave = read_multidof("barge_3dof"), load_database("barge")
    models = []
    for threads in (1, 2):
        with threadpool_limits(limits=threads, user_api="blas"):
            models.append((fit_radiation_matrix(three, order=30).model, fit_radiation(heave).model))
    for one, two in zip(*models, strict=True):
        for name in "ABCD":
            np.testing.assert_array_equal(getattr(one, name), getattr(two, name), err_msg=name)

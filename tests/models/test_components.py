"""A wave of several components, end to end: superposition in the linear barge, the exact
solver against an independent integrator with contact, and the co-simulation of the FMUs
against the monolithic run."""

import numpy as np
import pytest

from floatover_fmu.models.excitation import WaveExcitation, format_components, parse_components
from floatover_fmu.models.reference import build_system
from floatover_fmu.models.scenario import Scenario

# two components (T = 9 s and 17 s, heights 0.8 m and 1.0 m), elevation phases 0.3 and -1.1
COMPONENTS = ((2 * np.pi / 9, 0.4, 0.3), (2 * np.pi / 17, 0.5, -1.1))


def _scenario(components, **kw):
    return Scenario(system="one_body", components=components, wave_period=17.0, **kw)


def test_two_components_superpose_in_the_linear_barge():
    """k_lmu = 0: the response to both components is the sum of the responses to each, to
    1e-10 of its range (the solver is exact and linear; what is left is round-off)."""
    runs = []
    for comps in (COMPONENTS, COMPONENTS[:1], COMPONENTS[1:]):
        system, period, _ = build_system(_scenario(comps, k_lmu=0.0))
        x0 = np.zeros(system.n)
        runs.append(system.simulate(x0, 20 * period, period / 128).x[:, 0])
    both, first, second = runs
    assert np.ptp(both) > 0.1
    np.testing.assert_allclose(both, first + second, rtol=0, atol=1e-10 * np.ptp(both))


def test_component_force_follows_capytaines_convention(barge):
    """F(t) = sum a |X| cos(w t + p - arg X); at the hydrostatic limit the heave force is in
    phase with the elevation (arg X -> 0 as w -> 0) and |X| -> rho g A_wp = K33."""
    exc = WaveExcitation.from_database(barge, [barge.omega[0]], [1.0], [0.0])
    x = exc.X[0, 0]
    assert abs(np.angle(x)) < 0.05
    assert abs(x) == pytest.approx(barge.hydrostatic_stiffness, rel=0.05)
    t = np.linspace(0, 30, 7)
    np.testing.assert_allclose(
        exc.force(t), abs(x) * np.cos(exc.omega[0] * t - np.angle(x)), rtol=1e-12, atol=1e-3
    )


def test_regular_wave_is_the_papers_sine():
    """The paper's regular wave is f sin(w t + theta) whatever X's phase."""
    exc = WaveExcitation.regular(1.5, 0.7, 0.4, 2e7)
    t = np.linspace(0, 40, 11)
    np.testing.assert_allclose(exc.force(t), 1.5e7 * np.sin(0.7 * t + 0.4), rtol=1e-12, atol=1e-5)


def test_components_text_round_trip():
    w, a, p = parse_components(format_components(*zip(*COMPONENTS, strict=True)))
    np.testing.assert_array_equal(np.c_[w, a, p], np.array(COMPONENTS))


def test_two_components_with_contact_against_solve_ivp():
    """With the LMU, the exact solver and DOP853 (rtol 1e-11, restarted at every event)
    see the same impacts, at the same times to 1e-6 s, with the same peak LMU force to
    1e-6 relative (the issue's acceptance)."""
    from scipy.integrate import solve_ivp
    from test_exact_solver import _rhs_factory  # the same independent right-hand side

    system, period, _ = build_system(_scenario(COMPONENTS))
    x0 = np.zeros(system.n)
    x0[0] = 0.05
    t_end = 6 * period
    traj = system.simulate(x0, t_end, period / 256)
    rhs, gap = _rhs_factory(system)
    gap.terminal = True
    t, x, contact, events = 0.0, x0.copy(), False, []
    opts = dict(method="DOP853", rtol=1e-11, atol=1e-13)
    while t < t_end:
        sol = solve_ivp(rhs, (t, t_end), x, events=gap, args=(contact,), **opts)
        t, x = sol.t[-1], sol.y[:, -1]
        if sol.status == 1:
            t, x = sol.t_events[0][0], sol.y_events[0][0]
            events.append((t, x.copy(), contact))
            contact = not contact
            sol = solve_ivp(rhs, (t, t + 1e-7), x, args=(contact,), **opts)
            t, x = sol.t[-1], sol.y[:, -1]
    assert len(events) == len(traj.events) >= 10
    t_exact = np.array([e.t for e in traj.events])
    np.testing.assert_allclose(t_exact, [e[0] for e in events], rtol=0, atol=1e-6)
    k_lmu = 6.5e8
    for (ta, xa, _), (tb, _, _), e in zip(
        events[0::2], events[1::2], traj.events[0::2], strict=False
    ):
        fine = np.linspace(ta, tb, 400)
        ref = solve_ivp(rhs, (ta, tb), xa, t_eval=fine, args=(True,), **opts)
        sub = system.simulate(e.state, tb, (tb - ta) / 399, t0=e.t)
        assert k_lmu * np.max(-sub.x[:, 0]) == pytest.approx(k_lmu * np.max(-ref.y[0]), rel=1e-6)


def test_two_components_coupled_equal_monolithic(fmu_dir):
    """The same two-component one-body case through the FMUs (the Barge's wave_components)
    in coupled mode: peak LMU force and penetration within 0.5 % of the monolithic run's,
    the same number of impacts."""
    from orchestrator.scenario.coupled import run_coupled
    from orchestrator.scenario.run import run_scenario

    sc = _scenario(COMPONENTS, n_periods=4, transient_periods=0)
    mono, mono_summary = run_scenario(sc)
    from orchestrator.scenario.results import summarize

    coupled = run_coupled(sc, directory=fmu_dir)
    summary = summarize(coupled, None)
    assert mono_summary["max_lmu_force"] > 1e6
    for key in ("max_lmu_force", "max_penetration"):
        assert summary[key] == pytest.approx(mono_summary[key], rel=5e-3), key
    n = (mono.events["kind"] == "penetration").sum()
    assert (coupled.events["kind"] == "penetration").sum() == n

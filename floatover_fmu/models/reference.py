"""The monolithic reference run: one scenario in, recorded time series and events out.

This is the one narrow function through which the orchestrator reaches the
monolithic models (:func:`run_reference`). Its input is a validated scenario
(a mapping of the columns documented in ``scenarios/README.md``), its output a
:class:`Recording` of plain pandas tables that the analysis reads, the same as
for a co-simulation.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from floatover_fmu.hydro import fit_radiation, load_database
from floatover_fmu.models import systems
from floatover_fmu.models.systems import ParameterError

#: Table 1 of the paper (A33(inf) and K33 default to the database's values: see the docs)
TABLE1 = {
    "m_barge": 4.59e7,
    "m_deck": 2.02e7,
    "k_dsu": 3.97e9,
    "k_lmu": 6.5e8,
    "b_lmu": 0.0,
    "gap": 0.0,
    "dsu_damping_ratio": 0.05,
}


@dataclass
class Recording:
    """What a run produced.

    Attributes
    ----------
    series : DataFrame
        Index ``t`` [s]; columns ``z, v`` (the impacting body: the barge for the
        one-body system, the deck for the two-body system, x for Andreaus), and
        the other states and forces by name [m, m/s, N].
    events : DataFrame
        Columns ``t`` [s], ``kind`` (``penetration`` or ``separation``),
        ``z`` [m], ``v`` [m/s].
    period : float
        Forcing period T [s].
    meta : dict
        Scenario, derived parameters and provenance.
    """

    series: pd.DataFrame
    events: pd.DataFrame
    period: float
    meta: dict = field(default_factory=dict)


@functools.lru_cache(maxsize=16)
def _radiation(hydro: str, order, cutoff):
    db = load_database(hydro)
    return db, fit_radiation(db, order=order, cutoff=cutoff)


def warm_radiation(row):
    """Fit (and cache in this process) the radiation model a scenario row will use."""
    order, cutoff = _get(row, "ssm_order"), _get(row, "cutoff")
    _radiation(
        str(_get(row, "hydro", "barge")),
        None if order is None else int(order),
        None if cutoff is None else float(cutoff),
    )


def _get(row, key, default=None):
    value = row.get(key, default)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return default
    return value


def build_system(row):
    """The system, initial state, and derived quantities of a scenario row."""
    kind = row["system"]
    period = float(row["wave_period"]) if kind != "andreaus" else 2 * np.pi / float(row["omega"])
    omega = 2 * np.pi / period
    phase = float(_get(row, "wave_phase", 0.0))
    derived = {"omega": omega}
    if kind == "andreaus":
        p = systems.Andreaus(
            **{
                k: float(_get(row, k, getattr(systems.Andreaus, k)))
                for k in ("mass", "k1", "k2", "b1", "b2", "delta")
            }
        )
        forcing = systems.Forcing(float(row["force_amplitude"]), omega, phase)
        return systems.andreaus(p, forcing), period, derived
    hydro = str(_get(row, "hydro", "barge"))
    order = _get(row, "ssm_order")
    cutoff = _get(row, "cutoff")
    db, fit = _radiation(
        hydro, None if order is None else int(order), None if cutoff is None else float(cutoff)
    )
    a_inf = float(_get(row, "added_mass_inf", fit.report.A_inf))
    k33 = float(_get(row, "k_hydrostatic", db.hydrostatic_stiffness))
    m_barge = float(_get(row, "m_barge", TABLE1["m_barge"]))
    m_deck = float(_get(row, "m_deck", TABLE1["m_deck"]))
    amplitude = _get(row, "force_amplitude")
    if amplitude is None:
        if db.excitation_force is None:
            raise ParameterError(f"{db.source} has no excitation_force; give force_amplitude")
        f_unit = np.interp(omega, db.omega, np.abs(db.excitation_force))
        amplitude = f_unit * float(_get(row, "wave_height", 0.0)) / 2.0
    forcing = systems.Forcing(float(amplitude), omega, phase)
    contact = systems.Contact(
        float(_get(row, "k_lmu", TABLE1["k_lmu"])),
        float(_get(row, "b_lmu", TABLE1["b_lmu"])),
        float(_get(row, "gap", TABLE1["gap"])),
    )
    derived.update(
        force_amplitude=float(amplitude),
        added_mass_inf=a_inf,
        k_hydrostatic=k33,
        ssm_order=fit.report.order,
        hydro=db.source,
    )
    if kind == "two_body":
        barge = systems.Floating(m_barge, a_inf, k33, fit.model)
        deck = systems.Deck(
            m_deck,
            float(_get(row, "k_dsu", TABLE1["k_dsu"])),
            float(_get(row, "dsu_damping_ratio", TABLE1["dsu_damping_ratio"])),
        )
        derived["b_dsu"] = deck.b_dsu
        mooring = (float(_get(row, "k_mooring", 0.0)), float(_get(row, "c_mooring", 0.0)))
        return systems.two_body(barge, deck, contact, forcing, mooring=mooring), period, derived
    total = _get(row, "mass")  # a single body's mass (the hemisphere) instead of MB + MD
    body = systems.Floating(
        float(total) if total is not None else m_barge + m_deck, a_inf, k33, fit.model
    )
    if kind == "free_decay":
        return systems.free_body(body), period, derived
    if kind == "one_body":
        return systems.one_body(body, contact, forcing), period, derived
    raise ParameterError(f"system={kind!r} is not one of one_body, two_body, andreaus, free_decay")


def run_reference(row, *, steps_per_period: int = 64, max_step: float | None = None) -> Recording:
    """Simulate one scenario with the exact monolithic solver.

    The grid step is ``T / N`` with N a multiple of ``steps_per_period`` such that the
    step is at most ``max_step`` (default: 1/8 of the shortest natural period of the
    contact mode), so that sections at phase 0.25, 0.5, 0.75 of the period fall on the grid.
    ``n_periods`` periods are recorded after ``transient_periods``.
    """
    t_wall = time.perf_counter()
    system, period, derived = build_system(row)
    if max_step is None:
        lam = np.linalg.eigvals(system.generators[1][:-3, :-3])
        fastest = np.max(np.abs(lam.imag)) if np.any(lam.imag) else np.max(np.abs(lam))
        max_step = 2 * np.pi / fastest / 8 if fastest > 0 else period
    n = steps_per_period * max(1, int(np.ceil(period / steps_per_period / max_step)))
    h = period / n
    transient = int(_get(row, "transient_periods", 0))
    periods = int(_get(row, "n_periods", 50))
    x0 = np.zeros(system.n)
    x0[0] = float(_get(row, "z0", 0.0))
    x0[1] = float(_get(row, "v0", 0.0))
    traj = system.simulate(x0, (transient + periods) * period, h, record_from=transient * period)
    z_index = system.names.index("z_deck") if "z_deck" in system.names else 0
    data = {name: traj.x[:, i] for i, name in enumerate(system.names)}
    data["contact"] = traj.mode.astype(bool)
    series = pd.DataFrame(data, index=pd.Index(traj.t, name="t"))
    series["z_impact"] = traj.x[:, z_index]
    series["v_impact"] = traj.x[:, z_index + 1]
    series["lmu_force"], series["penetration"] = _lmu_force(row, series, traj.mode)
    if row["system"] == "two_body":
        k, c = float(_get(row, "k_dsu", TABLE1["k_dsu"])), derived["b_dsu"]
        series["dsu_force"] = -k * (series["z"] - series["z_deck"]) - c * (
            series["v"] - series["v_deck"]
        )
    events = pd.DataFrame(
        {
            "t": [e.t for e in traj.events],
            "kind": ["penetration" if e.direction > 0 else "separation" for e in traj.events],
            "z": [e.state[z_index] for e in traj.events],
            "v": [e.state[z_index + 1] for e in traj.events],
        }
    )
    events["peak_force"], events["peak_penetration"] = _contact_peaks(
        row, system, traj, z_index, float(series.index[-1])
    )
    meta = {
        "scenario": dict(row),
        **derived,
        "step": h,
        "wall_time_s": time.perf_counter() - t_wall,
    }
    return Recording(series=series, events=events, period=period, meta=meta)


def _contact_rows(row, n, z_index):
    """Rows of the mating force and of the penetration as linear functions of the state."""
    force, depth = np.zeros(n), np.zeros(n)
    if row["system"] == "andreaus":
        depth[z_index] = 1.0
        force[z_index] = -float(_get(row, "k2", 1e3))
        force[z_index + 1] = -float(_get(row, "b2", 6.2))
        offsets = (
            float(_get(row, "k2", 1e3)) * float(_get(row, "delta", 1.0)),
            -float(_get(row, "delta", 1.0)),
        )
    else:
        k, b = float(_get(row, "k_lmu", TABLE1["k_lmu"])), float(_get(row, "b_lmu", 0.0))
        gap = float(_get(row, "gap", 0.0))
        depth[z_index] = -1.0
        force[z_index], force[z_index + 1] = -k, -b
        offsets = (-k * gap, -gap)
    return force, depth, offsets


def _contact_peaks(row, system, traj, z_index, t_end):
    """Exact peak mating force [N] and penetration [m] of each contact, on its penetration
    row (NaN on separations): the maxima of linear functions of the state over the contact,
    from the contact mode's exact solution (not the recording grid)."""
    force_row, depth_row, (f_off, d_off) = _contact_rows(row, system.n, z_index)
    peaks_f = np.full(len(traj.events), np.nan)
    peaks_d = np.full(len(traj.events), np.nan)
    for i, e in enumerate(traj.events):
        if e.direction < 0:
            continue
        t_out = traj.events[i + 1].t if i + 1 < len(traj.events) else t_end
        duration = t_out - e.t
        if duration <= 0:
            continue
        peaks_f[i] = system.maximum(e.state, e.t, duration, 1, force_row)[0] + f_off
        peaks_d[i] = system.maximum(e.state, e.t, duration, 1, depth_row)[0] + d_off
    return peaks_f, peaks_d


def _lmu_force(row, series, mode):
    """Eq. (11) (or eq. 9's contact part for Andreaus) [N] and the penetration [m], both
    zero out of contact."""
    z, v = series["z_impact"].to_numpy(), series["v_impact"].to_numpy()
    contact = mode.astype(bool)
    if row["system"] == "andreaus":
        k2, b2 = float(_get(row, "k2", 1e3)), float(_get(row, "b2", 6.2))
        depth = z - float(_get(row, "delta", 1.0))
        force = -k2 * depth - b2 * v
    else:
        k, b = float(_get(row, "k_lmu", TABLE1["k_lmu"])), float(_get(row, "b_lmu", 0.0))
        depth = -(z + float(_get(row, "gap", 0.0)))
        force = k * depth - b * v
    return np.where(contact, force, 0.0), np.where(contact, depth, 0.0)

"""The summary of one run, from its recording: motion label, impacts and peak forces."""

from __future__ import annotations

import numpy as np

from orchestrator.analysis import classify, poincare


def _impacts_one_cycle(events, period, m, t_end):
    """Penetration/separation pairs over the last motion period (m wave periods)."""
    start = t_end - m * period
    out = []
    ev = events[events["t"] >= start - 1e-9].reset_index(drop=True)
    for i, e in ev.iterrows():
        if e["kind"] != "penetration":
            continue
        after = ev[(ev.index > i) & (ev["kind"] == "separation")]
        v_out = float(after["v"].iloc[0]) if len(after) else None
        out.append(
            {
                "t": float(e["t"]),
                "phase": float(np.mod(e["t"], period) / period),
                "v_in": float(e["v"]),
                "v_out": v_out,
            }
        )
    return out


def _peak(series, events, column, event_column):
    """Largest magnitude of a recorded column, or of the exact per-contact peaks when the
    event table carries them (the monolithic solver does; a sampled recording may not)."""
    sampled = float(np.abs(series[column]).max())
    if event_column in events and events[event_column].notna().any():
        return max(sampled, float(np.abs(events[event_column]).max()))
    return sampled


def summarize(recording, scenario_id=None, *, lyapunov=None, phase=0.75) -> dict:
    """The keys of ``floatover simulate --json`` (see the README)."""
    series, events, period = recording.series, recording.events, recording.period
    motion = classify(series, events, period, lyapunov=lyapunov, phase=phase)
    m = motion.period_m or 1
    t_end = float(series.index[-1])
    out = {
        "scenario_id": scenario_id,
        "motion": motion.label,
        "period_m": motion.period_m,
        "impacts_n": motion.impacts_n,
        "poincare_mismatch": motion.mismatch,
        "lyapunov": None if lyapunov is None else float(lyapunov),
        "max_lmu_force": _peak(series, events, "lmu_force", "peak_force"),
        "max_dsu_force": (
            float(np.abs(series["dsu_force"]).max()) if "dsu_force" in series else None
        ),
        "max_penetration": _peak(series, events, "penetration", "peak_penetration"),
        "max_impact_velocity": (
            float(np.abs(events["v"][events["kind"] == "penetration"]).max())
            if len(events)
            else 0.0
        ),
        "impacts": _impacts_one_cycle(events, period, m, t_end) if len(events) else [],
        "poincare": poincare(series, period, phase).tolist(),
        "period": period,
        "wall_time_s": recording.meta.get("wall_time_s"),
    }
    return out

"""The summary of one run, from its recording: motion label, impacts and peak forces."""

from __future__ import annotations

import numpy as np

from orchestrator.scenario.motion import PERIOD_RTOL, classify, poincare


def label_margin(motion, rtol=PERIOD_RTOL):
    """How far a label is from the classifier's tolerance: ``rtol / mismatch``, where the
    mismatch is the Poincare points' largest relative difference at the motion period
    (above 1: periodic by that factor; below 1, for a non-periodic motion: the nearest
    period missed by that factor; round-off, 1e-19, bounds the mismatch from below). None
    without Poincare points."""
    if not np.isfinite(motion.mismatch):
        return None
    return float(rtol / max(motion.mismatch, 1e-19))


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


def refined_max(t, y):
    """Largest value of a sampled smooth signal: the parabola through the largest sample
    and its two neighbours, where that sample is interior (error ~ (w dt)^4 instead of
    the ~ (w dt)^2 of the bare sample)."""
    i = int(np.argmax(y))
    if 0 < i < len(y) - 1 and y[i - 1] > 0 and y[i + 1] > 0:
        # y = y1 + b s + a s^2 in the time from the middle sample, s = t - t1 (in the
        # absolute time the t^2 terms cancel: up to 1e-8 of a peak lost at t = 1,000 s)
        s0, s2 = float(t[i - 1] - t[i]), float(t[i + 1] - t[i])
        d0, d2 = float(y[i - 1] - y[i]), float(y[i + 1] - y[i])
        a = (d0 / s0 - d2 / s2) / (s0 - s2)
        b = d0 / s0 - a * s0
        if a < 0:
            sv = -b / (2 * a)
            if s0 <= sv <= s2:
                return float(y[i] - b * b / (4 * a))
    return float(y[i])


def _peak(series, events, column, event_column, extra=None):
    """Largest magnitude of a column: the per-contact peaks when the event table carries
    them (exact from the monolithic solver, from every accepted step in a co-simulation),
    or ``extra`` (a peak taken at every accepted step), else the sampled maximum refined
    by a parabola."""
    if event_column is not None and event_column in events and events[event_column].notna().any():
        return max(float(np.abs(series[column]).max()), float(np.abs(events[event_column]).max()))
    y = np.abs(series[column].to_numpy())
    sampled = refined_max(series.index.to_numpy(), y) if y.size else 0.0
    return sampled if extra is None else max(sampled, float(extra))


def marginal(margin) -> bool:
    """Whether a coupled run's label is within 10x of its coupling error either way (a
    label margin between 0.1 and 10): a periodic label whose Poincare points barely repeat,
    or a non-periodic one that barely misses a period."""
    return margin is not None and 0.1 < margin < 10


def summarize(recording, scenario_id=None, *, lyapunov=None, phase=0.75, warn_margin=True):
    """The keys of ``floatover simulate --json`` (see the README). A coupled run with a
    :func:`marginal` label warns, unless ``warn_margin`` is False."""
    series, events, period = recording.series, recording.events, recording.period
    scenario = recording.meta.get("scenario", {})
    if recording.meta.get("operation") == "mating":
        return _summarize_mating(recording, scenario_id)
    if (scenario.get("sea") or "regular") != "regular":
        return _summarize_irregular(recording, scenario_id, scenario)
    motion = classify(series, events, period, lyapunov=lyapunov, phase=phase)
    m = motion.period_m or 1
    margin = label_margin(motion)
    if warn_margin and recording.meta.get("mode") == "coupled" and marginal(margin):
        import warnings

        warnings.warn(
            f"{scenario_id or 'coupled run'}: the Poincare points repeat to "
            f"{motion.mismatch:.2g} of their range, {margin:.3g} times the classifier's "
            f"{PERIOD_RTOL:g}: the label {motion.label} is within 10x of the coupling error "
            "(a lower --tolerance confirms it)",
            stacklevel=2,
        )
    t_end = float(series.index[-1])
    out = {
        "scenario_id": scenario_id,
        "motion": motion.label,
        "period_m": motion.period_m,
        "impacts_n": motion.impacts_n,
        "poincare_mismatch": motion.mismatch,
        "max_period_tested": motion.max_tested,
        "label_margin": margin,
        "hint": motion.hint,
        "lyapunov": None if lyapunov is None else float(lyapunov),
        "max_lmu_force": _peak(series, events, "lmu_force", "peak_force"),
        "max_dsu_force": _max_dsu_force(recording),
        "max_penetration": _peak(series, events, "penetration", "peak_penetration"),
        "max_impact_velocity": _max_impact_velocity(events),
        "impacts": _impacts_one_cycle(events, period, m, t_end) if len(events) else [],
        "poincare": poincare(series, period, phase).tolist(),
        "period": period,
        "loads": LOADS["snapshot"],
        "wall_time_s": recording.meta.get("wall_time_s"),
    }
    out.update(realisation_statistics(recording))
    out.update(per_leg(recording) or lumped_elements(recording, out))
    return out


def lumped_elements(recording, summary) -> dict:
    """A heave run's elements (the paper's systems): its one lumped LMU, ``LMU`` at the
    reference point, and a two-body run's lumped DSU, ``DSU``, with the figures of
    :func:`per_leg`'s rows (and ``max_lmu_leg``, ``max_dsu_name`` naming them), so that
    every barge run has rows in ``elements.csv`` and a governing element. Empty for
    the Andreaus oscillator and a free decay."""
    sc = recording.meta.get("scenario", {})
    if sc.get("system") not in ("one_body", "two_body"):
        return {}
    if (sc.get("dofs") or "heave") != "heave" or sc.get("legs_file") or sc.get("dsu_file"):
        return {}  # a positioned run (its per-leg figures are per_leg's)
    out = {
        "lmu": [
            {
                "name": "LMU",
                "x": 0.0,
                "y": 0.0,
                "max_force": max(float(summary["max_lmu_force"] or 0.0), 0.0),
                "impact_count": int(summary["impact_count"]),
                "max_impact_velocity": float(summary["max_impact_velocity"]),
            }
        ]
    }
    out["max_lmu_leg"] = "LMU"
    if summary.get("max_dsu_force") is not None:
        out["dsu"] = [{"name": "DSU", "x": 0.0, "y": 0.0, "max_force": summary["max_dsu_force"]}]
        out["max_dsu_name"] = "DSU"
    return out


#: what a run's forces are: a snapshot's are the dynamic parts about the static loads, a
#: mating operation's the totals
LOADS = {"snapshot": "dynamic", "mating": "total"}


def per_leg(recording) -> dict:
    """A positioned run's (several LMUs and DSUs) figures per leg and per DSU: ``lmu`` and
    ``dsu`` lists of ``name, x, y`` with the leg's ``max_force`` [N] (the largest of the
    exact per-contact peaks of its impacts in the record), ``impact_count`` and ``max_impact_velocity`` [m/s], the DSU's largest dynamic
    |force| ``max_force`` [N] (about the static preload, as every force here); and the maxima over legs and DSUs with where
    they occur (``max_lmu_force``, ``max_lmu_leg``, ``max_dsu_force``, ``max_dsu_name``).
    Empty for a lumped run."""
    meta, series, events = recording.meta, recording.series, recording.events
    if "legs" not in meta:
        return {}
    t = series.index.to_numpy()
    legs = []
    for leg in meta["legs"]:
        name = leg["name"]
        mine = events[events["leg"] == name] if len(events) else events
        hits = mine[mine["kind"] == "penetration"] if len(mine) else mine
        force = series[f"lmu_force_{name}"].to_numpy()
        # the per-contact peaks of the impacts in the record, where the events carry them
        # (what impact_count counts: a closure that began in the transient is the
        # transient's; and a parabola through samples overshoots where another leg's
        # closing puts a kink in this leg's force)
        if len(hits) and hits["peak_force"].notna().any():
            peak = float(hits["peak_force"].max())
        else:
            peak = refined_max(t, force) if force.size else 0.0
        legs.append(
            {
                "name": name,
                "x": leg["x"],
                "y": leg["y"],
                "max_force": max(float(peak), 0.0),
                "impact_count": int(len(hits)),
                "max_impact_velocity": float(np.abs(hits["v"]).max()) if len(hits) else 0.0,
            }
        )
        for axis in "xy" if f"lmu_force_x_{name}" in series else ():
            legs[-1][f"max_force_{axis}"] = _horizontal_peak(recording, name, axis)
    out = {"lmu": legs}
    if "max_force_x" in legs[0]:
        top = max(legs, key=lambda r: max(r["max_force_x"], r["max_force_y"]))
        out["max_lmu_horizontal_force"] = max(top["max_force_x"], top["max_force_y"])
        out["max_lmu_horizontal_leg"] = top["name"]
    if meta.get("fenders"):
        out["fender"] = [_fender(recording, f) for f in meta["fenders"]]
        top = max(out["fender"], key=lambda r: r["max_force"])
        out["max_fender_force"] = top["max_force"]
        out["max_fender_name"] = top["name"] if top["max_force"] > 0 else None  # none touched
    top = max(legs, key=lambda r: r["max_force"])
    out["max_lmu_force"], out["max_lmu_leg"] = top["max_force"], top["name"]
    out["max_impact_velocity"] = max(r["max_impact_velocity"] for r in legs)
    if meta.get("dsus") and f"dsu_force_{meta['dsus'][0]['name']}" in series:
        dsus = []
        for s in meta["dsus"]:
            f = series[f"dsu_force_{s['name']}"].to_numpy()
            # a co-simulation's peak over its accepted steps, when it has one
            at_steps = meta.get("peaks", {}).get(f"dsu_force_{s['name']}", 0.0)
            dsus.append(
                {
                    "name": s["name"],
                    "x": s["x"],
                    "y": s["y"],
                    "max_force": max(refined_max(t, np.abs(f)), float(at_steps)),
                }
            )
        out["dsu"] = dsus
        top = max(dsus, key=lambda r: r["max_force"])
        out["max_dsu_force"], out["max_dsu_name"] = top["max_force"], top["name"]
    return out


def _horizontal_peak(recording, leg, axis) -> float:
    """A leg's largest horizontal LMU force along ``axis`` [N]: ``meta["peaks"]``, or the
    record's largest sample where that is larger (a closure open since before the record).
    A monolithic run's peaks are the exact maxima of its cone sides' closures (those of a
    sleeve that engages as its leg closes, with no event of its own, included); a
    co-simulation's the largest at its accepted steps. A recording without them (written
    before they were kept): the peaks of its cone sides' closures where the events carry
    them, and the record's refined maximum."""
    series, events = recording.series, recording.events
    t = series.index.to_numpy()
    f = np.abs(series[f"lmu_force_{axis}_{leg}"].to_numpy())
    exact = recording.meta.get("peaks", {}).get(f"lmu_force_{axis}_{leg}")
    if exact is not None:
        return max(float(exact), float(f.max()) if f.size else 0.0)
    peak = refined_max(t, f) if f.size else 0.0
    if len(events):
        mine = events[
            (events["kind"] == "cone_contact") & events["leg"].str.startswith(f"{leg}.{axis}")
        ]
        if len(mine) and mine["peak_force"].notna().any():
            peak = max(peak, float(mine["peak_force"].max()))
    return max(float(peak), 0.0)


def _fender(recording, fender) -> dict:
    """A fender's ``name, x, y``, its largest force [N] (the exact peaks of its closures
    in the record), ``impact_count`` and ``max_impact_velocity`` [m/s] (towards the leg)."""
    events = recording.events
    hits = events[(events["kind"] == "fender_contact") & (events["leg"] == fender["name"])]
    peak = (
        float(hits["peak_force"].max()) if len(hits) and hits["peak_force"].notna().any() else 0.0
    )
    if not len(hits):
        force = recording.series[f"fender_force_{fender['name']}"].to_numpy()
        peak = refined_max(recording.series.index.to_numpy(), force) if force.size else 0.0
    return {
        "name": fender["name"],
        "x": fender["x"],
        "y": fender["y"],
        "max_force": max(peak, 0.0),
        "impact_count": int(len(hits)),
        "max_impact_velocity": float(np.abs(hits["v"]).max()) if len(hits) else 0.0,
    }


def _max_dsu_force(recording):
    """The largest |DSU force| [N] (None without a deck): the co-simulation's peak over
    its accepted steps when it has one, else the record's, refined by a parabola."""
    series = recording.series
    if "dsu_force" not in series:
        return None
    extra = recording.meta.get("peaks", {}).get("dsu_force")
    return _peak(series, recording.events, "dsu_force", None, extra)


def _max_impact_velocity(events) -> float:
    """The largest |v| at a penetration [m/s] (0 without contact)."""
    hits = events["v"][events["kind"] == "penetration"] if len(events) else []
    return float(np.abs(hits).max()) if len(hits) else 0.0


def realisation_statistics(recording) -> dict:
    """Per-realisation figures of a record: impact count and rate, and the standard
    deviations of heave and heave velocity (the barge's, and the deck's when there is one)."""
    series, events = recording.series, recording.events
    t = series.index.to_numpy()
    duration = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    count = int((events["kind"] == "penetration").sum()) if len(events) else 0
    out = {
        "impact_count": count,
        "impacts_per_hour": count / duration * 3600.0 if duration > 0 else None,
        "heave_std": float(series["z"].std(ddof=0)) if "z" in series else None,
        "heave_velocity_std": float(series["v"].std(ddof=0)) if "v" in series else None,
        "deck_heave_std": None,
        "deck_heave_velocity_std": None,
        "lost_energy_fraction": recording.meta.get("lost_energy_fraction"),
    }
    if "z_deck" in series:
        out["deck_heave_std"] = float(series["z_deck"].std(ddof=0))
        out["deck_heave_velocity_std"] = float(series["v_deck"].std(ddof=0))
    return out


def _summarize_mating(recording, scenario_id) -> dict:
    """A mating operation's summary: its key figures
    (:func:`floatover_fmu.models.mating.key_figures`), every force a total."""
    out = {"scenario_id": scenario_id, "motion": "mating", "period_m": None, "impacts_n": None}
    out["loads"] = LOADS["mating"]
    out.update(recording.meta["mating"])
    series = recording.series
    out["max_penetration"] = max(
        [0.0] + [float((-series[c]).max()) for c in series.columns if c.startswith("lmu_gap_")]
    )
    out["max_impact_velocity"] = max(
        (
            abs(float(v))
            for v in recording.events.loc[recording.events["kind"] == "penetration", "gap_rate"]
        ),
        default=0.0,
    )
    out["impact_count"] = int((recording.events["kind"] == "penetration").sum())
    out["wall_time_s"] = recording.meta.get("wall_time_s")
    out["mode"] = recording.meta.get("mode", "monolithic")
    return out


def _summarize_irregular(recording, scenario_id, scenario) -> dict:
    """An irregular sea's summary: no motion period, the extremes and the statistics of
    the realisation."""
    series, events = recording.series, recording.events
    t = series.index.to_numpy()
    out = {
        "scenario_id": scenario_id,
        "motion": "irregular",
        "period_m": None,
        "impacts_n": None,
        "sea": scenario.get("sea"),
        "hs": recording.meta.get("hs", scenario.get("hs")),
        "tp": scenario.get("tp"),
        "seed": scenario.get("seed", 0),
        "duration": float(t[-1] - t[0]) if len(t) > 1 else 0.0,
        "max_lmu_force": _peak(series, events, "lmu_force", "peak_force"),
        "max_dsu_force": _max_dsu_force(recording),
        "max_penetration": _peak(series, events, "penetration", "peak_penetration"),
        "max_impact_velocity": _max_impact_velocity(events),
        "loads": LOADS["snapshot"],
        "wall_time_s": recording.meta.get("wall_time_s"),
    }
    out.update(realisation_statistics(recording))
    out.update(per_leg(recording) or lumped_elements(recording, out))
    return out

"""Figures from recorded runs: the Fig. 11 panels and Fig. 10/12/13 bifurcation diagrams."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from floatover_fmu.files import save_figure
from orchestrator.scenario.motion import impact_map, poincare


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_PANELS = {}


def _panel_axes():
    """This process's one panels figure, its axes labelled once: a batch draws many, and
    making the figure and its axes is a good part of the cost of each."""
    plt = _plt()
    if "fig" not in _PANELS:
        fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
        # a fixed layout: constrained layout costs half of the drawing time of these panels
        fig.subplots_adjust(left=0.085, right=0.985, bottom=0.07, top=0.91, wspace=0.24, hspace=0.3)
        ax[0, 0].set(xlabel="t [s]", ylabel="heave [m]", title="time history")
        ax[0, 1].set(xlabel="t_I mod T [s]", ylabel="velocity at impact [m/s]", title="impact map")
        ax[1, 0].set(xlabel="heave [m]", ylabel="velocity [m/s]", title="Poincare map")
        ax[1, 1].set(xlabel="t [s]", ylabel="force [MN]", title="mating force")
        _PANELS.update(fig=fig, ax=ax)
    fig, ax = _PANELS["fig"], _PANELS["ax"]
    for a in ax.flat:
        for artist in [*a.lines, *a.collections, *a.texts]:
            artist.remove()
        if a.get_legend() is not None:
            a.get_legend().remove()
        a.set_prop_cycle(None)
        a.set_autoscale_on(True)
    return fig, ax


def run_title(recording, summary: dict, what: str = "") -> str:
    """A figure's title: the run, its label, the system, the sea (H and T, or Hs and Tp),
    the heading of a positioned run, and whether it was co-simulated."""
    sc = recording.meta.get("scenario", {})
    parts = [str(sc.get("system", "")).replace("_", " ")]
    if sc.get("hs") is not None:
        parts.append(f"Hs = {sc['hs']:g} m, Tp = {sc['tp']:g} s")
    elif sc.get("wave_height") is not None:
        parts.append(f"H = {sc['wave_height']:g} m, T = {recording.period:.4g} s")
    elif recording.period:
        parts.append(f"T = {recording.period:.4g} s")
    dofs = recording.meta.get("dofs") or ["Heave"]
    if list(dofs) != ["Heave"] or "legs" in recording.meta:
        parts.append(f"heading {float(sc.get('wave_heading', 180.0)):g} deg")
        parts.append(", ".join(dofs).lower())
    if recording.meta.get("mode") == "coupled":
        parts.append("co-simulated")
    head = f"{summary.get('scenario_id') or sc.get('scenario_id', '')}: {summary['motion']}"
    return f"{head}{what} ({'; '.join(p for p in parts if p)})"


def plot_decay(recording, summary: dict, out_dir) -> Path:
    """A free decay (Fig. 6): heave and heave velocity over the whole record, from the
    initial displacement or velocity to rest."""
    plt = _plt()
    s = recording.series
    sc = recording.meta.get("scenario", {})
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 6), sharex=True, constrained_layout=True)
    a.plot(s.index, s["z"], lw=1)
    a.axhline(0.0, color="gray", lw=0.5)
    a.set(ylabel="heave [m]", title="heave")
    b.plot(s.index, s["v"], lw=1, color="C1")
    b.axhline(0.0, color="gray", lw=0.5)
    b.set(xlabel="t [s]", ylabel="heave velocity [m/s]", title="heave velocity")
    start = f"z0 = {float(sc.get('z0') or 0.0):g} m, v0 = {float(sc.get('v0') or 0.0):g} m/s"
    fig.suptitle(
        f"{summary['scenario_id']}: free decay of {Path(str(sc.get('hydro', 'the body'))).stem} "
        f"from {start}"
    )
    path = save_figure(fig, Path(out_dir) / f"{summary['scenario_id']}.png", dpi=110)
    plt.close(fig)
    return path


def exact_peaks(recording, t0=-np.inf, t1=np.inf):
    """``(t, force)`` of each LMU contact's exact peak force that starts in [t0, t1]: the
    solver's per-contact peak, placed at the largest recorded sample of that contact (a
    record's samples fall between the exact peaks)."""
    events, s = recording.events, recording.series
    if not len(events) or "peak_force" not in events:
        return np.array([]), np.array([])
    times, forces = [], []
    order = events.sort_values("t")
    starts = order[(order["kind"] == "penetration") & order["peak_force"].notna()]
    ends = order[order["kind"] == "separation"]["t"].to_numpy()
    force = s["lmu_force"]
    for t, peak in zip(starts["t"], starts["peak_force"], strict=True):
        if not t0 <= t <= t1:
            continue
        later = ends[ends > t]
        window = force[(force.index >= t) & (force.index <= (later[0] if later.size else t1))]
        if len(window):
            times.append(float(window.idxmax()))
            forces.append(float(peak))
    return np.array(times), np.array(forces)


def plot_run(recording, summary: dict, out_dir, *, periods_shown: int = 3) -> Path:
    """Time history, impact map, Poincare map and mating force (the rows of Fig. 11); for
    an irregular sea, :func:`plot_irregular`."""
    if summary.get("motion") == "mating":
        return plot_mating(recording, summary, out_dir)
    if recording.meta.get("scenario", {}).get("system") == "free_decay":
        return plot_decay(recording, summary, out_dir)
    if "legs" in recording.meta:  # positioned: a figure of each leg (a lumped run has one)
        plot_legs(recording, summary, out_dir)
    if summary.get("motion") == "irregular":
        return plot_irregular(recording, summary, out_dir)
    s, period = recording.series, recording.period
    shown = s[s.index >= s.index[-1] - periods_shown * period * (summary["period_m"] or 1)]
    fig, ax = _panel_axes()
    fig.suptitle(run_title(recording, summary))
    a = ax[0, 0]
    a.plot(shown.index, shown["z_impact"], label="impacting body")
    if "z_deck" in s:
        a.plot(shown.index, shown["z"], "--", label="barge")
    a.axhline(0.0, color="gray", lw=0.5)
    imap = impact_map(recording.events, period)
    a = ax[0, 1]
    legs = "legs" in recording.meta and "leg" in imap and imap["leg"].nunique() > 1
    for kind, marker in (("penetration", "o"), ("separation", "x")):
        sel = imap[imap["kind"] == kind]
        if legs:  # each leg's impacts in its own colour
            for i, (leg, mine) in enumerate(sel.groupby("leg", sort=True)):
                a.plot(
                    mine["phase"] * period,
                    mine["v"],
                    marker,
                    ms=4,
                    color=f"C{i % 10}",
                    label=f"{kind} {leg}",
                    clip_on=False,
                )
        else:
            a.plot(sel["phase"] * period, sel["v"], marker, ms=4, label=kind, clip_on=False)
    a = ax[1, 0]
    a.plot(s["z_impact"], s["v_impact"], lw=0.4, color="0.6", label="phase trajectory")
    pts = np.asarray(summary["poincare"])
    a.plot(pts[:, 0], pts[:, 1], "o", color="C3", ms=5, label="Poincare (phi = 0.75 T)")
    a = ax[1, 1]
    total = "legs" in recording.meta
    a.plot(
        shown.index,
        shown["lmu_force"] / 1e6,
        label="LMU force, all legs" if total else "LMU mating force",
    )
    if "dsu_force" in s:
        a.plot(
            shown.index,
            shown["dsu_force"] / 1e6,
            label="DSU force, all DSUs" if total else "DSU force",
        )
    if not total:  # the exact per-contact peaks (a positioned run's are per leg: its legs figure)
        tp, fp = exact_peaks(recording, shown.index[0], shown.index[-1])
        if tp.size:
            a.plot(
                tp,
                fp / 1e6,
                "v",
                color="C3",
                ms=5,
                label=f"exact peaks (largest {fp.max() / 1e6:.4g} MN)",
            )
    for a in ax.flat:
        a.relim()
        a.autoscale_view()
        lo, hi = a.get_ylim()
        rows = -(-len(a.get_legend_handles_labels()[1]) // 2)  # two entries a row
        a.set_ylim(lo, hi + 0.11 * (rows + 1) * (hi - lo))  # room for the legend above the data
        a.legend(fontsize=8, loc="upper right", ncols=2)
    ax[0, 1].set_xlim(-0.02 * period, 1.02 * period)  # a marker at 0 or T drawn whole
    return save_figure(fig, Path(out_dir) / f"{summary['scenario_id']}.png", dpi=110)


def plot_mating(recording, summary: dict, out_dir) -> Path:
    """``<id>.png``: a mating operation in time. The jack stroke or the water on board and
    the barge's draft change; each LMU's and each DSU's total force; the LMUs' and DSUs'
    gaps (negative: closed). Shaded: the hold, the load transfer (10 % to 90 % of the deck's
    weight on the LMUs); marked: the first contact and the separation."""
    plt = _plt()
    s = recording.series
    t = s.index.to_numpy()
    fig, ax = plt.subplots(3, 1, figsize=(11, 9), sharex=True, constrained_layout=True)
    sc = recording.meta.get("scenario", {})
    fig.suptitle(
        f"{summary['scenario_id']}: mating by {summary['lowering']}"
        + (
            f", H = {sc['wave_height']:g} m, T = {sc['wave_period']:g} s"
            if sc.get("wave_height")
            else ""
        )
        + (f", Hs = {sc['hs']:g} m, Tp = {sc['tp']:g} s" if sc.get("hs") else "")
        + f" ({', '.join(recording.meta.get('dofs', ['Heave'])).lower()}"
        + ("; co-simulated)" if recording.meta.get("mode") == "coupled" else ")")
    )
    a = ax[0]
    if "stroke" in s:
        a.plot(t, s["stroke"], color="C0", label="jack stroke lowered [m]")
    else:
        a.plot(t, s["ballast_mass"] / 1e6, color="C0", label="water on board [1000 t]")
    a.plot(t, s["draft_change"], color="C1", label="barge draft change at the origin [m]")
    a.set_ylabel("stroke [m], draft change [m]" if "stroke" in s else "water [1000 t], draft [m]")
    legs = [c[len("lmu_force_") :] for c in s.columns if c.startswith("lmu_force_")]
    dsus = [c[len("dsu_force_") :] for c in s.columns if c.startswith("dsu_force_")]
    a = ax[1]
    # the LMUs in C0.., the DSUs after them, dashed; with several, their sums in black
    colour = {name: f"C{i % 10}" for i, name in enumerate([*legs, *dsus])}

    def named(kind, name):  # the lumped system's one LMU and one DSU are named so already
        return name if name == kind else f"{kind} {name}"

    for name in legs:
        a.plot(
            t, s[f"lmu_force_{name}"] / 1e6, color=colour[name], lw=0.8, label=named("LMU", name)
        )
    for name in dsus:
        a.plot(
            t,
            s[f"dsu_force_{name}"] / 1e6,
            color=colour[name],
            lw=0.8,
            ls="--",
            label=f"DSU {name}",
        )
    if len(legs) > 1 or len(dsus) > 1:
        a.plot(t, s["lmu_force"] / 1e6, color="k", lw=1.2, label="all LMUs")
        a.plot(t, s["dsu_force"] / 1e6, color="k", lw=1.2, ls="--", label="all DSUs")
    weight = float(s["lmu_force"].iloc[0] + s["dsu_force"].iloc[0])
    a.axhline(weight / 1e6, color="0.5", lw=0.6, ls=":", label="deck weight")
    a.set_ylabel("total force [MN]")
    a = ax[2]
    for name in legs:
        a.plot(
            t, s[f"lmu_gap_{name}"], color=colour[name], lw=0.8, label=f"{named('LMU', name)} gap"
        )
    for name in dsus:
        a.plot(
            t, s[f"dsu_gap_{name}"], color=colour[name], lw=0.8, ls="--", label=f"DSU {name} gap"
        )
    a.axhline(0.0, color="0.3", lw=0.6)
    a.set_ylabel("gap [m] (< 0: closed)")
    a.set_xlabel("t [s]")
    t0, t10, t90 = (
        summary.get("t_start"),
        summary.get("t_transfer_10"),
        summary.get("t_transfer_90"),
    )
    for a in ax:
        if t0:
            a.axvspan(t[0], t0, color="0.85", lw=0, label="hold" if a is ax[0] else None)
        if t10 is not None and t90 is not None:
            a.axvspan(
                t10,
                t90,
                color="C2",
                alpha=0.12,
                lw=0,
                label="transfer 10-90 %" if a is ax[0] else None,
            )
        for when, what, style in (
            (summary.get("t_first_contact"), "first contact", "-."),
            (summary.get("t_separation"), "separation", ":"),
        ):
            if when is not None:
                a.axvline(when, color="k", lw=0.8, ls=style, label=what if a is ax[0] else None)
        a.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
        a.grid(lw=0.3)
    return save_figure(fig, Path(out_dir) / f"{summary['scenario_id']}.png", dpi=110)


def plot_legs(recording, summary: dict, out_dir, *, periods_shown: int = 3) -> Path:
    """``<id>_legs.png``: each LMU's force over the last periods (or 300 s of an irregular
    sea) and a plan view of the deck with each leg's peak load and each DSU's."""
    plt = _plt()
    s, period = recording.series, recording.period
    span = (
        300.0
        if summary.get("motion") == "irregular"
        else periods_shown * period * (summary.get("period_m") or 1)
    )
    shown = s[s.index >= s.index[-1] - span]
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 5.2), gridspec_kw={"width_ratios": [1.5, 1]})
    for leg in summary["lmu"]:
        a.plot(shown.index, shown[f"lmu_force_{leg['name']}"] / 1e6, lw=1, label=leg["name"])
    a.set(xlabel="t [s]", ylabel="LMU force [MN]", title="force on each LMU")
    a.legend(fontsize=8, loc="upper right", ncols=min(4, len(summary["lmu"])))
    sc = recording.meta.get("scenario", {})
    length, width = sc.get("deck_length", 80.0), sc.get("deck_width", 70.0)
    b.add_patch(
        plt.Rectangle((-length / 2, -width / 2), length, width, fill=False, color="0.4", lw=1)
    )
    peak = max([leg["max_force"] for leg in summary["lmu"]] + [1.0])
    for leg in summary["lmu"]:
        size = 40 + 400 * leg["max_force"] / peak
        b.scatter(leg["x"], leg["y"], s=size, color="C3", alpha=0.7, zorder=3)
        b.annotate(
            f"{leg['name']}\n{leg['max_force'] / 1e6:.3g} MN",
            (leg["x"], leg["y"]),
            textcoords="offset points",
            xytext=(8, 8) if leg["y"] >= 0 else (8, -26),  # outboard
            fontsize=8,
        )
    for dsu in summary.get("dsu", []):
        b.scatter(dsu["x"], dsu["y"], marker="s", s=30, color="C0", zorder=3)
        b.annotate(
            f"{dsu['name']} {dsu['max_force'] / 1e6:.3g}",
            (dsu["x"], dsu["y"]),
            textcoords="offset points",
            xytext=(5, -11),
            fontsize=7,
            color="C0",
        )
    # the size key: a circle's area is the leg's share of the largest leg's peak
    for share in (0.25, 0.5, 1.0):
        b.scatter(
            [], [], s=40 + 400 * share, color="C3", alpha=0.7, label=f"{share * peak / 1e6:.3g} MN"
        )
    b.legend(
        title="LMU peak", fontsize=7, title_fontsize=7, loc="upper left", labelspacing=1.3,
        borderpad=0.9, framealpha=0.9, bbox_to_anchor=(1.02, 1.0),
    )  # fmt: skip
    outline = recording.meta.get("waterline")
    half_l, half_w = length / 2 + 15, width / 2 + 20
    if outline is not None:  # the hull at the waterline (and in six DOFs its fenders)
        hull = np.asarray(outline, float)
        b.add_patch(plt.Polygon(hull, closed=True, fill=False, color="0.2", lw=1.2, ls="--"))
        half_l = max(half_l, float(np.abs(hull[:, 0]).max()) + 8)
        half_w = max(half_w, float(np.abs(hull[:, 1]).max()) + 20)
    for fender in summary.get("fender", []):
        b.scatter(fender["x"], fender["y"], marker="^", s=45, color="C1", zorder=4)
        b.annotate(
            f"{fender['name']} {fender['max_force'] / 1e6:.3g}",
            (fender["x"], fender["y"]),
            textcoords="offset points",
            xytext=(6, -12 if fender["y"] > 0 else 7),  # inboard of the leg
            fontsize=7,
            color="C1",
        )
    heading = float(sc.get("wave_heading", 180.0))
    ux, uy = np.cos(np.radians(heading)), np.sin(np.radians(heading))
    b.annotate(
        "",
        xy=(0.5 * length * ux * 0.35, 0.5 * length * uy * 0.35),
        xytext=(-0.5 * length * ux * 0.35, -0.5 * length * uy * 0.35),
        arrowprops={"arrowstyle": "->", "color": "C2", "lw": 2},
    )
    title = "peak LMU load (red), peak DSU force [MN] (blue)"
    if summary.get("fender"):
        title = "peak LMU (red), DSU (blue), fender (orange) force [MN]"
    if outline is not None:
        title += ";\nhull at the waterline dashed, deck solid"
    title += f";\nwaves travel at {heading:g} deg (green arrow)"
    b.set(xlabel="x [m] (to the bow)", ylabel="y [m] (to port)", title=title, aspect="equal")
    b.set_xlim(-half_l, half_l)
    b.set_ylim(-half_w, half_w)
    fig.suptitle(run_title(recording, summary, ", legs and DSUs"))
    fig.tight_layout()
    path = save_figure(fig, Path(out_dir) / f"{summary['scenario_id']}_legs.png", dpi=110)
    plt.close(fig)
    return path


def plot_leg_peaks(records, sweep: str, path) -> Path:
    """``leg_peaks_<sweep>.png``: each LMU's (and DSU's) peak force over the swept column,
    one panel per system, from a batch's run records (positioned runs)."""
    plt = _plt()
    systems = sorted({r["system"] for r in records})
    fig, axes = plt.subplots(1, len(systems), figsize=(6.5 * len(systems), 4.6), squeeze=False)
    for ax, system in zip(axes[0], systems, strict=True):
        mine = sorted((r for r in records if r["system"] == system), key=lambda r: float(r[sweep]))
        x = [float(r[sweep]) for r in mine]
        for leg in [item["name"] for item in mine[0]["lmu"]]:
            y = [next(i["max_force"] for i in r["lmu"] if i["name"] == leg) / 1e6 for r in mine]
            ax.plot(x, y, "o-", label=f"LMU {leg}")
        if mine[0].get("dsu"):
            y = [max(i["max_force"] for i in r["dsu"]) / 1e6 for r in mine]
            ax.plot(x, y, "s--", color="0.4", label="largest DSU")
        ax.set(xlabel=axis_label(sweep), ylabel="peak force [MN]", title=system.replace("_", " "))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("peak force of each LMU")
    fig.tight_layout()
    path = save_figure(fig, Path(path), dpi=110)
    plt.close(fig)
    return path


def _welch(series, column, record_step):
    """One-sided spectral density [unit^2 s/rad] over omega [rad/s] (Welch, 8 segments)."""
    from scipy.signal import welch

    y = series[column].to_numpy(float)
    f, p = welch(y, fs=1.0 / record_step, nperseg=max(64, len(y) // 8))
    return 2 * np.pi * f, p / (2 * np.pi)


def plot_irregular(recording, summary: dict, out_dir, *, window: float = 120.0) -> Path:
    """An irregular-sea run: the target spectrum against the realised one (Welch of eta),
    the heave response spectrum against |RAO|^2 S, a time history around the largest
    impact with the impacts marked, and the exceedance probability of the contact peaks
    with their Weibull tail fit."""
    from orchestrator.study.extremes import fit_weibull_tail

    plt = _plt()
    s, events = recording.series, recording.events
    step = float(np.median(np.diff(s.index.to_numpy())))
    sc = recording.meta["scenario"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
    fig.subplots_adjust(left=0.085, right=0.985, bottom=0.07, top=0.91, wspace=0.24, hspace=0.3)
    tp = sc.get("tp")
    fig.suptitle(
        f"{summary['scenario_id']}: {str(sc.get('system', '')).replace('_', ' ')}, "
        f"{sc.get('sea')}, Hs = {summary['hs']:.3g} m"
        + (f", Tp = {tp:g} s" if tp else "")
        + (
            f", heading {float(sc['wave_heading']):g} deg"
            if sc.get("wave_heading") is not None
            else ""
        )
        + f", seed {sc.get('seed', 0)}, {summary['duration']:.0f} s"
        + ("; co-simulated" if recording.meta.get("mode") == "coupled" else "")
    )
    # the run's components with the target spectrum and the free mode's heave RAO at each
    # (floatover_fmu.models.reference.components_table): nothing is rebuilt here
    waves = recording.waves.sort_values("omega")
    omega = waves["omega"].to_numpy()
    target = waves["target_spectrum"].to_numpy() if "target_spectrum" in waves else None
    if target is not None and not np.isfinite(target).any():
        target = None
    w_eta, p_eta = _welch(s, "eta", step)
    band = (w_eta >= 0.5 * omega.min()) & (w_eta <= 1.2 * omega.max())
    a = ax[0, 0]
    a.plot(w_eta[band], p_eta[band], lw=1, label="realised (Welch of eta)")
    if target is not None:
        a.plot(omega, target, "k--", lw=1, label="target S(omega)")
    a.set(xlabel="omega [rad/s]", ylabel="S [m^2 s/rad]", title="wave spectrum")
    # the heave response: Welch of z against the linear |RAO|^2 S of the free mode
    a = ax[0, 1]
    w_z, p_z = _welch(s, "z", step)
    a.plot(w_z[band], p_z[band], lw=1, label="heave response (Welch)")
    if target is not None and "heave_rao" in waves:
        rao = waves["heave_rao"].to_numpy()
        a.plot(omega, rao**2 * target, "k--", lw=1, label="|RAO|^2 S, no contact")
    a.set(xlabel="omega [rad/s]", ylabel="S_z [m^2 s/rad]", title="barge heave spectrum")
    # a time history around the largest impact
    hits = events[events["kind"] == "penetration"] if len(events) else events
    centre = (
        float(hits.loc[hits["peak_force"].idxmax(), "t"])
        if len(hits)
        else float(s.index[len(s) // 2])
    )
    shown = s[(s.index >= centre - window / 2) & (s.index <= centre + window / 2)]
    a = ax[1, 0]
    a.plot(shown.index, shown["eta"], lw=0.8, color="0.6", label="wave elevation eta")
    a.plot(shown.index, shown["z_impact"], lw=1, label="impacting body heave")
    near = (
        hits[(hits["t"] >= shown.index[0]) & (hits["t"] <= shown.index[-1])] if len(hits) else hits
    )
    if len(near):
        a.plot(near["t"], near["z"], "v", color="C3", ms=4, alpha=0.6, label="impact")
        top = hits.loc[hits["peak_force"].idxmax()]
        a.plot(
            [top["t"]],
            [top["z"]],
            "*",
            color="k",
            ms=12,
            label=f"largest impact, {abs(float(top['peak_force'])) / 1e6:.4g} MN",
        )
    a.set(
        xlabel="t [s]",
        ylabel="elevation, heave [m]",
        title="time history around the largest impact",
    )
    # exceedance of the contact peaks
    a = ax[1, 1]
    peaks = np.sort(np.abs(hits["peak_force"].to_numpy(float)))[::-1] if len(hits) else np.array([])
    if peaks.size:
        p = np.arange(1, peaks.size + 1) / (peaks.size + 1)
        a.semilogy(peaks / 1e6, p, ".", ms=3, label=f"{peaks.size} contact peaks")
        tail = fit_weibull_tail(peaks)
        if tail is not None:
            xs = np.linspace(tail.threshold, peaks.max() * 1.15, 100)
            a.semilogy(
                xs / 1e6,
                tail.exceedance(xs),
                "k--",
                lw=1,
                label=f"Weibull tail fit (shape {tail.shape:.2f})",
            )
    else:
        a.text(0.5, 0.5, "no contact", transform=a.transAxes, ha="center")
    a.set(
        xlabel="peak LMU force [MN]", ylabel="probability of exceedance [-]", title="contact peaks"
    )
    for a in ax.flat:
        if a.lines:
            a.legend(fontsize=8, loc="upper right")
    path = save_figure(fig, Path(out_dir) / f"{summary['scenario_id']}.png", dpi=110)
    plt.close(fig)
    return path


def plot_extremes(
    title,
    peaks,
    maxima,
    duration,
    exposure,
    path,
    *,
    quantity="LMU force",
    scale=1e-6,
    unit="MN",
    limit=None,
) -> Path:
    """The extremes of one sea state: the exceedance probability of every contact peak with
    its Weibull tail fit, and of the per-realisation maxima with their Gumbel fit, the MPM
    over the exposure marked (``orchestrator.study.extremes``)."""
    from scipy.stats import gumbel_r

    from orchestrator.study.extremes import fit_mixture, fit_weibull_tail

    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 5.5))
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.1, top=0.91)
    peaks = np.sort(np.asarray(peaks, float))[::-1]
    if peaks.size:
        p = np.arange(1, peaks.size + 1) / (peaks.size + 1)
        ax.semilogy(peaks * scale, p, ".", ms=2, color="C0", label=f"{peaks.size} contact peaks")
        tail = fit_weibull_tail(peaks)
        if tail is not None:
            xs = np.linspace(tail.threshold, peaks.max() * 1.2, 200)
            ax.semilogy(
                xs * scale,
                tail.exceedance(xs),
                "--",
                color="C0",
                label=f"Weibull tail fit, shape {tail.shape:.2f}",
            )
    maxima = np.sort(np.asarray(maxima, float))[::-1]
    k = exposure / duration
    if maxima.size > 1 and np.ptp(maxima) > 0:
        p = np.arange(1, maxima.size + 1) / (maxima.size + 1)
        ax.semilogy(
            maxima * scale,
            p,
            "o",
            ms=4,
            color="C1",
            label=f"maxima of {maxima.size} realisations of {duration:.0f} s",
        )
        fit = fit_mixture(maxima, k)
        contact = maxima[maxima > 0]
        xs = np.linspace(contact.min() * 0.9, maxima.max() * 1.2, 200)
        mixture = f", {100 * fit.p0:.0f} % without contact" if fit.p0 else ""
        ax.semilogy(
            xs * scale,
            (1.0 - fit.p0) * gumbel_r.sf(xs, fit.location, fit.scale),
            "-",
            color="C1",
            label=f"Gumbel fit (u {fit.location * scale:.3g}, b {fit.scale * scale:.3g} {unit}"
            f"{mixture})",
        )
        ax.axvline(
            fit.mpm * scale,
            color="C3",
            lw=1,
            label=f"MPM over {exposure:.0f} s: {fit.mpm * scale:.3g} {unit}",
        )
        ax.axvspan(
            fit.mpm_lo * scale,
            fit.mpm_hi * scale,
            color="C3",
            alpha=0.15,
            label="90 % bounds (bootstrap)",
        )
    if limit is not None:
        ax.axvline(
            limit * scale, color="k", ls="--", lw=1.2, label=f"limit {limit * scale:.3g} {unit}"
        )
    ax.set(xlabel=f"peak {quantity} [{unit}]", ylabel="probability of exceedance [-]", title=title)
    ax.legend(fontsize=8, loc="lower left")
    path = save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


#: how a swept scenario column reads on an axis (its unit is the column's)
NAMES = {
    "wave_period": "wave period T",
    "wave_height": "wave height H",
    "force_amplitude": "force amplitude f",
    "omega": "forcing frequency omega",
    "k_lmu": "LMU stiffness K_LMU",
    "k_dsu": "DSU stiffness K_DSU",
    "dsu_damping_ratio": "DSU damping ratio mu",
    "gap": "LMU gap g",
    "wave_phase": "wave phase theta",
    "m_deck": "deck mass M_D",
}


def axis_label(column: str) -> str:
    """``"wave period T [s]"`` for ``wave_period``: a name and the column's unit."""
    from orchestrator.scenario.schema import COLUMNS

    unit = COLUMNS[column].unit if column in COLUMNS else ""
    name = NAMES.get(column, column.replace("_", " "))
    return f"{name} [{unit}]" if unit else name


def plot_bifurcation(results, sweep: str, path, *, phase: float = 0.75) -> Path:
    """Impact velocities and Poincare displacements against a swept scenario column.

    ``results`` is a list of ``(row, recording, summary)``.
    """
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 8.6), sharex=True)
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.07, top=0.93, hspace=0.22)
    tops = []
    for row, rec, summ in results:
        x = float(row[sweep])
        pen = rec.events[rec.events["kind"] == "penetration"]
        a1.plot(np.full(len(pen), x), pen["v"], ".", color="C0", ms=3)
        pts = poincare(rec.series, rec.period, phase)
        a2.plot(np.full(len(pts), x), pts[:, 0], ".", color="C1", ms=3)
        tops.append((x, float(pts[:, 0].max()) if len(pts) else 0.0, summ["motion"]))
    # the labels in a band above the points, inside the frame
    lo, hi = a2.get_ylim()
    a2.set_ylim(lo, hi + 0.28 * (hi - lo))
    for x, y, text in tops:
        a2.annotate(
            text, (x, y), fontsize=7, rotation=90, textcoords="offset points", xytext=(0, 4),
            ha="center", va="bottom", annotation_clip=True,
        )  # fmt: skip
    label = axis_label(sweep)
    systems = sorted({str(r[0].get("system", "")).replace("_", " ") for r in results})
    what = ", ".join(s for s in systems if s)
    sea = {
        f"H = {float(r[0]['wave_height']):g} m"
        for r in results
        if r[0].get("wave_height") is not None and sweep != "wave_height"
    }
    fig.suptitle(
        f"bifurcation diagram over the {label}: {what}"
        + (f", {', '.join(sorted(sea))}" if sea else "")
    )
    a1.set(ylabel="impact velocity [m/s]", xlabel=label)
    a1.tick_params(labelbottom=True)
    a2.set(xlabel=label, ylabel=f"Poincare displacement at phi = {phase:g} T [m]")
    path = save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


_CRITERIA = {
    "lmu_force": ("LMU force", "o", "C0"),
    "dsu_force": ("DSU force", "s", "C1"),
    "impact_velocity": ("impact velocity", "D", "C2"),
    "penetration": ("penetration", "v", "C3"),
    "lmu_horizontal_force": ("horizontal LMU force", "^", "C4"),
    "fender_force": ("fender force", "P", "C5"),
}


def plot_operability(study, cells, table, path) -> Path:
    """The allowable Hs against Tp, with its bounds and the governing criterion marked, beside
    a heat map of the largest utilisation (MPM / limit) over the grid."""
    from orchestrator.study.extremes import parse_allowable

    plt = _plt()
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 6.2))
    fig.subplots_adjust(left=0.06, right=0.97, bottom=0.17, top=0.88, wspace=0.2)
    keys = [
        k
        for k in table.columns
        if k in ("gamma", "wave_heading", "hs_swell", "tp_swell", "gamma_swell")
    ]
    groups = table.groupby(keys, sort=True) if keys else [((), table)]
    shown = set()
    tops = []  # the axis fits every finite allowable Hs and its upper bound
    level = "MPM" if study.level is None else f"{100 * study.level:g} % non-exceedance level"

    def numbers(column):  # an unbounded answer ("inf") has no point on the axis
        return np.array([parse_allowable(v)[0] if v != "inf" else np.nan for v in column])

    for g, (key, rows) in enumerate(groups):
        rows = rows.sort_values("tp")
        tp = rows["tp"].to_numpy(float)
        parsed = [parse_allowable(v) if v != "inf" else (np.nan, ">") for v in rows["allowable_hs"]]
        value = np.array([v for v, _ in parsed])
        lo, hi = numbers(rows["allowable_hs_lo"]), numbers(rows["allowable_hs_hi"])
        suffix = (
            ""
            if not keys
            else " ("
            + ", ".join(f"{k} {v:g}" for k, v in zip(keys, np.atleast_1d(key), strict=True))
            + ")"
        )
        left.fill_between(
            tp,
            lo,
            hi,
            color=f"C{g}",
            alpha=0.15,
            lw=0,
            label=f"90 % bootstrap bounds of the fits to {study.seeds} seeds{suffix}"
            if g == 0 or keys
            else None,
        )
        for q in study.limits:  # each criterion alone; the envelope is their least
            column = f"allowable_hs_{q}"
            if column in rows and len(groups) == 1:
                name, _, color = _CRITERIA[q]
                left.plot(
                    tp, numbers(rows[column]), ":", color=color, lw=1.5, label=f"{name} alone"
                )
        left.plot(tp, value, "-", color="0.2", lw=2, label=f"allowable Hs: the envelope{suffix}")
        finite = np.concatenate([value, hi])
        finite = finite[np.isfinite(finite)]
        tops += [float(finite.max())] if finite.size else []
        for t, v, (_, bound), crit in zip(tp, value, parsed, rows["governing"], strict=True):
            name, marker, color = _CRITERIA[crit]
            label = f"governed by {name}" if crit not in shown else None
            shown.add(crit)
            left.plot(t, v, marker, color=color, ms=8, mec="k", label=label)
            if bound:
                left.annotate(
                    "",
                    (t, v + (0.15 if bound == ">" else -0.15)),
                    (t, v),
                    arrowprops={"arrowstyle": "->", "color": color},
                )
        if study.alpha is not None and "forecast_limit" in rows:
            fl = numbers(rows["forecast_limit"])
            left.plot(
                tp,
                fl,
                "--",
                color="0.5",
                lw=1,
                label=f"forecast limit ({study.alpha_text})",
            )
    left.set(
        xlabel="peak period Tp [s]",
        ylabel="allowable significant wave height Hs [m]",
        title=f"allowable Hs: {level} over TR = {study.reference_period / 3600:g} h within "
        "every limit",
    )
    left.set_ylim(0, (max(tops) if tops else max(study.grid["hs"])) * 1.3)
    left.legend(fontsize=8, loc="upper right")
    first = table.iloc[0]
    sel = np.ones(len(cells), bool)
    for k in keys:
        sel &= np.isclose(cells[k].to_numpy(float), first[k])
    # the grid's Hs (a search in Hs adds values per column, which a map cannot hold)
    sel &= np.isin(np.round(cells["hs"].to_numpy(float), 9), np.round(study.grid["hs"], 9))
    worst = cells[sel].groupby(["tp", "hs"])["utilisation"].max().unstack("hs")
    tps = worst.index.to_numpy(float)
    mesh = right.pcolormesh(
        _edges(tps),
        _edges(worst.columns.to_numpy(float)),
        worst.to_numpy().T,
        cmap="RdYlGn_r",
        vmin=0,
        vmax=2,
        shading="flat",
    )
    saturated = bool(np.nanmax(worst.to_numpy()) > 2) if worst.size else False
    if worst.shape[0] > 1 and worst.shape[1] > 1:  # a contour needs a 2 x 2 grid at least
        right.contour(
            tps, worst.columns.to_numpy(float), worst.to_numpy().T, levels=[1.0], colors="k"
        )
    fig.colorbar(
        mesh,
        ax=right,
        extend="max" if saturated else "neither",
        label=f"largest utilisation {level} / limit [-]"
        + (" (above 2 drawn as 2)" if saturated else ""),
    )
    right.set(
        xlabel="peak period Tp [s]",
        ylabel="significant wave height Hs [m]",
        title="utilisation over the grid (black: 1; dashed: the allowable Hs)",
    )
    envelope = table
    for k in keys:
        envelope = envelope[np.isclose(envelope[k].to_numpy(float), first[k])]
    envelope = envelope.sort_values("tp")
    right.plot(envelope["tp"], numbers(envelope["allowable_hs"]), "--", color="0.1", lw=1.2)
    right.set_ylim(*_edges(np.asarray(study.grid["hs"], float))[[0, -1]])
    fig.suptitle(f"operability: {study.seeds} seeds per cell, {study.method_text}")
    fig.text(0.06, 0.012, _basis(study, level), fontsize=7.5, family="monospace", va="bottom")
    path = save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def _basis(study, level) -> str:
    """The study's basis in two lines: what a reader of the chart needs to know."""
    b = study.base
    from orchestrator.study.extremes import PLOT_UNITS

    limits = ", ".join(
        f"{_CRITERIA[q][0]} {v * PLOT_UNITS[q][0]:g} {PLOT_UNITS[q][1]}"
        for q, v in study.limits.items()
    )
    example = " (EXAMPLE limits, not design values)" if study.embedded else ""
    gamma = study.grid.get("gamma", [b.get("gamma", 3.3)])
    heading = study.grid.get("wave_heading", [b.get("wave_heading", 180.0)])
    alpha = study.alpha_text
    if study.alpha is not None and study.embedded:
        alpha += " (EXAMPLE values)"
    length = (
        f"{study.duration:g} s at Tp = {study.stretched_band[2]:g} s, in proportion to Tp "
        "(the same sea stretched)"
        if study.stretched_band is not None
        else f"{study.duration:g} s"
    )
    return (
        f"basis: {b.get('system')} ({b.get('dofs') or 'heave'}), {b.get('sea') or 'jonswap'} "
        f"gamma {', '.join(str(g) for g in gamma)}, heading {', '.join(f'{h:g}' for h in heading)}"
        f" deg; limits {limits}{example}\n"
        f"checked: {level} over TR = {study.reference_period / 3600:g} h; {alpha}; "
        f"{study.seeds} seeds x {length} per cell"
    )


def _edges(centres):
    c = np.asarray(centres, float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.r_[c[0] - (mid[0] - c[0]), mid, c[-1] + (c[-1] - mid[-1])]

"""What every column of the project's result files means: its unit and description.

One definition serves ``DIR/columns.csv`` (written beside the CSV files of every batch,
statistics and operability folder), the report's table headers and the tests that check
that no column goes undescribed. A scenario's input columns come from the parameter table
(:data:`floatover_fmu.models.parameters.PARAMETERS`); the results from :data:`RESULTS`
and the patterns of :func:`describe` (the statistics' columns are named after their
quantity). A unit of ``-`` means text, a count or a ratio.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from floatover_fmu.files import atomic_write

#: result columns of summary.csv, elements.csv, stats.csv, cells.csv, operability.csv and
#: scatter_operability.csv: name -> (unit, description)
RESULTS: dict[str, tuple[str, str]] = {
    # summary.csv
    "status": ("-", "ok or failed"),
    "motion": (
        "-",
        "the motion's label: Pm-In (period m wave periods, n impacts a period), "
        "irregular, non-periodic, unsettled or mating",
    ),
    "period_m": ("-", "m of the label Pm-In: the motion's period in wave periods"),
    "impacts_n": ("-", "n of the label Pm-In: LMU impacts per motion period"),
    "max_lmu_force": ("N", "the largest LMU force of the run (of any leg)"),
    "max_lmu_leg": ("-", "the leg (LMU) where max_lmu_force occurs"),
    "max_dsu_force": ("N", "the largest |DSU force| of the run (of any DSU)"),
    "max_dsu_name": ("-", "the DSU where max_dsu_force occurs"),
    "max_lmu_horizontal_force": (
        "N",
        "six DOF: the largest horizontal LMU (cone) force along x or y, of any leg",
    ),
    "max_lmu_horizontal_leg": ("-", "six DOF: the leg where max_lmu_horizontal_force occurs"),
    "max_fender_force": ("N", "six DOF: the largest fender force, of any fender"),
    "max_fender_name": ("-", "six DOF: the fender where max_fender_force occurs"),
    "max_penetration": ("m", "the largest LMU penetration (compression) of the run"),
    "max_impact_velocity": ("m/s", "the largest closing velocity at an LMU impact"),
    "impact_count": ("-", "LMU impacts (closings) in the recorded time"),
    "impacts_per_hour": ("1/h", "impact_count per hour of recorded time"),
    "heave_std": ("m", "standard deviation of the barge's heave at the reference point"),
    "heave_velocity_std": ("m/s", "standard deviation of the barge's heave velocity"),
    "deck_heave_std": ("m", "two body: standard deviation of the deck's heave"),
    "deck_heave_velocity_std": ("m/s", "two body: standard deviation of the deck's heave velocity"),
    "lost_energy_fraction": (
        "-",
        "irregular sea: the share of the spectrum's energy outside the realised band",
    ),
    "t_start": ("s", "mating: the time the lowering starts"),
    "t_first_contact": ("s", "mating: the first LMU closing of the run, holding included"),
    "first_contact_leg": ("-", "mating: the leg of the first LMU closing"),
    "v_first_contact": ("m/s", "mating: the closing rate of the first contact (impact velocity)"),
    "n_recontacts": ("-", "mating: the LMUs' closings after each leg's first"),
    "hold_impacts": ("-", "mating: LMU closings before the lowering starts"),
    "t_transfer_10": ("s", "mating: the share of the deck's weight on the LMUs first at 10 %"),
    "t_transfer_90": ("s", "mating: the share of the deck's weight on the LMUs first at 90 %"),
    "transfer_duration": ("s", "mating: t_transfer_90 - t_transfer_10"),
    "t_separation": ("s", "mating: the last DSU lift-off before every DSU is open"),
    "separated": ("-", "mating: whether the end clearance was reached (empty: none asked)"),
    "min_hold_clearance": (
        "m",
        "mating: the least LMU gap before the start (negative: a leg struck while holding)",
    ),
    "max_draft_change": ("m", "mating: the largest change of the barge's draft"),
    "wall_time_s": ("s", "the run's wall-clock time"),
    "scenarios": ("-", "the scenarios a row of the report applies to"),
    "error": ("-", "why a run failed (empty when ok)"),
    # floatover waves --out: the realised components
    "omega": ("rad/s", "a wave component's angular frequency"),
    "amplitude": ("m", "a wave component's elevation amplitude"),
    "phase": (
        "rad",
        "a wave component's elevation phase: eta = sum amplitude cos(omega t + phase)",
    ),
    "force_amplitude_heave": ("N", "a component's heave force amplitude"),
    "force_phase_heave": ("rad", "a component's heave force phase: F = sum a cos(omega t + phase)"),
    "target_spectrum": ("m2 s/rad", "the target spectrum at the component's frequency"),
    "heave_rao": ("m/m", "the free (no-contact) mode's heave RAO at the component's frequency"),
    # floatover cosim --out: the events file (the series' columns are the units' variables)
    "t": ("s", "time"),
    "unit": ("-", "the co-simulation unit (SSP component) of an event"),
    "direction": ("-", "+1 an event indicator crossing into contact, -1 out of it"),
    "kind": ("-", "penetration (contact starts) or separation"),
    "v": ("m/s", "the event indicator's rate at the event (the impact velocity at a penetration)"),
    "indicator": ("-", "which of the unit's event indicators crossed"),
    # elements.csv
    "element": ("-", "the element's kind: lmu, dsu or fender"),
    "name": ("-", "the element's name (a leg, a DSU, a fender; LMU and DSU when lumped)"),
    "x": ("m", "the element's x position from the origin on the waterline"),
    "y": ("m", "the element's y position from the origin on the waterline"),
    "max_force": (
        "N",
        "the element's largest force: an LMU's or fender's compression, a DSU's |force|",
    ),
    "max_force_x": ("N", "six DOF: the leg's largest horizontal LMU force along x"),
    "max_force_y": ("N", "six DOF: the leg's largest horizontal LMU force along y"),
    # stats.csv and cells.csv
    "n_seeds": ("-", "realisations (seeds) in the group or cell"),
    "n_runs": ("-", "mating operations in the group"),
    "duration": ("s", "the mean recorded duration of a realisation"),
    "separated_fraction": ("-", "mating: the share of the group's operations that separated"),
    "criterion": (
        "-",
        "the limited quantity: lmu_force, dsu_force, impact_velocity, "
        "lmu_horizontal_force or fender_force",
    ),
    "n_with_contact": ("-", "realisations of the cell with at least one contact"),
    "mpm": ("criterion's", "the criterion's most probable maximum over the reference period"),
    "mpm_lo": ("criterion's", "lower confidence bound of mpm"),
    "mpm_hi": ("criterion's", "upper confidence bound of mpm"),
    "limit": ("criterion's", "the criterion's limit (N for forces, m/s for impact_velocity)"),
    "level": ("-", "the design value's definition: mpm, or the non-exceedance probability"),
    "value": ("criterion's", "the design value over the reference period (mpm or the level)"),
    "p_exceed": ("-", "the probability that the limit is exceeded in the reference period"),
    "utilisation": ("-", "value / limit"),
    "utilisation_lo": ("-", "lower confidence bound of utilisation"),
    "utilisation_hi": ("-", "upper confidence bound of utilisation"),
    "flag": ("-", "few_contacts: fewer than two distinct contact maxima, values empirical"),
    "method": ("-", "how the value was found (simulated, scaled, root-finding, ...)"),
    # operability.csv
    "allowable_hs": ("m", "the allowable significant wave height ('>' all within, '<' none)"),
    "allowable_hs_lo": ("m", "lower confidence bound of allowable_hs"),
    "allowable_hs_hi": ("m", "upper confidence bound of allowable_hs"),
    "governing": ("-", "the criterion that sets allowable_hs"),
    "governing_element": ("-", "the element (leg, DSU, fender) of the governing criterion"),
    "alpha": ("-", "the forecast factor alpha (DNV-ST-N001) at the operation's duration"),
    "forecast_limit": ("m", "alpha x allowable_hs: the forecast Hs limit"),
    # scatter_operability.csv
    "hs_upper": ("m", "the scatter bin's upper Hs"),
    "limit_hs": ("m", "the least Hs limit over the bin's Tp range (empty: outside the study)"),
    "limit_from": ("-", "the Hs limit used: allowable_hs, or forecast_limit with an alpha"),
    "operable": ("-", "whether the bin's upper Hs is within limit_hs"),
    "occurrence": ("-", "the bin's occurrence, as given in the scatter diagram"),
}

#: stats.csv: the suffixes of a quantity's columns (``lmu_force_mpm``): unit ("q" for the
#: quantity's) and description
_STATISTICS = {
    "mean_max": ("q", "mean of the realisations' maxima"),
    "std_max": ("q", "standard deviation of the realisations' maxima"),
    "mpm": ("q", "most probable maximum over the exposure (Gumbel mixture)"),
    "mpm_lo": ("q", "lower confidence bound of mpm"),
    "mpm_hi": ("q", "upper confidence bound of mpm"),
    "mpm_weibull": (
        "q",
        "most probable maximum over the exposure from a Weibull tail of the peaks",
    ),
    "level_value": ("q", "the value not exceeded with the level's probability over the exposure"),
    "level_lo": ("q", "lower confidence bound of level_value"),
    "level_hi": ("q", "upper confidence bound of level_value"),
    "p_exceed": ("-", "probability of exceeding the --limit over the exposure"),
    "p_no_contact": ("-", "the share of realisations with no contact"),
    "flag": ("-", "few_contacts: fewer than two distinct contact maxima, values empirical"),
    "element": ("-", "the element where the group's maxima occur most often"),
    # mating statistics: over the operations of a group
    "mean": ("q", "mean over the group's operations"),
    "std": ("q", "standard deviation over the group's operations"),
    "max": ("q", "largest over the group's operations"),
}

#: the order of a folder's files in its columns.csv
FILE_ORDER = (
    "summary.csv",
    "elements.csv",
    "stats.csv",
    "cells.csv",
    "operability.csv",
    "scatter_operability.csv",
    "scenarios.csv",
)


def _quantities() -> dict[str, str]:
    from orchestrator.study.extremes import MATING_QUANTITIES, QUANTITIES

    return {**QUANTITIES, **MATING_QUANTITIES}


def describe(name: str) -> tuple[str, str]:
    """``(unit, description)`` of a result file's column; KeyError for one that nothing
    describes (a test walks every file the project writes)."""
    from floatover_fmu.models.parameters import PARAMETERS

    if name in RESULTS:
        return RESULTS[name]
    inputs = {p.name: p for p in PARAMETERS}
    if name in inputs:
        return inputs[name].unit, inputs[name].description
    if name.startswith("allowable_hs_"):
        return "m", f"the allowable Hs of the criterion {name.removeprefix('allowable_hs_')} alone"
    quantities = _quantities()
    for suffix in sorted(_STATISTICS, key=len, reverse=True):
        if not name.endswith("_" + suffix):
            continue
        quantity = name[: -len(suffix) - 1]
        unit = quantities.get(quantity)
        if unit is None and quantity.startswith("lmu_force_"):  # a leg's, mating
            unit, quantity = "N", f"the largest LMU force of leg {quantity[10:]}"
        if unit is None:
            continue
        kind, text = _STATISTICS[suffix]
        return (unit if kind == "q" else kind), f"{quantity}: {text}"
    raise KeyError(name)


def columns_table(files, extra=None) -> pd.DataFrame:
    """name, unit, description and the files holding it, for every column of the CSV
    ``files`` (in their order, each once), described by :func:`describe` or by ``extra``
    (``{column: (unit, description)}``: a unit's own variables); a column nothing
    describes has them empty."""
    extra = extra or {}
    seen: dict[str, list[str]] = {}
    for path in files:
        for column in pd.read_csv(path, nrows=0).columns:
            seen.setdefault(str(column), []).append(Path(path).name)
    rows = []
    for column, where in seen.items():
        try:
            unit, text = extra[column] if column in extra else describe(column)
        except KeyError:  # written, not described: a test finds it, a user keeps the file
            unit, text = "", ""
        rows.append({"name": column, "unit": unit, "description": text, "files": " ".join(where)})
    return pd.DataFrame(rows, columns=["name", "unit", "description", "files"])


def write_file_columns(path, files, extra=None) -> Path:
    """``FILE_columns.csv`` beside a CSV file written at a path the user chose (``floatover
    waves``, ``floatover cosim``): :func:`columns_table` of ``files``."""
    path = Path(path)
    table = columns_table(files, extra)
    out = path.with_name(path.stem + "_columns.csv")
    atomic_write(out, lambda tmp: table.to_csv(tmp, index=False))
    return out


def write_columns(directory) -> Path:
    """``DIR/columns.csv`` for the CSV files of a results folder (written atomically)."""
    directory = Path(directory)
    first = {name: i for i, name in enumerate(FILE_ORDER)}
    files = sorted(
        (p for p in directory.glob("*.csv") if p.name != "columns.csv"),
        key=lambda p: (first.get(p.name, len(first)), p.name),
    )
    table = columns_table(files)
    path = directory / "columns.csv"
    atomic_write(path, lambda tmp: table.to_csv(tmp, index=False))
    return path

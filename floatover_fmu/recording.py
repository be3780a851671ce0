"""What a run produced, and its NetCDF file: :class:`Recording`, :meth:`Recording.to_netcdf`,
:func:`read_recording`.

The monolithic solver and the co-simulation both return a Recording with the same
columns, so the analysis treats them alike. Its file holds the time series over ``t``, the
events over ``event`` (``event_<column>``), the period, the scenario (JSON) and whatever
provenance the writer adds as attributes.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from floatover_fmu.errors import FloatoverError


class RecordingTooLarge(FloatoverError, ValueError):
    """A run would record more than this machine's memory holds."""


def frame(columns: dict, index) -> pd.DataFrame:
    """A record's columns (1-D arrays of one length) as a frame whose float columns are one
    block, filled in place, in the columns' order. ``pd.DataFrame`` of a dict of arrays
    stacks them through intermediate copies: for the two-body heave-roll-pitch sea of three
    hours (110 MB of columns) its peak was 327 MB above the columns', against the block's
    110 MB here."""
    names = list(columns)
    floats = [k for k in names if np.asarray(columns[k]).dtype.kind == "f"]
    block = np.empty((len(floats), len(index)))
    for row, name in zip(block, floats, strict=True):
        row[...] = columns[name]
    out = pd.DataFrame(block.T, index=index, columns=floats, copy=False)
    for at, name in enumerate(names):  # the others (flags) in their places, each its block
        if name not in out:
            out.insert(at, name, columns[name])
    return out


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _record_bytes(n_samples, n_columns) -> int:
    """Memory of a record of ``n_samples`` rows of ``n_columns`` float64 values, held three
    times while it is made (the states, the table and the file's buffers)."""
    return int(n_samples) * int(n_columns) * 8 * 3


def check_memory(n_samples: int, n_columns: int, what: str, *, detail: str = "") -> None:
    """Refuse, before running, a recording that cannot fit in the available memory."""
    need = _record_bytes(n_samples, n_columns)
    have = available_memory()
    if have is not None and need > 0.8 * have:
        raise RecordingTooLarge(
            f"{what}: the recording would need about {_size(need)} ({n_samples:,} samples of "
            f"{n_columns} columns{detail}), more than the {_size(have)} available; record fewer "
            "periods (n_periods; the transient_periods are not recorded)"
        )


def record_decimation(n_samples, n_columns, steps_per_period, *, budget=0.25) -> int:
    """The smallest factor d, dividing ``steps_per_period / 4``, that keeps a record of
    ``n_samples`` rows within ``budget`` of the available memory (1 if it fits whole)."""
    have = available_memory()
    if have is None:
        return 1
    quarter = max(1, steps_per_period // 4)
    for d in range(1, quarter + 1):
        if quarter % d == 0 and _record_bytes(n_samples // d, n_columns) <= budget * have:
            return d
    return quarter


def _size(n) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.3g} {unit}"
        n /= 1024


#: units and long names of a recording's variables (CF conventions)
VARIABLES = {
    "t": ("s", "simulated time"),
    "z": ("m", "heave displacement of the barge (of the one body), positive up"),
    "v": ("m s-1", "heave velocity of the barge (of the one body)"),
    "x": ("m", "displacement of the Andreaus oscillator"),
    "z_deck": ("m", "heave displacement of the deck, positive up"),
    "v_deck": ("m s-1", "heave velocity of the deck"),
    "z_impact": ("m", "heave displacement of the impacting body (deck, or the one body)"),
    "v_impact": ("m s-1", "heave velocity of the impacting body"),
    "lmu_force": ("N", "LMU mating force on the impacting body, positive up"),
    "dsu_force": ("N", "DSU force of the deck on the barge"),
    "penetration": ("m", "LMU penetration depth (0 without contact)"),
    "contact": ("1", "LMU contact flag (1 while the LMU is closed)"),
    "event_t": ("s", "time of a contact event"),
    "event_kind": (
        "1",
        "kind of contact event: penetration (contact starts) or separation; in six DOFs also "
        "fender_contact, fender_release, cone_contact, cone_release",
    ),
    "event_z": ("m", "heave displacement of the impacting body at the event"),
    "event_v": ("m s-1", "heave velocity of the impacting body at the event (impact velocity)"),
    "event_peak_force": ("N", "peak LMU force of the contact that starts at this event"),
    "event_peak_penetration": ("m", "peak penetration of the contact that starts at this event"),
    "eta": ("m", "wave elevation at the hydro database's origin"),
    "wave_omega": ("rad s-1", "angular frequency of a realised wave component"),
    "wave_amplitude": ("m", "elevation amplitude of a realised wave component"),
    "wave_phase": ("rad", "elevation phase of a realised wave component"),
    "wave_force_amplitude_heave": ("N", "heave force amplitude of a realised wave component"),
    "wave_force_phase_heave": ("rad", "heave force phase of a realised wave component"),
    "wave_target_spectrum": ("m2 s rad-1", "target wave spectrum at a component's frequency"),
    "phi": ("rad", "roll of the barge (of the one body) about x, port up"),
    "theta": ("rad", "pitch of the barge (of the one body) about y, bow down"),
    "phi_rate": ("rad s-1", "roll rate of the barge (of the one body)"),
    "theta_rate": ("rad s-1", "pitch rate of the barge (of the one body)"),
    "phi_deck": ("rad", "roll of the deck about x, port up"),
    "theta_deck": ("rad", "pitch of the deck about y, bow down"),
    "phi_rate_deck": ("rad s-1", "roll rate of the deck"),
    "theta_rate_deck": ("rad s-1", "pitch rate of the deck"),
    # six DOFs (docs/six_dof.md): small motions of the origin and rotations about it
    **{
        f"{name}{body}": (unit, f"{what} of the {'deck' if body else 'barge (of the one body)'}")
        for body in ("", "_deck")
        for name, unit, what in (
            ("surge", "m", "surge displacement (along x, to the bow)"),
            ("sway", "m", "sway displacement (along y, to port)"),
            ("psi", "rad", "yaw about z, bow to port"),
            ("surge_rate", "m s-1", "surge velocity"),
            ("sway_rate", "m s-1", "sway velocity"),
            ("psi_rate", "rad s-1", "yaw rate"),
        )
    },
    "lmu_share": ("1", "share of the deck's weight on the LMUs (mating)"),
    "stroke": ("m", "jack stroke lowered since the start (mating)"),
    "ballast_mass": ("kg", "ballast water taken on since the start (mating)"),
    "draft_change": ("m", "the barge's draft change at the origin, positive deeper (mating)"),
    "event_element": ("1", "the LMU or DSU of a contact event (mating)"),
    "event_leg": ("1", "the leg of a contact event (in six DOFs its fender or cone side)"),
    "event_gap_rate": ("m s-1", "rate of the element's gap at the event: the impact velocity"),
    "wave_heave_rao": (
        "m m-1",
        "heave RAO of the free (no-contact) mode at a component's frequency, metres per metre of wave amplitude",
    ),
}


#: variables of one LMU or DSU, by the prefix before the element's name
_PER_ELEMENT = (
    ("lmu_force_x_", "N", "horizontal force of the LMU cone at leg {} on its body, along x"),
    ("lmu_force_y_", "N", "horizontal force of the LMU cone at leg {} on its body, along y"),
    ("lmu_force_", "N", "force of the LMU at leg {} on the deck, positive up"),
    ("fender_force_", "N", "compression force of fender {} on the hull (pushing it inboard)"),
    ("mooring_tension_", "N", "tension of mooring line {} (pretension plus the linear change)"),
    ("penetration_", "m", "penetration of the LMU at leg {} (0 without contact)"),
    ("lmu_gap_", "m", "gap of the LMU at leg {} (negative while closed)"),
    (
        "dsu_force_",
        "N",
        "force of DSU {} (a snapshot: its dynamic part on the barge; mating: its total on the deck)",
    ),
    ("dsu_gap_", "m", "gap of DSU {} (negative while compressed)"),
)


#: a run's metadata kept in its file (attribute ``run``, JSON), so that the summary and
#: the figures of a run read again from its file are those of the run: the elements and
#: their layout, the DOFs, the hull's outline, a co-simulation's peaks at its steps, a
#: mating operation's key figures
KEPT_META = (
    "legs",
    "dsus",
    "fenders",
    "moorings",
    "dofs",
    "waterline",
    "peaks",
    "operation",
    "mating",
    "lost_energy_fraction",
    "hs",
)


def _plain(value):
    """numpy numbers and arrays as JSON numbers and lists."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON")


def variable_attrs(name: str) -> dict:
    """``units`` and ``long_name`` (and for some, ``flag_*`` or ``comment``) of a variable."""
    if name in VARIABLES:
        units, long_name = VARIABLES[name]
        attrs = {"units": units, "long_name": long_name}
        if name == "contact":
            attrs.update(flag_values=np.array([0, 1], np.int8), flag_meanings="free contact")
        return attrs
    for prefix, units, text in _PER_ELEMENT:
        if name.startswith(prefix):
            return {"units": units, "long_name": text.format(name[len(prefix) :])}
    if name.startswith("xi") and name[2:].isdigit():
        return {
            "units": "1",
            "long_name": (
                f"radiation state {name[2:]} of the barge's state-space model (the balanced "
                "realization's scale, not a physical unit)"
            ),
            "comment": (
                "state of the balanced realization of the radiation impulse response "
                "(Kung's method and balanced truncation): xi' = A xi + B v, radiation force "
                "-(C xi + D v) [N]; its scale is the realization's, not a physical unit"
            ),
        }
    return {"units": "1", "long_name": name}  # undescribed: tests/test_units.py finds it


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
    waves : DataFrame or None
        The realised wave components of an irregular sea (one row per component; see
        :func:`floatover_fmu.models.reference.components_table`).
    """

    series: pd.DataFrame
    events: pd.DataFrame
    period: float
    meta: dict = field(default_factory=dict)
    waves: pd.DataFrame | None = None

    def to_netcdf(self, path, scenario: dict, attrs=None):
        """Write the recording to ``path`` with ``scenario`` (JSON) and ``attrs`` as
        attributes (callers that need atomicity write to a temporary path and rename)."""
        self.to_dataset(scenario, attrs).to_netcdf(path)

    def to_dataset(self, scenario: dict, attrs=None):
        """The recording as an xarray Dataset (what :meth:`to_netcdf` writes)."""
        import xarray as xr

        s = self.series
        data = {
            c: ("t", s[c].to_numpy().astype(np.int8 if s[c].dtype == bool else float))
            for c in s.columns
        }
        for c in self.events.columns:
            values = self.events[c].to_numpy()
            data[f"event_{c}"] = ("event", values.astype(str) if values.dtype == object else values)
        if self.waves is not None:
            for c in self.waves.columns:
                data[f"wave_{c}"] = ("component", self.waves[c].to_numpy(float))
        ds = xr.Dataset(data, coords={"t": s.index.to_numpy()})
        for name in ds.variables:
            described = variable_attrs(str(name))
            if ds[name].dtype.kind in "US":  # CF: a text variable has no units
                described.pop("units", None)
            ds[name].attrs.update(described)
        ds["t"].attrs["axis"] = "T"
        ds.attrs.update(
            Conventions="CF-1.8",
            title=f"floatover run {scenario.get('scenario_id') or ''}".strip(),
            source="floatover: wave-induced LMU impacts during float-over installation",
        )
        ds.attrs.update(attrs or {})
        ds.attrs["scenario"] = json.dumps({k: v for k, v in scenario.items() if v is not None})
        ds.attrs["period"] = self.period
        kept = {k: self.meta[k] for k in KEPT_META if self.meta.get(k) is not None}
        if kept:  # what a summary and a figure read again from the file
            ds.attrs["run"] = json.dumps(kept, default=_plain)
        return ds


def read_recording(path) -> Recording:
    """A Recording back from :meth:`Recording.to_netcdf`'s file."""
    import xarray as xr

    with xr.open_dataset(path) as ds:
        ds.load()
    series = pd.DataFrame(
        {k: ds[k].to_numpy() for k in ds.data_vars if "t" in ds[k].dims},
        index=pd.Index(ds["t"].to_numpy(), name="t"),
    )
    events = pd.DataFrame({k[6:]: ds[k].to_numpy() for k in ds.data_vars if k.startswith("event_")})
    if "kind" in events:
        events["kind"] = events["kind"].astype(str)
    waves = pd.DataFrame({k[5:]: ds[k].to_numpy() for k in ds.data_vars if k.startswith("wave_")})
    return Recording(
        waves=waves if len(waves.columns) else None,
        series=series,
        events=events,
        period=float(ds.attrs["period"]),
        meta={
            **ds.attrs,
            **json.loads(ds.attrs.get("run", "{}")),
            "scenario": json.loads(ds.attrs["scenario"]),
        },
    )

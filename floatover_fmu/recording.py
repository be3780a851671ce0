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


def check_memory(n_samples: int, n_columns: int, what: str, *, copies: int = 3) -> None:
    """Refuse, before running, a recording that cannot fit: ``n_samples`` rows of
    ``n_columns`` float64 values, held ``copies`` times (the states, the table and the
    file's buffers)."""
    need = int(n_samples) * int(n_columns) * 8 * copies
    have = available_memory()
    if have is not None and need > 0.8 * have:
        raise RecordingTooLarge(
            f"{what}: the recording would need about {_size(need)} ({n_samples:,} samples of "
            f"{n_columns} columns), more than the {_size(have)} available; record fewer "
            "periods (n_periods) or run the transient separately (transient_periods is "
            "not recorded)"
        )


def _size(n) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.3g} {unit}"
        n /= 1024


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
        ds = xr.Dataset(data, coords={"t": s.index.to_numpy()})
        ds.attrs.update(attrs or {})
        ds.attrs["scenario"] = json.dumps({k: v for k, v in scenario.items() if v is not None})
        ds.attrs["period"] = self.period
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
    return Recording(
        series=series,
        events=events,
        period=float(ds.attrs["period"]),
        meta={**ds.attrs, "scenario": json.loads(ds.attrs["scenario"])},
    )

"""The radiation-fit cache: a fit is made once per database content and fit options, read
back exactly, refitted when its entry is damaged, and never read half-written."""

import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from floatover_fmu.hydro import cache
from floatover_fmu.hydro.database import SHIPPED
from floatover_fmu.models import assembly


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty cache folder, and nothing fitted in this process's memory."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    cache._memory.clear()
    assembly.radiation.cache_clear()
    for key in cache.STATS:
        cache.STATS[key] = 0
    yield tmp_path
    cache._memory.clear()
    assembly.radiation.cache_clear()


def _forget():
    """What a new process starts with: an empty memory, the same disk."""
    cache._memory.clear()
    assembly.radiation.cache_clear()


def _entries():
    return sorted((cache.cache_dir() / "fits").glob("*.npz"))


def test_a_fit_read_back_is_the_fit(fresh_cache):
    db, fit = cache.cached_fit("barge")
    assert cache.STATS["fitted"] == 1 and len(_entries()) == 1
    _forget()
    db2, fit2 = cache.cached_fit("barge")
    assert cache.STATS == {**cache.STATS, "fitted": 1, "disk": 1}
    for name in ("A", "B", "C", "D"):  # float64 stored as such: bit for bit
        np.testing.assert_array_equal(getattr(fit2.model, name), getattr(fit.model, name))
    np.testing.assert_array_equal(fit2.irf.h, fit.irf.h)
    assert fit2.report == fit.report and fit2.table == fit.table
    for name in ("omega", "added_mass", "radiation_damping", "excitation_force"):
        np.testing.assert_array_equal(getattr(db2, name), getattr(db, name))
    assert db2.hydrostatic_stiffness == db.hydrostatic_stiffness
    assert db2.source == db.source
    # the coefficients with capytaine's dimensions are still the file's
    assert db2.coefficients.equals(db.coefficients)


def test_a_second_batch_makes_no_fit(fresh_cache):
    from orchestrator.study.batch import run_batch

    csv = fresh_cache / "two.csv"
    csv.write_text(
        "scenario_id,system,wave_height,wave_period,n_periods,transient_periods\n"
        "a,one_body,1.5,10,3,0\nb,one_body,1.5,12,3,0\nc,two_body,1.5,12,3,0\n"
    )
    run_batch(csv, fresh_cache / "first", jobs=1, progress=False)
    assert cache.STATS["fitted"] == 1  # one database and one option set: one fit
    _forget()
    run_batch(csv, fresh_cache / "second", jobs=1, progress=False)
    assert cache.STATS["fitted"] == 1 and cache.STATS["disk"] == 1


def test_a_changed_database_or_option_is_fitted_again(fresh_cache):
    import xarray as xr

    cache.cached_fit("barge")
    cache.cached_fit("barge", order=4)  # another option: another fit
    assert cache.STATS["fitted"] == 2
    copy = fresh_cache / "barge.nc"
    shutil.copy(SHIPPED["barge"], copy)
    cache.cached_fit(str(copy))  # the same content under another name: no fit
    assert cache.STATS["fitted"] == 2
    with xr.open_dataset(SHIPPED["barge"]) as ds:
        changed = ds.load()
    changed["added_mass"] = changed["added_mass"] * 1.01
    changed.to_netcdf(copy)
    _, fit = cache.cached_fit(str(copy))
    assert cache.STATS["fitted"] == 3
    assert len(_entries()) == 3
    assert fit.database.added_mass[0] == pytest.approx(
        1.01 * cache.cached_fit("barge")[0].added_mass[0], rel=1e-12
    )


def test_a_truncated_entry_is_refitted_with_a_warning(fresh_cache):
    _, fit = cache.cached_fit("barge")
    (entry,) = _entries()
    data = entry.read_bytes()
    entry.write_bytes(data[: len(data) // 2])
    _forget()
    with pytest.warns(UserWarning, match="cannot be read.*refitting"):
        _, again = cache.cached_fit("barge")
    assert cache.STATS["refitted_corrupt"] == 1 and cache.STATS["fitted"] == 2
    np.testing.assert_array_equal(again.model.A, fit.model.A)
    _forget()
    cache.cached_fit("barge")  # the entry was replaced by a whole one
    assert cache.STATS["disk"] == 1


def _edit(entry, name, factor):
    """Multiply one array of an entry by ``factor`` and write it back as the same ``.npz``
    (its stored sha256 untouched): an entry edited in place."""
    with np.load(entry, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays[name] = arrays[name] * factor
    with open(entry, "wb") as f:
        np.savez(f, **arrays)


def test_an_entry_edited_in_place_is_refitted(fresh_cache):
    """A fit entry whose output matrix was scaled by 4 (LMU force x4 downstream) does not
    match its sha256: it is refitted with a warning, and the fit is the true one."""
    _, fit = cache.cached_fit("barge")
    (entry,) = _entries()
    _edit(entry, "C", 4.0)
    _forget()
    with pytest.warns(UserWarning, match="does not match its sha256"):
        _, again = cache.cached_fit("barge")
    assert cache.STATS["refitted_corrupt"] == 1 and cache.STATS["fitted"] == 2
    np.testing.assert_array_equal(again.model.C, fit.model.C)


def test_a_fit_entry_holds_no_database_and_the_database_entry_is_checked(fresh_cache):
    """The fit entry carries the fit alone; the database's parsed copy (kept so that a run
    need not import xarray) is checked against its sha256 and read again from the file when
    it was edited: the excitation is the file's."""
    db, _ = cache.cached_fit("barge")
    (entry,) = _entries()
    with np.load(entry) as z:
        assert not {"omega", "added_mass", "radiation_damping", "excitation_force"} & set(z.files)
    (copy,) = sorted((cache.cache_dir() / "databases").glob("*.npz"))
    _edit(copy, "excitation_force", 4.0)
    _forget()
    with pytest.warns(UserWarning, match="does not match its sha256"):
        db2, _ = cache.cached_fit("barge")
    np.testing.assert_array_equal(db2.excitation_force, db.excitation_force)


WRITER = """
import sys
from floatover_fmu.hydro import cache
from floatover_fmu.hydro.identification import fit_radiation
from floatover_fmu.hydro.load import load_database
db = load_database("barge")
fit = fit_radiation(db, **cache.FIXED_OPTIONS)
for _ in range(int(sys.argv[2])):
    cache._store(cache.Path(sys.argv[1]), lambda tmp: cache.write_entry(tmp, fit))
"""

READER = """
import sys, os
from floatover_fmu.hydro import cache
from floatover_fmu.hydro.load import load_database
database = load_database("barge")
path, reads = cache.Path(sys.argv[1]), 0
while not os.path.exists(sys.argv[2]) or reads == 0:
    if path.exists():
        fit = cache.read_entry(path, database)  # raises on a partial entry
        assert fit.model.order == fit.report.order
        reads += 1
print(reads)
"""


def test_concurrent_writers_never_expose_a_partial_entry(tmp_path):
    """Two processes write the same entry over and over while a third reads it: every read
    finds a whole entry (a non-atomic write fails this at once: np.load of a half-written
    zip raises)."""
    entry = tmp_path / "fits" / "entry.npz"
    done = tmp_path / "done"
    code = [textwrap.dedent(WRITER), textwrap.dedent(READER)]
    reader = subprocess.Popen(
        [sys.executable, "-c", code[1], str(entry), str(done)], stdout=subprocess.PIPE, text=True
    )
    writers = [
        subprocess.Popen([sys.executable, "-c", code[0], str(entry), "150"]) for _ in range(2)
    ]
    assert [w.wait(timeout=300) for w in writers] == [0, 0]
    done.touch()
    out, _ = reader.communicate(timeout=300)
    assert reader.returncode == 0
    assert int(out) > 10
    assert not list(entry.parent.glob(".*.tmp"))  # no temporary file left behind

import pytest

from floatover_fmu.hydro import load_database


@pytest.fixture(scope="session")
def hemisphere():
    return load_database("hemisphere")


@pytest.fixture(scope="session")
def barge():
    return load_database("barge")


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """Every FMU built once per test session (the same builder `floatover build-fmus` uses)."""
    from floatover_fmu.build import build_fmus

    out = tmp_path_factory.mktemp("fmus")
    build_fmus(out)
    return out


def _check_columns(folder):
    """A results folder's columns.csv names every column of its CSV files once, each
    with a unit and a description (orchestrator.study.columns)."""
    import pandas as pd

    folder = __import__("pathlib").Path(folder)
    table = pd.read_csv(folder / "columns.csv", keep_default_na=False)
    assert table["name"].is_unique
    written = set()
    for path in folder.glob("*.csv"):
        if path.name != "columns.csv":
            written |= set(pd.read_csv(path, nrows=0).columns)
    assert set(table["name"]) == written
    undescribed = table[(table["unit"] == "") | (table["description"] == "")]
    assert undescribed.empty, f"columns without a unit or description: {list(undescribed['name'])}"
    return table


@pytest.fixture
def columns_described():
    """``columns_described(DIR)``: asserts DIR/columns.csv describes every CSV column."""
    return _check_columns

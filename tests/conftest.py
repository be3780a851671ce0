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

import pytest

from floatover_fmu.hydro import load_database


@pytest.fixture(scope="session")
def hemisphere():
    return load_database("hemisphere")


@pytest.fixture(scope="session")
def barge():
    return load_database("barge")

"""A record's frame (floatover_fmu.recording.frame): the table pandas would make of the
same columns, made without pandas' intermediate copies."""

import tracemalloc

import numpy as np
import pandas as pd

from floatover_fmu.recording import frame


def _columns(n=200_000):
    """The shape of a run's columns: views of the states' array (strided), arrays of their
    own and a contact flag among them."""
    rng = np.random.default_rng(3)
    x = rng.standard_normal((n, 12))
    columns = {f"x{i}": x[:, i] for i in range(6)}
    columns["contact"] = x[:, 0] > 0
    columns["force"] = np.where(columns["contact"], 3e6 * x[:, 1], 0.0)
    columns |= {f"x{i}": x[:, i] for i in range(6, 12)}
    return columns, pd.Index(np.arange(n) * 0.1, name="t")


def test_the_frame_is_pandas_frame_of_the_same_columns():
    """Values, dtypes, column order and index equal to ``pd.DataFrame(columns)``'s exactly."""
    columns, index = _columns(5_000)
    pd.testing.assert_frame_equal(frame(columns, index), pd.DataFrame(columns, index=index))


def test_the_frame_costs_its_block_and_no_more():
    """The memory allocated while the frame is made peaks at its float block (below 1.05
    times: the flag and the frame's own bookkeeping; measured 1.01), where
    ``pd.DataFrame`` of the dict goes above twice it (measured 3.0 times)."""
    columns, index = _columns()
    block = 13 * len(index) * 8  # the float columns
    tracemalloc.start()
    try:
        ours = frame(columns, index)
        ours_peak = tracemalloc.get_traced_memory()[1]
        del ours
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        theirs = pd.DataFrame(columns, index=index)
        theirs_peak = tracemalloc.get_traced_memory()[1] - base
        del theirs
    finally:
        tracemalloc.stop()
    assert ours_peak < 1.05 * block
    assert theirs_peak > 2 * block

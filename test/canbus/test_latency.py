"""The control-step latency histogram: binning, quantile bounds, and its diagnostic encoding
read back from (untrusted) bags."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from steertune_ros.canbus.latency import EDGES_MS, HISTOGRAM_KEY, LatencyHistogram, decode


def test_each_latency_lands_in_the_first_bin_whose_edge_is_not_below_it():
    hist = LatencyHistogram()
    cases = {0.05: 0.1, 0.1: 0.1, 0.1001: 0.15, 9.99: 10.0, 10.0: 10.0, 10.5: 15.0,
             1000.0: 1000.0, 5000.0: math.inf}      # latency [ms] -> upper edge of its bin
    for ms in cases:
        hist.add(ms * 1e-3)
    expected = [0] * (len(EDGES_MS) + 1)
    for edge in cases.values():
        expected[EDGES_MS.index(edge) if edge in EDGES_MS else len(EDGES_MS)] += 1
    assert hist.counts == expected
    assert hist.total == 8 and hist.max_ms == pytest.approx(5000.0)


def test_not_a_latency_is_not_counted():
    hist = LatencyHistogram()
    for value in (-1e-3, math.nan, math.inf):
        hist.add(value)
    assert hist.total == 0 and math.isnan(hist.quantile_bound(0.5))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 3.0, allow_nan=False), min_size=1, max_size=300),
       st.floats(0.01, 1.0))
def test_quantile_bound_is_an_upper_bound_within_one_bin(seconds, q):
    """The reported bound is >= the exact q-quantile (rank ceil(q n)) and no further above it
    than the bin the quantile is in."""
    hist = LatencyHistogram()
    for s in seconds:
        hist.add(s)
    ms = np.sort(np.asarray(seconds) * 1e3)
    exact = ms[max(1, math.ceil(q * ms.size)) - 1]
    bound = hist.quantile_bound(q)
    assert bound >= exact - 1e-9
    edges = np.asarray(EDGES_MS)
    i = int(np.searchsorted(edges, exact, side="left"))
    assert bound == (edges[i] if i < edges.size else hist.max_ms)


def test_encoding_round_trips_and_the_diagnostic_values_agree():
    rng = np.random.default_rng(3)
    hist = LatencyHistogram()
    for s in rng.lognormal(np.log(2e-3), 0.8, 5000):
        hist.add(s)
    values = hist.diagnostic_values()
    back = decode(values[HISTOGRAM_KEY])
    assert back.edges_ms == hist.edges_ms and back.counts == hist.counts
    assert back.max_ms == pytest.approx(hist.max_ms, rel=1e-5)
    assert int(values["latency_samples"]) == 5000
    assert float(values["latency_p99_ms_at_most"]) == pytest.approx(hist.quantile_bound(0.99))


@pytest.mark.parametrize("text, expected", [
    (b"0.1:1 inf:0 max:1", "not text"),
    ("", "0 fields"),
    ("0.1:1", "1 fields"),
    ("0.1:1 " * 300 + "inf:0 max:1", "fields"),
    ("0.1-1 inf:0 max:1", "not 'edge:count'"),
    ("0.1:1 0.2:3 max:1", "does not end with"),
    ("0.1:x inf:0 max:1", "not a number"),
    ("0.2:1 0.1:1 inf:0 max:1", "not positive and increasing"),
    ("nan:1 inf:0 max:1", "not positive and increasing"),
    ("0.1:-1 inf:0 max:1", "negative"),
    ("0.1:1 inf:0 max:inf", "negative count or maximum"),
])
def test_a_recorded_histogram_that_is_not_one_is_a_one_line_error(text, expected):
    with pytest.raises(ValueError) as err:
        decode(text)
    assert expected in str(err.value) and "\n" not in str(err.value)

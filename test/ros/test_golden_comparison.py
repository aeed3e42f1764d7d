"""The comparison of a run with its golden bag's recorded summary (conftest): floats to
rounding, everything else exactly."""

import math

import pytest

from .conftest import ROUNDING, assert_equal_to_rounding, recorded_summary

pytestmark = pytest.mark.ros


def test_a_recorded_summary_equals_itself_and_its_rounding():
    recorded = recorded_summary("golden_fast")["tuning"]
    assert_equal_to_rounding(recorded, recorded)
    plant = dict(recorded["plant"], K=recorded["plant"]["K"] * (1 + ROUNDING / 10))
    assert_equal_to_rounding(dict(recorded, plant=plant), recorded)


@pytest.mark.parametrize("new, old", [
    ({"K": 0.1 * (1 + 10 * ROUNDING)}, {"K": 0.1}),     # a float beyond rounding
    ({"K": math.nan}, {"K": 0.1}),
    ({"order": 2}, {"order": 1}),                        # ints exactly
    ({"order": 1.0}, {"order": 1}),                      # and of the same type
    ({"ok": False}, {"ok": True}),
    ({"rule": "thesis"}, {"rule": "delay_aware"}),
    ({"K": 0.1, "tau": 0.2}, {"K": 0.1}),                # the same keys
    ({"fits": [0.1]}, {"fits": [0.1, 0.2]}),             # the same lengths
])
def test_any_other_difference_fails(new, old):
    with pytest.raises(AssertionError):
        assert_equal_to_rounding(new, old)


def test_nan_equals_nan():
    assert_equal_to_rounding({"se": math.nan}, {"se": math.nan})

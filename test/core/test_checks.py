"""`checks.real_number`: what every core module accepts as a number, and the one-line refusal
in the caller's own error type; `checks.noise_seed`: a seed; `checks.fields_from_mapping`: a
config mapping of a dataclass."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
import pytest

from steertune_ros.core.checks import fields_from_mapping, noise_seed, real_number


class Refused(ValueError):
    pass


@pytest.mark.parametrize("value", [1, 2.5, np.float32(0.5), np.int64(3), np.array(4.0)])
def test_real_numbers_of_every_kind_are_floats(value):
    out = real_number("x", value, Refused)
    assert type(out) is float and out == float(value)


@pytest.mark.parametrize("value, says", [
    (True, "must be a real number"), ("1.5", "must be a real number"),
    (b"1", "must be a real number"), (None, "must be a real number"),
    ([1.0, 2.0], "must be a real number"), (math.nan, "must be finite"),
    (math.inf, "must be finite"), (-math.inf, "must be finite")])
def test_what_is_not_a_finite_real_number_is_refused_in_one_line(value, says):
    with pytest.raises(Refused) as err:
        real_number("gain", value, Refused)
    assert str(err.value).startswith(f"gain {says}, got ") and "\n" not in str(err.value)


def test_bounds_and_infinity_where_allowed():
    assert real_number("x", 0.0, Refused, lo=0.0) == 0.0
    with pytest.raises(Refused, match=r"x must be > 0, got 0.0"):
        real_number("x", 0.0, Refused, lo=0.0, lo_open=True)
    with pytest.raises(Refused, match=r"x must be >= 1, got 0.5"):
        real_number("x", 0.5, Refused, lo=1.0)
    with pytest.raises(Refused, match=r"x must be <= 2, got 3"):
        real_number("x", 3, Refused, hi=2.0)
    assert real_number("x", math.inf, Refused, allow_inf=True) == math.inf
    with pytest.raises(Refused, match="must be finite"):
        real_number("x", math.nan, Refused, allow_inf=True)


def test_the_error_may_be_a_factory():
    made = []

    def factory(message):
        made.append(message)
        return Refused(f"[code] {message}")

    with pytest.raises(Refused, match=r"^\[code\] ts must be > 0"):
        real_number("ts", -1.0, factory, lo=0.0, lo_open=True)
    assert made == ["ts must be > 0, got -1.0"]


@dataclass
class _Config:
    gain: float = 1.0
    stop: Optional[float] = None
    name: str = "a"


@pytest.mark.parametrize("value", [0, 7, np.int64(3), np.uint8(2), 2**70])
def test_non_negative_integers_of_every_kind_are_seeds(value):
    out = noise_seed(value, Refused)
    assert type(out) is int and out == int(value)


@pytest.mark.parametrize("value", [-1, np.int32(-2), True, 1.0, "1", None, np.array(3)])
def test_what_is_not_a_seed_is_refused_in_one_line(value):
    with pytest.raises(Refused, match=r"^seed must be a non-negative int, got ") as info:
        noise_seed(value, Refused)
    assert "\n" not in str(info.value)


def test_every_seeded_model_refuses_a_bad_seed_in_its_own_error():
    from steertune_ros.core.plant import PlantConfig, PlantError, SteeringPlant
    from steertune_ros.core.simulate import SimulationError, batch_closed_loop
    from steertune_ros.core.tuning_search import SearchConfig, SearchError
    from steertune_ros.multibody.vehicle import MultibodyConfig, MultibodyError

    with pytest.raises(PlantError, match="seed must be a non-negative int"):
        PlantConfig(seed=-1).validate()
    with pytest.raises(PlantError, match="seed must be a non-negative int"):
        SteeringPlant(PlantConfig()).reset(seed=True)
    with pytest.raises(SearchError, match="seed must be a non-negative int"):
        SearchConfig(seed=-3).validate()
    with pytest.raises(MultibodyError, match="seed must be a non-negative int"):
        MultibodyConfig(vehicle="V0", seed=-1).validate()
    with pytest.raises(SimulationError, match="seed must be a non-negative int"):
        batch_closed_loop(PlantConfig(), {"order": 1, "b0": 1.0, "omega_cl": 1.0,
                                          "k_eso": 5.0}, np.zeros(50), seed=-1)


def test_a_config_mapping_gives_numbers_names_as_they_are_and_optional_nones():
    got = fields_from_mapping(_Config, {"gain": np.int64(2), "stop": None, "name": [1]},
                              Refused, "toy config", as_is=("name",), optional=("stop",))
    assert got == {"gain": 2.0, "stop": None, "name": [1]} and type(got["gain"]) is float
    assert fields_from_mapping(_Config, {"stop": 0.5}, Refused, "toy config",
                               optional=("stop",)) == {"stop": 0.5}


@pytest.mark.parametrize("data, says", [
    ([1], "toy config must be a mapping, got list"),
    ({"gain": 1, "colour": 2}, "unknown toy config keys ['colour']; valid keys are "
                               "['gain', 'name', 'stop']"),
    ({"gain": None}, "gain must be a real number, got None"),
    ({"stop": "x"}, "stop must be a real number, got 'x'"),
])
def test_a_bad_config_mapping_is_refused_in_one_line(data, says):
    with pytest.raises(Refused) as refused:
        fields_from_mapping(_Config, data, Refused, "toy config", optional=("stop",))
    assert str(refused.value) == says

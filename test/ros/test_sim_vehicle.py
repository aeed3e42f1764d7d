"""The simulated vehicle node: which model a vehicle config builds, and a model that fails."""

from __future__ import annotations

import sys

import pytest

from steertune_ros.config_paths import config_file
from steertune_ros.core.plant import SteeringPlant
from steertune_ros.multibody.vehicle import MultibodyVehicle
from steertune_ros.nodes.sim_vehicle import SimVehicle, load_plant_config


def test_a_vehicle_config_builds_its_model(ros, can_channel):
    bus = {"channel": can_channel, "autostart": False}
    synthetic = ros.node(SimVehicle, params={
        **bus, "vehicle_config": str(config_file("sim_fast.yaml"))})
    assert isinstance(synthetic.plant, SteeringPlant)
    multibody = ros.node(SimVehicle, params={
        **bus, "vehicle_config": str(config_file("vehicles/v4.yaml")), "seed": 3})
    assert isinstance(multibody.plant, MultibodyVehicle)
    assert multibody.plant.config.vehicle == "V4" and multibody.plant.config.noise_sigma > 0
    assert multibody.plant.measure() != multibody.plant.angle     # noise of seed 3


class _FailingModel:
    """A model that cannot go on (as a diverged simulation reports itself)."""

    def measure(self) -> float:
        return 0.0

    def step(self, u: float) -> float:
        raise ValueError("MuJoCo reset the simulation at t=0.001 s (non-finite state)")


def test_a_failing_model_stops_the_simulation_with_one_error_naming_it(ros, can_channel,
                                                                      capfd):
    sim = ros.node(SimVehicle, params={"channel": can_channel, "autostart": False,
                                       "lockstep_timeout": 0.01})
    sim.plant = _FailingModel()
    sim.run()                      # advances after the timeout, the step fails, the loop ends
    err = capfd.readouterr().err
    assert "the vehicle model failed: MuJoCo reset the simulation" in err, err
    assert "CAN bus failed" not in err and "Traceback" not in err
    assert sim.time == 1.0, "time must not advance past a failed step"


def test_a_multibody_config_without_mujoco_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "steertune_ros.multibody.vehicle", None)
    with pytest.raises(ValueError, match="needs the mujoco package") as refused:
        load_plant_config(str(config_file("vehicles/v0.yaml")))
    assert "\n" not in str(refused.value)

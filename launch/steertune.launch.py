"""The stack on a vehicle: every node a process of its own, with one params file.

    ros2 launch steertune_ros steertune.launch.py [params_file:=...] [channel:=can0]
        [interface:=socketcan] [output_dir:=runs]

starts the CAN bridge, the recorder, the ramp and step experiments, the tuner and the 100 Hz
controller. Nothing moves until a commander is started through its services (``ros2 service
call /ramp_experiment/start std_srvs/srv/Trigger``; the README lists a run's sequence).
``autotune`` builds these nodes itself: use one or the other on a bus, never both. Check the
vehicle-specific values of the params file first
(articulation range, valve limit ``can_bridge.v_max_ma``): the default is the package's
``config/steertune.yaml``. No node is respawned: when one dies the valve goes to zero (the
bridge's command timeout, or the bridge itself gone), and a run is restarted deliberately.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "steertune_ros"

# (executable, node name): the names are the params file's top-level keys
NODES = (
    ("can_bridge", "can_bridge"),
    ("recorder", "recorder"),
    ("ramp_experiment", "ramp_experiment"),
    ("step_experiment", "step_experiment"),
    ("tuner", "tuner"),
    ("controller", "controller"),
)
BUS_NODES = ("can_bridge", "recorder")   # the nodes that open the CAN channel


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory(PACKAGE), "config",
                                  "steertune.yaml")
    args = [
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="ROS parameter YAML of every node"),
        DeclareLaunchArgument("interface", default_value="socketcan",
                              description="python-can interface of the vehicle bus"),
        DeclareLaunchArgument("channel", default_value="can0",
                              description="CAN channel of the vehicle bus"),
        DeclareLaunchArgument("output_dir", default_value="runs",
                              description="where the recorder writes the run's bag"),
    ]
    params = LaunchConfiguration("params_file")
    bus = {"interface": LaunchConfiguration("interface"),
           "channel": LaunchConfiguration("channel")}
    nodes = []
    for executable, name in NODES:
        parameters = [params]
        if name in BUS_NODES:
            parameters.append(bus)
        if name == "recorder":
            parameters.append({"output_dir": LaunchConfiguration("output_dir")})
        nodes.append(Node(package=PACKAGE, executable=executable, name=name,
                          parameters=parameters, output="screen", emulate_tty=True))
    return LaunchDescription(args + nodes)

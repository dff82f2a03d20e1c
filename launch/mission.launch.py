"""The whole mission graph, as ``sounding mission`` starts it, for ``ros2 launch``.

    ros2 launch sounding_ros mission.launch.py
    ros2 launch sounding_ros mission.launch.py wind:=profile_b namespace:=pad_a samples:=1000

Seven nodes under one namespace (relative names: two pads run side by side in one
domain), each reading the shipped params file (``/**/`` keys reach namespaced nodes)
with the launch arguments on top. The Fast DDS profile of the graph (a 3 s discovery
lease: dead peers are seen in seconds) is set for every node.

Not tested against a real ``launch`` (it is not installable from the pip wheels): the
test suite checks that every executable, parameter and file this names exists
(test/test_launch_file.py).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description():
    share = get_package_share_directory("sounding_ros")
    arg = LaunchConfiguration
    declared = [
        DeclareLaunchArgument("namespace", default_value="",
                              description="ROS namespace of the whole graph (a pad)"),
        DeclareLaunchArgument("wind", default_value="profile_a",
                              description="wind source: a file, a bag or a built-in name"),
        DeclareLaunchArgument("rocket", default_value="paper",
                              description="rocket YAML or built-in name"),
        DeclareLaunchArgument("site_latitude_deg", default_value="40.0"),
        DeclareLaunchArgument("site_longitude_deg", default_value="100.0"),
        DeclareLaunchArgument("site_altitude_m", default_value="1000.0"),
        DeclareLaunchArgument("samples", default_value="200",
                              description="Monte Carlo samples per solution"),
        DeclareLaunchArgument("output", default_value="mission_bag",
                              description="bag folder the recorder creates"),
        DeclareLaunchArgument("tracked_body", default_value="sonde",
                              description="the body the tracked receiver rides after "
                              "the separation"),
        DeclareLaunchArgument("radar_stations", default_value="",
                              description="the tracker's radar station files, "
                              "comma-separated (empty: no radar)"),
        DeclareLaunchArgument(
            "params_file", default_value=os.path.join(share, "config", "params",
                                                      "mission.yaml")),
    ]
    params = arg("params_file")
    ns = arg("namespace")

    def node(executable, **overrides):
        return Node(package="sounding_ros", executable=executable, name=executable,
                    namespace=ns, output="screen", parameters=[params, overrides])

    return LaunchDescription(declared + [
        SetEnvironmentVariable("FASTRTPS_DEFAULT_PROFILES_FILE",
                               os.path.join(share, "config", "dds",
                                            "fastdds_profiles.xml")),
        node("mission_recorder", output=arg("output")),
        node("trajectory_simulator", rocket=arg("rocket")),
        node("recovery_predictor", rocket=arg("rocket"), samples=arg("samples")),
        node("launch_window"),
        node("flight_tracker", rocket=arg("rocket"), tracked_body=arg("tracked_body"),
             radar_stations=arg("radar_stations"),
             site_latitude_deg=arg("site_latitude_deg"),
             site_longitude_deg=arg("site_longitude_deg"),
             site_altitude_m=arg("site_altitude_m")),
        node("wind_compensator"),
        node("wind_profile_publisher", wind=arg("wind"),
             site_latitude_deg=arg("site_latitude_deg"),
             site_longitude_deg=arg("site_longitude_deg"),
             site_altitude_m=arg("site_altitude_m")),
    ])

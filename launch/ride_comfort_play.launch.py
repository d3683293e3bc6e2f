"""The node (ride_comfort.launch.py) and ``ride-comfort play`` publishing a drive log into it.

    ros2 launch ride_comfort_node ride_comfort_play.launch.py log:=/path/paper_accel_0_30.mcap

The player publishes ``/clock`` from the log times and the node follows it (``use_sim_time``),
so the metrics carry the log's times whatever the pace (``rate:=4.0``). The other arguments
of ride_comfort.launch.py (speed, accel, their types, params_file, namespace) pass through.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    """Declare ``log`` and ``rate``, include the node's launch file, start the player."""
    node_launch = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(PathJoinSubstitution([
            FindPackageShare("ride_comfort_node"), "launch", "ride_comfort.launch.py"])),
        launch_arguments={"use_sim_time": "true"}.items(),
    )
    player = Node(
        package="ride_comfort_node",
        executable="ride-comfort",  # the project's command, installed beside the node
        name="ride_comfort_play",
        output="screen",
        arguments=["play", LaunchConfiguration("log"), "--rate", LaunchConfiguration("rate"),
                   "--clock"],
    )
    return LaunchDescription([
        DeclareLaunchArgument("log", description="ROS 2 MCAP drive log (or rosbag2 folder)"),
        DeclareLaunchArgument("rate", default_value="1.0", description="pace factor"),
        node_launch,
        player,
    ])

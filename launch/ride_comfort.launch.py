"""Launch the ride-comfort node: its parameters file, input remappings, optional sim time.

    ros2 launch ride_comfort_node ride_comfort.launch.py
    ros2 launch ride_comfort_node ride_comfort.launch.py speed:=/vehicle/speed \
        speed_type:=std_msgs/msg/Float64 accel:=/vehicle/imu params_file:=/path/params.yaml

The node subscribes to the relative topics ``speed`` and ``accel`` (its ``speed_topic`` and
``accel_topic`` parameters); the launch arguments ``speed`` and ``accel`` remap them to the
vehicle's topics. The defaults are the CARLA ego vehicle's speedometer and IMU (the bundled
drive log ``bags/paper_accel_0_30.mcap`` has the same topics). Every other parameter comes from
``params_file`` (default: the package's ``config/params.yaml``, keyed ``/**``).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

ARGUMENTS = (
    # name, default, description
    ("params_file", PathJoinSubstitution([FindPackageShare("ride_comfort_node"), "config",
                                          "params.yaml"]),
     "YAML parameters of the node (keyed /** or /ride_comfort)"),
    ("namespace", "", "namespace of the node (its ~/... topics follow it)"),
    ("speed", "/carla/ego_vehicle/speedometer", "speed input topic (remaps 'speed')"),
    ("speed_type", "std_msgs/msg/Float32", "message type of the speed topic"),
    ("accel", "/carla/ego_vehicle/imu", "acceleration input topic (remaps 'accel')"),
    ("accel_type", "sensor_msgs/msg/Imu", "message type of the acceleration topic"),
    ("use_sim_time", "false", "follow /clock (true with `ride-comfort play --clock`)"),
)


def generate_launch_description() -> LaunchDescription:
    """The node with the parameters file, then the launch arguments on top of it."""
    args = [DeclareLaunchArgument(name, default_value=default, description=text)
            for name, default, text in ARGUMENTS]
    node = Node(
        package="ride_comfort_node",
        executable="ride_comfort_node",
        name="ride_comfort",
        namespace=LaunchConfiguration("namespace"),
        output="screen",
        parameters=[
            LaunchConfiguration("params_file"),
            {
                "speed_topic": "speed",
                "speed_type": LaunchConfiguration("speed_type"),
                "accel_topic": "accel",
                "accel_type": LaunchConfiguration("accel_type"),
                "use_sim_time": LaunchConfiguration("use_sim_time"),
            },
        ],
        remappings=[
            ("speed", LaunchConfiguration("speed")),
            ("accel", LaunchConfiguration("accel")),
        ],
    )
    return LaunchDescription([*args, node])

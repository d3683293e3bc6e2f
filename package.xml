<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ride_comfort_node</name>
  <version>0.1.0</version>
  <description>
    Online ride comfort (ISO 2631-1 weighted RMS a_w, a_v and the transient spatial PSD) of a
    vehicle under non-uniform driving on ISO 8608 random roads, by the pseudo-excitation method
    from a reduced modal FRF table; subscribes to speed (and acceleration) topics.
  </description>
  <maintainer email="ride-comfort@example.org">ride-comfort maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages the node, the player and the launch files use at run time -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- Python libraries with rosdep keys; the others (mcap, rosbags, rerun-sdk, pyNastran,
       sksparse-minimal) have none and come from PyPI: pip install -e . (README, "The node") -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

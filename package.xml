<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sounding_ros</name>
  <version>0.1.0</version>
  <description>Mission planning for sounding rockets: a 6-DoF trajectory simulator with the full recovery phase model, rapid wind compensation and landing dispersion, as a ROS 2 node graph.</description>
  <maintainer email="sounding-ros@users.noreply.github.com">sounding_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- ament_cmake: this package also builds the interfaces package in interfaces/
       (sounding_ros_interfaces) into its prefix; see CMakeLists.txt -->
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>ament_cmake_python</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>service_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- numba, mcap, mcap-ros2-support, rosbags and dask[distributed] have no rosdep keys
       on every platform: pip install them (requirements.txt lists versions). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>

<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>foxglove_msgs</name>
  <version>0.0.0</version>
  <description>Only foxglove_msgs/msg/GeoJSON, for sounding_ros's pip set-up where no foxglove_msgs wheel exists (scripts/bootstrap.py builds it into .venv when no foxglove_msgs is installed). On a full ROS 2 install use the real package instead: apt install ros-jazzy-foxglove-msgs.</description>
  <maintainer email="sounding-ros@users.noreply.github.com">sounding_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>

cmake_minimum_required(VERSION 3.8)
project(foxglove_msgs)

# Only GeoJSON: see package.xml. Not part of the colcon build of sounding_ros (a full
# install uses ros-jazzy-foxglove-msgs); scripts/bootstrap.py builds it into .venv.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME} "msg/GeoJSON.msg")

ament_export_dependencies(rosidl_default_runtime)
ament_package()

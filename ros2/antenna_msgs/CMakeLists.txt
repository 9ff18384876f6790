cmake_minimum_required(VERSION 3.8)
project(antenna_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

# msg/AntennaState.msg is written by antenna-hw (protocol/state.rs); a test keeps it equal to
# the schema of /antenna/state in the logs.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AntennaState.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

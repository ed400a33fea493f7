cmake_minimum_required(VERSION 3.16)
project(taem_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/VehicleState.msg"
  "msg/AlphaCommand.msg"
  "msg/GuidancePlan.msg"
  "msg/GuidanceStatus.msg"
  "msg/FlightSummary.msg"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

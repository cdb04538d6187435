cmake_minimum_required(VERSION 3.16)
project(rocker_bogie_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/WheelVoltages.msg"
  "msg/WheelContact.msg"
  "msg/ContactForces.msg"
  "msg/MotorStates.msg"
  "msg/PlantStatus.msg"
  "msg/SteeringAngles.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

# humps_msgs: the ROS 2 interfaces (messages, service, action) of the humps
# speed-hump comfort study. Interfaces only: no code.
cmake_minimum_required(VERSION 3.22)
project(humps_msgs C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/HumpDesign.msg"
  "msg/RunRequest.msg"
  "msg/RoadExcitation.msg"
  "msg/VehicleResponse.msg"
  "msg/VehicleSeries.msg"
  "msg/DriverResponse.msg"
  "msg/ComfortMetrics.msg"
  "msg/PerSpeedMetrics.msg"
  "msg/RecorderProgress.msg"
  "msg/HumpCrossing.msg"
  "srv/EvaluateDesign.srv"
  "action/OptimiseHump.action"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

cmake_minimum_required(VERSION 3.8)
project(vt_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TaxelArray.msg"
  "msg/BridgeStatus.msg"
  "msg/EpisodeInfo.msg"
  "msg/PolicyChunk.msg"
  "msg/SafetyIntervention.msg"
  "msg/TrialResult.msg"
  "srv/StartEpisode.srv"
  "srv/ScoreTrial.srv"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

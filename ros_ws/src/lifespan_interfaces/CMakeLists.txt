cmake_minimum_required(VERSION 3.8)
project(lifespan_interfaces)

find_package(ament_cmake REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/PointLoad.msg"
  "msg/LoadSample.msg"
  "msg/LoadSamples.msg"
  "srv/EstimateRul.srv"
  "srv/ResetEpisode.srv"
  "srv/StepEpisode.srv"
  "srv/RecordExecution.srv"
  DEPENDENCIES geometry_msgs std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)
# Only tf2_msgs/msg/TFMessage, the type of /tf and /tf_static, for the PyPI ROS
# wheels (the pip build: ../cmake/ros_wheels.cmake).

if(NPC_GA_PIP_BUILD)
  include("${CMAKE_CURRENT_SOURCE_DIR}/../cmake/ros_wheels.cmake")
  ros_wheels_find_prefix()
endif()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

if(NPC_GA_PIP_BUILD)
  ros_wheels_fix_python_targets(builtin_interfaces std_msgs geometry_msgs)
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

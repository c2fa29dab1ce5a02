cmake_minimum_required(VERSION 3.16)
project(npc_ga_msgs)

if(NPC_GA_PIP_BUILD)
  include("${CMAKE_CURRENT_SOURCE_DIR}/cmake/ros_wheels.cmake")
  ros_wheels_find_prefix()
endif()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)

if(NPC_GA_PIP_BUILD)
  ros_wheels_fix_python_targets(builtin_interfaces)
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/RunDescription.msg"
  "msg/Genome.msg"
  "msg/Evaluation.msg"
  "msg/GenerationSummary.msg"
  "msg/WorkerStatus.msg"
  "msg/GenomeRef.msg"
  "msg/GenomeBatch.msg"
  "msg/EvaluationBatch.msg"
  "msg/AuditFinding.msg"
  "msg/ParentPool.msg"
  "msg/RecipeBatch.msg"
  "msg/PoolRequest.msg"
  "msg/Validation.msg"
  DEPENDENCIES builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

cmake_minimum_required(VERSION 3.16)
project(npc_ga_msgs)

if(NPC_GA_PIP_BUILD)
  # Built as a Python wheel against the PyPI ROS wheels: their CMake configs live
  # under the prefix of the Python environment that builds us, which is not on
  # any search path, and ament finds packages through AMENT_PREFIX_PATH.
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import pathlib, ament_package; print(pathlib.Path(ament_package.__file__).resolve().parents[4])"
    OUTPUT_VARIABLE ROS_WHEELS_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
  set(ENV{AMENT_PREFIX_PATH} "${ROS_WHEELS_PREFIX}")
  list(PREPEND CMAKE_PREFIX_PATH "${ROS_WHEELS_PREFIX}")
  message(STATUS "npc_ga_msgs: ROS wheels prefix ${ROS_WHEELS_PREFIX}")
endif()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)

if(NPC_GA_PIP_BUILD)
  # The PyPI ROS wheels were built in a manylinux image, and their exported
  # *__rosidl_generator_py targets name that image's Python include directory.
  # Point them at the interpreter that builds this wheel instead.
  foreach(dep builtin_interfaces)
    set(target "${dep}::${dep}__rosidl_generator_py")
    if(TARGET ${target})
      set_target_properties(${target} PROPERTIES
        INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endforeach()
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/RunDescription.msg"
  "msg/Genome.msg"
  "msg/Evaluation.msg"
  "msg/GenerationSummary.msg"
  "msg/WorkerStatus.msg"
  "msg/GenomeBatch.msg"
  "msg/EvaluationBatch.msg"
  DEPENDENCIES builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

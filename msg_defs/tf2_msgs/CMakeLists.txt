cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)
# Only tf2_msgs/msg/TFMessage, the type of /tf and /tf_static, for the PyPI ROS
# wheels (see ../CMakeLists.txt for why the pip build looks like this).

if(NPC_GA_PIP_BUILD)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import pathlib, ament_package; print(pathlib.Path(ament_package.__file__).resolve().parents[4])"
    OUTPUT_VARIABLE ROS_WHEELS_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
  set(ENV{AMENT_PREFIX_PATH} "${ROS_WHEELS_PREFIX}")
  list(PREPEND CMAKE_PREFIX_PATH "${ROS_WHEELS_PREFIX}")
endif()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

if(NPC_GA_PIP_BUILD)
  foreach(dep builtin_interfaces std_msgs geometry_msgs)
    set(target "${dep}::${dep}__rosidl_generator_py")
    if(TARGET ${target})
      set_target_properties(${target} PROPERTIES
        INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endforeach()
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

# Building an interface package against the PyPI ROS 2 wheels instead of a ROS
# install (NPC_GA_PIP_BUILD, set by pyproject.toml). Shared by npc_ga_msgs and
# the vendored tf2_msgs.

# Before find_package(ament_cmake): the wheels' CMake configs live under the
# prefix of the Python environment that builds us, which is not on any search
# path, and ament finds packages through AMENT_PREFIX_PATH.
macro(ros_wheels_find_prefix)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import pathlib, ament_package; print(pathlib.Path(ament_package.__file__).resolve().parents[4])"
    OUTPUT_VARIABLE ROS_WHEELS_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
  set(ENV{AMENT_PREFIX_PATH} "${ROS_WHEELS_PREFIX}")
  list(PREPEND CMAKE_PREFIX_PATH "${ROS_WHEELS_PREFIX}")
  message(STATUS "${PROJECT_NAME}: ROS wheels prefix ${ROS_WHEELS_PREFIX}")
endmacro()

# After the find_package calls: the wheels were built in a manylinux image, and
# their exported *__rosidl_generator_py targets name that image's Python include
# directory. Point them at the interpreter that builds this wheel instead.
macro(ros_wheels_fix_python_targets)
  foreach(dep ${ARGN})
    set(target "${dep}::${dep}__rosidl_generator_py")
    if(TARGET ${target})
      set_target_properties(${target} PROPERTIES
        INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endforeach()
endmacro()

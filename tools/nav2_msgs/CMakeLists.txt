# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0
#
# nav2_msgs with NavigateToPose only, built from the rosidl generator wheels where no Nav2 is
# installed, for the tests of the planner's action path (`make nav2-msgs` installs it into the
# venv). On a real Jazzy install with Nav2 the real nav2_msgs is used instead.
cmake_minimum_required(VERSION 3.8)
project(nav2_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(action_msgs REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
# The message wheels' exported Python targets name the include folder of the machine that built
# them: point every one at this interpreter's.
foreach(dep geometry_msgs std_msgs builtin_interfaces action_msgs unique_identifier_msgs
    service_msgs)
  if(TARGET ${dep}::${dep}__rosidl_generator_py)
    set_target_properties(${dep}::${dep}__rosidl_generator_py PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS}")
  endif()
endforeach()
rosidl_generate_interfaces(${PROJECT_NAME} "action/NavigateToPose.action"
  DEPENDENCIES geometry_msgs builtin_interfaces action_msgs)
ament_package()

cmake_minimum_required(VERSION 3.16)
project(taspl_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Correction.msg"
  "msg/TaskState.msg"
  "msg/StepCommand.msg"
  "msg/LearnerStatus.msg"
  "srv/SetMode.srv"
  "srv/SetVariant.srv"
  "srv/ResetEpisode.srv"
  "srv/ModelIO.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

# The ROS 2 wheels on PyPI export their *__rosidl_generator_py targets with the
# wheel builder's include paths (/opt/python/cp311-cp311/...), which do not
# exist on a user's machine. After the generators have imported every
# dependency, point such targets at this interpreter's headers instead. Only
# targets whose exported path is missing are touched, so a system ROS 2 install
# builds exactly as upstream.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _imported)
  if(_target MATCHES "__rosidl_generator_py$")
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    foreach(_dir IN LISTS _dirs)
      if(_dir AND NOT _dir MATCHES "^\\$<" AND NOT EXISTS "${_dir}")
        set_target_properties(${_target} PROPERTIES
          INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
        break()
      endif()
    endforeach()
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()

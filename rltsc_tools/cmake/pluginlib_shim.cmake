# Debian builds pluginlib (which rosbag_storage depends on) from its ROS 2
# sources: its CMake config is ament's and cannot be configured inside a
# catkin build. This answers find_package(pluginlib) for rosbag_storage's
# config with what a C++ user of rosbag needs: pluginlib's headers (ROS 2's
# nested layout, with those of class_loader, rcpputils, rcutils and
# ament_index_cpp) and their libraries. Include it before
# find_package(catkin ... COMPONENTS rosbag_storage ...).
if(pluginlib_FOUND)
  return()
endif()
set(pluginlib_INCLUDE_DIRS "")
foreach(dep pluginlib class_loader rcpputils rcutils ament_index_cpp)
  find_path(rltsc_${dep}_include ${dep} PATHS /usr/include/${dep} NO_DEFAULT_PATH REQUIRED)
  list(APPEND pluginlib_INCLUDE_DIRS ${rltsc_${dep}_include})
endforeach()
set(pluginlib_LIBRARIES "")
foreach(lib class_loader rcpputils rcutils ament_index_cpp tinyxml2)
  find_library(rltsc_${lib}_library ${lib} REQUIRED)
  list(APPEND pluginlib_LIBRARIES ${rltsc_${lib}_library})
endforeach()
# pluginlibConfig.cmake returns at once (keeping pluginlib_FOUND) when it
# believes itself included already.
set(_pluginlib_CONFIG_INCLUDED TRUE)
set(pluginlib_FOUND TRUE)

cmake_minimum_required(VERSION 3.16)
project(rltsc_tools)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(catkin REQUIRED COMPONENTS roscpp sensor_msgs tf2_msgs rltsc_msgs)
# rltsc_agent_core's imported dependencies must be found in every directory
# that links it.
find_package(Torch REQUIRED)
find_package(yaml-cpp REQUIRED)
catkin_package(CATKIN_DEPENDS roscpp sensor_msgs tf2_msgs rltsc_msgs rltsc_sim)
# Debian's rosbag CMake config drags in ROS 2's pluginlib (ament), which a
# catkin build cannot configure; the library and headers are used directly.
find_library(ROSBAG_STORAGE_LIBRARY rosbag_storage REQUIRED)
find_path(ROSBAG_INCLUDE_DIR rosbag/bag.h REQUIRED)
# rosbag/bag.h holds a pluginlib::ClassLoader; Debian builds pluginlib from
# its ROS 2 sources, installed in ROS 2's nested layout with rcpputils and
# rcutils and ament_index_cpp underneath: their headers and libraries are
# needed as well.
set(rosbag_INCLUDE_DIRS ${ROSBAG_INCLUDE_DIR})
foreach(dep pluginlib class_loader rcpputils rcutils ament_index_cpp)
  find_path(${dep}_NESTED_INCLUDE ${dep} PATHS /usr/include/${dep} NO_DEFAULT_PATH REQUIRED)
  list(APPEND rosbag_INCLUDE_DIRS ${${dep}_NESTED_INCLUDE})
endforeach()
foreach(lib class_loader rcpputils rcutils ament_index_cpp tinyxml2)
  find_library(${lib}_LIBRARY ${lib} REQUIRED)
  list(APPEND ROSBAG_STORAGE_LIBRARY ${${lib}_LIBRARY})
endforeach()
set(rosbag_LIBRARIES ${ROSBAG_STORAGE_LIBRARY})

# rltsc_sim_ros (conversions, simulator core) and rltsc_agent_core are
# targets of this same catkin build.
add_library(rltsc_recording src/recording.cpp)
target_include_directories(rltsc_recording PUBLIC include ${catkin_INCLUDE_DIRS} ${rosbag_INCLUDE_DIRS})
target_link_libraries(rltsc_recording PUBLIC ${rosbag_LIBRARIES} ${catkin_LIBRARIES})
add_dependencies(rltsc_recording ${catkin_EXPORTED_TARGETS})

add_executable(rltsc_recorder src/recorder_node.cpp)
target_include_directories(rltsc_recorder PRIVATE ${catkin_INCLUDE_DIRS} ${rosbag_INCLUDE_DIRS})
target_link_libraries(rltsc_recorder PRIVATE rltsc_sim_ros ${rosbag_LIBRARIES} ${catkin_LIBRARIES})
target_compile_options(rltsc_recorder PRIVATE -Wall -Wextra)
add_dependencies(rltsc_recorder ${catkin_EXPORTED_TARGETS})

add_executable(rltsc_resim src/resim.cpp)
target_link_libraries(rltsc_resim PRIVATE rltsc_recording rltsc_sim_ros)
target_compile_options(rltsc_resim PRIVATE -Wall -Wextra)
add_dependencies(rltsc_resim ${catkin_EXPORTED_TARGETS})

add_executable(rltsc_offline_eval src/offline_eval.cpp)
target_link_libraries(rltsc_offline_eval PRIVATE rltsc_recording rltsc_agent_core rltsc_sim_ros)
target_compile_options(rltsc_offline_eval PRIVATE -Wall -Wextra)


if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  add_rostest(test/record.test DEPENDENCIES rltsc_recorder rltsc_resim rltsc_sim_node rltsc_scripted_policy)
  add_rostest(test/plot.test)
  add_rostest(test/offline_eval.test DEPENDENCIES rltsc_offline_eval rltsc_recorder rltsc_sim_node rltsc_agent_node rltsc_train)
endif()

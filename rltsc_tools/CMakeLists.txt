cmake_minimum_required(VERSION 3.16)
project(rltsc_tools)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# rosbag_storage the catkin way; its pluginlib dependency needs the shim
# first (cmake/pluginlib_shim.cmake says why).
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/pluginlib_shim.cmake)
set(rltsc_tools_deps roscpp sensor_msgs std_msgs diagnostic_msgs tf2_msgs rosbag_storage rltsc_msgs rltsc_sim rltsc_agent)
find_package(catkin REQUIRED COMPONENTS ${rltsc_tools_deps})
# rltsc_agent_core's imported dependencies must be found in every directory
# that links it.
find_package(Torch REQUIRED)
find_package(yaml-cpp REQUIRED)
catkin_package(INCLUDE_DIRS include LIBRARIES rltsc_recording CATKIN_DEPENDS ${rltsc_tools_deps})

# rltsc_sim_ros (conversions, simulator core) and rltsc_agent_core: targets
# of this same build in a merged workspace, imported from the packages'
# configs in an isolated one.
add_library(rltsc_recording src/recording.cpp src/resimulation.cpp)
target_include_directories(rltsc_recording PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(rltsc_recording PUBLIC rltsc_sim_ros ${catkin_LIBRARIES})
add_dependencies(rltsc_recording ${catkin_EXPORTED_TARGETS})

add_executable(rltsc_recorder src/recorder_node.cpp)
target_include_directories(rltsc_recorder PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(rltsc_recorder PRIVATE rltsc_sim_ros ${catkin_LIBRARIES})
target_compile_options(rltsc_recorder PRIVATE -Wall -Wextra)
add_dependencies(rltsc_recorder ${catkin_EXPORTED_TARGETS})

add_executable(rltsc_resim src/resim.cpp)
target_link_libraries(rltsc_resim PRIVATE rltsc_recording rltsc_sim_ros)
target_compile_options(rltsc_resim PRIVATE -Wall -Wextra)
add_dependencies(rltsc_resim ${catkin_EXPORTED_TARGETS})

add_executable(rltsc_offline_eval src/offline_eval.cpp)
target_link_libraries(rltsc_offline_eval PRIVATE rltsc_recording rltsc_agent_core rltsc_sim_ros)
target_compile_options(rltsc_offline_eval PRIVATE -Wall -Wextra)


catkin_install_python(PROGRAMS scripts/rltsc_plot scripts/rltsc_sweep DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS rltsc_recording LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(TARGETS rltsc_recorder rltsc_resim rltsc_offline_eval RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/ DESTINATION ${CATKIN_GLOBAL_INCLUDE_DESTINATION})
# The published scores rltsc_plot and rltsc_sweep compare against.
install(FILES ../docs/reference/dmc-published-scores.csv ../docs/reference/dmc-ablation-500k.csv
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/reference)
install(DIRECTORY cmake DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  # The other packages' nodes are targets here in a merged build only.
  rltsc_targets_here(sim_nodes rltsc_sim_node rltsc_scripted_policy)
  rltsc_targets_here(trainer rltsc_train)
  rltsc_targets_here(session_nodes rltsc_sim_node rltsc_agent_node rltsc_train)
  add_rostest(test/record.test DEPENDENCIES rltsc_recorder rltsc_resim ${sim_nodes})
  add_rostest(test/record_task_file.test DEPENDENCIES rltsc_recorder rltsc_resim ${sim_nodes})
  add_rostest(test/record_randomized.test DEPENDENCIES rltsc_recorder rltsc_resim ${sim_nodes})
  add_rostest(test/plot.test)
  add_rostest(test/ci_count.test)
  add_rostest(test/docs.test DEPENDENCIES ${trainer})
  add_rostest(test/sweep.test DEPENDENCIES ${trainer})
  add_rostest(test/evidence.test DEPENDENCIES ${trainer})
  add_rostest(test/sweep_slurm.test DEPENDENCIES ${trainer})
  add_rostest(test/offline_eval.test DEPENDENCIES rltsc_offline_eval rltsc_recorder ${session_nodes})
endif()

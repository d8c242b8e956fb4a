cmake_minimum_required(VERSION 3.16)
project(rltsc_sim)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(rltsc_sim_ros_deps roscpp std_msgs std_srvs sensor_msgs geometry_msgs rosgraph_msgs tf2_ros tf2_msgs
  diagnostic_updater rltsc_msgs)
find_package(catkin REQUIRED COMPONENTS ${rltsc_sim_ros_deps})
# The rltsc_env Python client (python/rltsc_env, setup.py).
catkin_python_setup()

# The ROS-free core (library, rollout tool) first: it finds MuJoCo, libpng
# and the GL backend, which the package exports with it (DEPENDS; and the
# imported targets of cmake/rltsc_sim-extras.cmake.in for isolated builds).
add_subdirectory(core)
set(RLTSC_SIM_GL_LIBRARY ${${rltsc_sim_gl}_LIBRARIES})
catkin_package(
  INCLUDE_DIRS include core/include
  LIBRARIES rltsc_sim_ros rltsc_sim_core
  CATKIN_DEPENDS ${rltsc_sim_ros_deps}
  DEPENDS ${RLTSC_SIM_CORE_DEPENDS}
  CFG_EXTRAS rltsc_sim-extras.cmake)

# The core's outputs go where catkin looks for them.
set_target_properties(rltsc_sim_core PROPERTIES
  ARCHIVE_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_LIB_DESTINATION})
set_target_properties(rltsc_rollout rltsc_task PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})

add_library(rltsc_sim_ros src/ros_conversions.cpp src/sim_server.cpp)
target_include_directories(rltsc_sim_ros PUBLIC include ${catkin_INCLUDE_DIRS})
target_link_libraries(rltsc_sim_ros PUBLIC rltsc_sim_core ${catkin_LIBRARIES})
target_compile_options(rltsc_sim_ros PRIVATE -Wall -Wextra)
add_dependencies(rltsc_sim_ros ${catkin_EXPORTED_TARGETS})

add_executable(rltsc_sim_node src/sim_node.cpp)
target_link_libraries(rltsc_sim_node PRIVATE rltsc_sim_ros)
target_compile_options(rltsc_sim_node PRIVATE -Wall -Wextra)

add_executable(rltsc_scripted_policy src/scripted_policy_node.cpp)
target_link_libraries(rltsc_scripted_policy PRIVATE ${catkin_LIBRARIES})
target_include_directories(rltsc_scripted_policy PRIVATE ${catkin_INCLUDE_DIRS})
add_dependencies(rltsc_scripted_policy ${catkin_EXPORTED_TARGETS})
target_compile_options(rltsc_scripted_policy PRIVATE -Wall -Wextra)

catkin_install_python(PROGRAMS scripts/rltsc_env_example DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

add_executable(rltsc_sim_bench bench/sim_bench.cpp)
target_link_libraries(rltsc_sim_bench PRIVATE rltsc_sim_ros)
target_compile_options(rltsc_sim_bench PRIVATE -Wall -Wextra)

# The models at run time: share/rltsc_sim/mjcf beside the executables
# (rltsc_sim::find_share_dir), a link to the sources in the devel space.
file(MAKE_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION})
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/mjcf ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION}/mjcf
  SYMBOLIC)

install(TARGETS rltsc_sim_core rltsc_sim_ros
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(TARGETS rltsc_sim_node rltsc_scripted_policy rltsc_rollout rltsc_task rltsc_sim_bench
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/ core/include/ DESTINATION ${CATKIN_GLOBAL_INCLUDE_DESTINATION})
install(DIRECTORY mjcf DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  catkin_add_gtest(rltsc_sim_core_test ${RLTSC_SIM_CORE_TEST_SOURCES})
  target_link_libraries(rltsc_sim_core_test rltsc_sim_core ${GTEST_MAIN_LIBRARIES})
  target_compile_definitions(rltsc_sim_core_test PRIVATE RLTSC_SOURCE_DIR="${RLTSC_SOURCE_DIR}")
  catkin_add_gtest(rltsc_sim_ros_conversions_test test/test_ros_conversions.cpp test/test_bounded_deserialize.cpp
    test/test_sim_server.cpp)
  target_link_libraries(rltsc_sim_ros_conversions_test rltsc_sim_ros ${GTEST_MAIN_LIBRARIES})

  # Node tests: a gtest client against a launched rltsc_sim_node.
  add_rostest_gtest(rltsc_sim_node_client_test test/sim_node.test test/sim_node_client_test.cpp)
  target_link_libraries(rltsc_sim_node_client_test rltsc_sim_ros)
  target_compile_definitions(rltsc_sim_node_client_test PRIVATE RLTSC_SOURCE_DIR="${RLTSC_SOURCE_DIR}")
  add_dependencies(rltsc_sim_node_client_test rltsc_sim_node)
  add_rostest(test/sim_node_bad_task.test DEPENDENCIES rltsc_sim_node_client_test)
  add_executable(rltsc_sim_command_publisher test/command_publisher.cpp)
  target_link_libraries(rltsc_sim_command_publisher ${catkin_LIBRARIES})
  add_rostest(test/sim_node_hz.test DEPENDENCIES rltsc_sim_node rltsc_sim_command_publisher)
  # The rltsc_env client: episodes, errors, state round trips, free running.
  add_rostest(test/python_client.test DEPENDENCIES rltsc_sim_node)
  add_rostest(test/free_run.test DEPENDENCIES rltsc_sim_node)
  add_rostest(test/bad_input.test DEPENDENCIES rltsc_sim_node)
endif()

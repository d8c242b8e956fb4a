cmake_minimum_required(VERSION 3.16)
project(rltsc_agent)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(catkin REQUIRED)
# Here, not only in core/: imported targets are visible to this directory's
# test targets only if found at this level.
find_package(Torch REQUIRED)
find_package(yaml-cpp REQUIRED)
catkin_package(INCLUDE_DIRS core/include LIBRARIES rltsc_agent_core)

# rltsc_sim_core comes from the rltsc_sim package's source tree (same build).
add_subdirectory(core)
set_target_properties(rltsc_agent_core PROPERTIES
  ARCHIVE_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_LIB_DESTINATION})
set_target_properties(rltsc_train rltsc_learner_bench PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(rltsc_agent_core_test ${RLTSC_AGENT_CORE_TEST_SOURCES})
  target_link_libraries(rltsc_agent_core_test rltsc_agent_core ${GTEST_MAIN_LIBRARIES})
endif()

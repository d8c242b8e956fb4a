cmake_minimum_required(VERSION 3.16)
project(rltsc_example_tasks)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# rltsc_sim gives the rltsc_sim_core target (headers, MuJoCo): a task class
# needs nothing of ROS.
find_package(catkin REQUIRED COMPONENTS rltsc_sim)
catkin_package()

# The plugin: one shared library, any number of RLTSC_TASK_PLUGIN classes.
add_library(rltsc_example_tasks SHARED src/cartpole_energy.cpp)
target_link_libraries(rltsc_example_tasks PRIVATE rltsc_sim_core)
target_compile_options(rltsc_example_tasks PRIVATE -Wall -Wextra)
set_target_properties(rltsc_example_tasks PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_GLOBAL_LIB_DESTINATION})

install(TARGETS rltsc_example_tasks LIBRARY DESTINATION ${CATKIN_GLOBAL_LIB_DESTINATION})
install(DIRECTORY test/ DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/task_files FILES_MATCHING PATTERN "*.yaml")

if(CATKIN_ENABLE_TESTING)
  # Loads the library through a task file, as rltsc_train would.
  catkin_add_gtest(rltsc_example_tasks_test test/test_plugin.cpp)
  target_link_libraries(rltsc_example_tasks_test rltsc_sim_core ${GTEST_MAIN_LIBRARIES})
  target_compile_definitions(rltsc_example_tasks_test PRIVATE
    TASK_FILE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/test")
  add_dependencies(rltsc_example_tasks_test rltsc_example_tasks)
endif()

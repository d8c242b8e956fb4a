# libFuzzer targets (clang): the simulator's requests, MJCF models, bags,
# checkpoints and settings, each through the code the nodes and tools run.
# The simulator and learner cores and the ROS-side sources they need are
# compiled here again with coverage, ASan and UBSan; the libraries beneath
# them (MuJoCo, libtorch, rosbag_storage, yaml-cpp) are Debian's, as used.
# tools/fuzz.sh configures, builds and runs this; the message headers come
# from the catkin build (RLTSC_MSGS_INCLUDE_DIR).
cmake_minimum_required(VERSION 3.16)
project(rltsc_fuzz LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "libFuzzer needs clang: configure with CC=clang CXX=clang++ (tools/fuzz.sh does)")
endif()
set(RLTSC_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/..)
set(RLTSC_MSGS_INCLUDE_DIR ${RLTSC_ROOT}/build/devel/include CACHE PATH
  "rltsc_msgs' generated headers (the catkin build's devel/include)")
if(NOT EXISTS ${RLTSC_MSGS_INCLUDE_DIR}/rltsc_msgs/Step.h)
  message(FATAL_ERROR "no rltsc_msgs headers in ${RLTSC_MSGS_INCLUDE_DIR}: build the workspace first (./rltsc.sh build)")
endif()

# Everything compiled from here on is instrumented; only the targets link libFuzzer.
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                    -fno-omit-frame-pointer -g -O1)
add_link_options(-fsanitize=address,undefined)

add_subdirectory(${RLTSC_ROOT}/rltsc_agent/core agent_core)  # with the simulator core
# rltsc_agent_core's imported dependencies, found in every directory that links it.
find_package(Torch REQUIRED)
find_package(yaml-cpp REQUIRED)

include(${RLTSC_ROOT}/rltsc_tools/cmake/pluginlib_shim.cmake)
find_package(catkin REQUIRED COMPONENTS roscpp_serialization rosconsole rosbag_storage sensor_msgs
  geometry_msgs std_msgs)

add_library(rltsc_fuzz_ros STATIC
  ${RLTSC_ROOT}/rltsc_sim/src/ros_conversions.cpp
  ${RLTSC_ROOT}/rltsc_sim/src/sim_server.cpp
  ${RLTSC_ROOT}/rltsc_tools/src/recording.cpp
  ${RLTSC_ROOT}/rltsc_tools/src/resimulation.cpp)
target_include_directories(rltsc_fuzz_ros PUBLIC
  ${RLTSC_ROOT}/rltsc_sim/include ${RLTSC_ROOT}/rltsc_tools/include ${RLTSC_MSGS_INCLUDE_DIR}
  ${catkin_INCLUDE_DIRS})
target_link_libraries(rltsc_fuzz_ros PUBLIC rltsc_sim_core ${catkin_LIBRARIES})

function(rltsc_fuzz_target name)
  add_executable(${name} targets/${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()
rltsc_fuzz_target(fuzz_sim_requests rltsc_fuzz_ros)
rltsc_fuzz_target(fuzz_mjcf rltsc_sim_core rltsc_fuzz_ros)
rltsc_fuzz_target(fuzz_bag rltsc_fuzz_ros)
rltsc_fuzz_target(fuzz_checkpoint rltsc_agent_core rltsc_fuzz_ros)
rltsc_fuzz_target(fuzz_config rltsc_agent_core rltsc_fuzz_ros)
rltsc_fuzz_target(fuzz_task_file rltsc_sim_core rltsc_fuzz_ros)
target_compile_definitions(fuzz_task_file PRIVATE RLTSC_SOURCE_DIR="${RLTSC_ROOT}")

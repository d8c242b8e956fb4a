# The ROS-free learner: replay buffer, augmentation, networks, TSC-SAC,
# checkpoints and the in-process trainer. Builds standalone
# (cmake -S rltsc_agent/core, with rltsc_sim/core beside it) or in catkin.
cmake_minimum_required(VERSION 3.16)
project(rltsc_agent_core LANGUAGES C CXX)

if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
endif()
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Torch REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/torch_cxx_standard.cmake)
rltsc_torch_cxx_standard(rltsc_torch_cxx ${TORCH_INCLUDE_DIRS})
find_package(yaml-cpp REQUIRED)
# ATen's at::parallel_for is inline: without OpenMP at compile time it runs
# its loop on one thread, whatever torch::set_num_threads says. GCC's
# OpenMP is libgomp, the runtime libtorch itself runs on; another compiler's
# (clang's libomp: the fuzz build) would start a second pool of threads.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  find_package(OpenMP)
endif()
# oneDNN's own API, for the encoders' fused convolutions (src/fused_conv.cpp):
# only where it is the oneDNN libtorch itself runs on, a library beside
# libtorch_cpu (Debian's libdnnl-dev and libtorch-dev). A PyTorch wheel's
# libtorch carries its own oneDNN inside; there the encoders keep torch's ops.
find_library(rltsc_torch_cpu_for_dnnl torch_cpu PATHS ${TORCH_INSTALL_PREFIX}/lib)
find_path(RLTSC_DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.hpp)
find_library(RLTSC_DNNL_LIBRARY dnnl)
set(rltsc_with_dnnl OFF)
if(RLTSC_DNNL_INCLUDE_DIR AND RLTSC_DNNL_LIBRARY AND rltsc_torch_cpu_for_dnnl)
  get_filename_component(rltsc_dnnl_dir ${RLTSC_DNNL_LIBRARY} DIRECTORY)
  get_filename_component(rltsc_torch_dir ${rltsc_torch_cpu_for_dnnl} DIRECTORY)
  if(rltsc_dnnl_dir STREQUAL rltsc_torch_dir)
    set(rltsc_with_dnnl ON)
  endif()
endif()
if(NOT TARGET rltsc_sim_core)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../../rltsc_sim/core ${CMAKE_CURRENT_BINARY_DIR}/rltsc_sim_core)
endif()

add_library(rltsc_agent_core STATIC
  src/config.cpp
  src/replay_buffer.cpp
  src/augmentation.cpp
  src/networks.cpp
  src/learner.cpp
  src/optimizer.cpp
  src/environment_source.cpp
  src/evaluation.cpp
  src/run_log.cpp
  src/checkpoint.cpp
  src/offline_evaluation.cpp
  src/deployment.cpp
  src/trainer.cpp
  src/trainer_checkpoint.cpp
  src/fused_conv.cpp
  src/conv_weight_grad.cpp
  src/update_sections.cpp
  src/peer_check.cpp
)
set_target_properties(rltsc_agent_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Adam's per-element sqrt vectorises only where it need not set errno (its argument is never negative).
set_source_files_properties(src/optimizer.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
target_include_directories(rltsc_agent_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# PUBLIC: whatever includes the core's headers includes libtorch's too.
target_compile_features(rltsc_agent_core PUBLIC cxx_std_${rltsc_torch_cxx})
target_compile_options(rltsc_agent_core PRIVATE -Wall -Wextra)
# The config folder is found at run time like the models (find_share_dir).
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/rltsc_agent)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/../../config ${CMAKE_BINARY_DIR}/share/rltsc_agent/config SYMBOLIC)
target_link_libraries(rltsc_agent_core PUBLIC rltsc_sim_core ${TORCH_LIBRARIES} yaml-cpp ${CMAKE_DL_LIBS})
if(rltsc_with_dnnl)
  target_compile_definitions(rltsc_agent_core PRIVATE RLTSC_HAVE_DNNL)
  target_include_directories(rltsc_agent_core PRIVATE ${RLTSC_DNNL_INCLUDE_DIR})
  target_link_libraries(rltsc_agent_core PUBLIC ${RLTSC_DNNL_LIBRARY})
else()
  message(STATUS "rltsc_agent_core without oneDNN's headers beside this libtorch: the encoders' ReLU and "
                 "sums stay torch's own ops (fused_conv=auto resolves to false)")
endif()
if(OpenMP_CXX_FOUND)
  target_link_libraries(rltsc_agent_core PUBLIC OpenMP::OpenMP_CXX)
else()
  message(STATUS "rltsc_agent_core without OpenMP (${CMAKE_CXX_COMPILER_ID}): its own loops (the "
                 "augmentation's shift kernel, the fc weight reorder) run on one thread")
endif()

# For the catkin package: what a package linking the built core needs
# besides rltsc_sim_core, as files, in the form catkin_package(DEPENDS)
# exports.
get_directory_property(rltsc_agent_core_has_parent PARENT_DIRECTORY)
if(rltsc_agent_core_has_parent)
  set(Torch_INCLUDE_DIRS ${TORCH_INCLUDE_DIRS})
  set(Torch_LIBRARIES "")
  foreach(lib torch torch_cpu c10)
    find_library(rltsc_${lib}_library ${lib} PATHS ${TORCH_INSTALL_PREFIX}/lib REQUIRED)
    list(APPEND Torch_LIBRARIES ${rltsc_${lib}_library})
  endforeach()
  if(OpenMP_CXX_FOUND)
    list(APPEND Torch_LIBRARIES ${OpenMP_CXX_LIBRARIES})  # the core's own parallel loops
  endif()
  if(rltsc_with_dnnl)
    list(APPEND Torch_LIBRARIES ${RLTSC_DNNL_LIBRARY})  # the fused convolutions
  endif()
  get_target_property(yaml-cpp_LIBRARIES yaml-cpp LOCATION)
  set(yaml-cpp_INCLUDE_DIRS ${YAML_CPP_INCLUDE_DIR})
  set(RLTSC_AGENT_CORE_DEPENDS Torch yaml-cpp PARENT_SCOPE)
  # What the package's config links the imported core with besides those:
  # oneDNN for the fused convolutions, OpenMP's runtime for the core's own
  # parallel loops (a static library's users link what its objects call).
  set(rltsc_extra_links "")
  if(rltsc_with_dnnl)
    list(APPEND rltsc_extra_links ${RLTSC_DNNL_LIBRARY})
  endif()
  if(OpenMP_CXX_FOUND)
    list(APPEND rltsc_extra_links ${OpenMP_CXX_LIBRARIES})
  endif()
  set(RLTSC_AGENT_CORE_EXTRA_LINKS "${rltsc_extra_links}" PARENT_SCOPE)
  set(RLTSC_AGENT_CORE_CXX_STANDARD ${rltsc_torch_cxx} PARENT_SCOPE)
  foreach(dep Torch yaml-cpp)
    set(${dep}_INCLUDE_DIRS "${${dep}_INCLUDE_DIRS}" PARENT_SCOPE)
    set(${dep}_LIBRARIES "${${dep}_LIBRARIES}" PARENT_SCOPE)
  endforeach()
endif()

add_executable(rltsc_train tools/train.cpp)
target_link_libraries(rltsc_train PRIVATE rltsc_agent_core)

add_executable(rltsc_play tools/play.cpp)
target_link_libraries(rltsc_play PRIVATE rltsc_agent_core)

add_executable(rltsc_peer_dump tools/peer_dump.cpp)
target_link_libraries(rltsc_peer_dump PRIVATE rltsc_agent_core)

add_executable(rltsc_precision_check tools/precision_check.cpp)
target_link_libraries(rltsc_precision_check PRIVATE rltsc_agent_core)

add_executable(rltsc_learner_bench bench/learner_bench.cpp)
target_link_libraries(rltsc_learner_bench PRIVATE rltsc_agent_core)

add_executable(rltsc_checkpoint_bench bench/checkpoint_bench.cpp)
target_link_libraries(rltsc_checkpoint_bench PRIVATE rltsc_agent_core)

set(RLTSC_AGENT_CORE_TEST_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_config.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_replay_buffer.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_augmentation.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_networks.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_conv_weight_grad.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_learner.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_optimizer.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_trainer.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_checkpoint.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_offline_evaluation.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_deployment.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_peer_check.cpp)
# Checked-in files the tests read (a checkpoint of an earlier version).
set(RLTSC_AGENT_CORE_TEST_DEFINITIONS RLTSC_AGENT_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/test/data")
if(rltsc_agent_core_has_parent)
  set(RLTSC_AGENT_CORE_TEST_SOURCES ${RLTSC_AGENT_CORE_TEST_SOURCES} PARENT_SCOPE)
  set(RLTSC_AGENT_CORE_TEST_DEFINITIONS ${RLTSC_AGENT_CORE_TEST_DEFINITIONS} PARENT_SCOPE)
endif()
option(RLTSC_AGENT_CORE_TESTS "Build the learner unit tests with plain CTest" OFF)
if(RLTSC_AGENT_CORE_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_executable(rltsc_agent_core_test ${RLTSC_AGENT_CORE_TEST_SOURCES})
  target_link_libraries(rltsc_agent_core_test PRIVATE rltsc_agent_core GTest::gtest_main)
  target_compile_definitions(rltsc_agent_core_test PRIVATE ${RLTSC_AGENT_CORE_TEST_DEFINITIONS})
  add_test(NAME rltsc_agent_core_test COMMAND rltsc_agent_core_test)
endif()

# The ROS-free simulator core: tasks, physics, rendering, environment.
# Builds standalone (cmake -S rltsc_sim/core) or inside the catkin package.
cmake_minimum_required(VERSION 3.16)
project(rltsc_sim_core LANGUAGES C CXX)

if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
endif()
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(mujoco REQUIRED)
find_package(PNG REQUIRED)
find_package(yaml-cpp REQUIRED)  # task files
# One GL backend per build: libEGL and libOSMesa in one process make
# MuJoCo's GL loader pick EGL's entry points and fail under OSMesa.
set(RLTSC_SIM_RENDER "auto" CACHE STRING
  "Render backend: osmesa, egl, or auto (egl where an NVIDIA driver is loaded)")
find_library(EGL_LIBRARY EGL)
find_path(EGL_INCLUDE_DIR EGL/egl.h)
set(rltsc_sim_render_backend ${RLTSC_SIM_RENDER})
if(rltsc_sim_render_backend STREQUAL "auto")
  if(EXISTS /proc/driver/nvidia/version AND EGL_LIBRARY AND EGL_INCLUDE_DIR)
    set(rltsc_sim_render_backend egl)
  else()
    set(rltsc_sim_render_backend osmesa)
  endif()
endif()
message(STATUS "rltsc_sim: render backend ${rltsc_sim_render_backend}")

add_library(rltsc_sim_core STATIC
  src/tolerance.cpp
  src/random.cpp
  src/physics.cpp
  src/renderer.cpp
  src/environment.cpp
  src/png_writer.cpp
  src/share_dir.cpp
  src/tasks/registry.cpp
  src/tasks/cartpole_swingup.cpp
  src/tasks/finger_spin.cpp
  src/tasks/reacher_easy.cpp
  src/tasks/cheetah_run.cpp
  src/tasks/walker_walk.cpp
  src/tasks/ball_in_cup_catch.cpp
  src/task_file/yaml_reader.cpp
  src/task_file/file_task.cpp
  src/task_file/task_file.cpp
  src/randomization/randomization.cpp
  src/randomization/visual_randomizer.cpp
  src/randomization/physics_randomizer.cpp
)
set_target_properties(rltsc_sim_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(rltsc_sim_core
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(rltsc_sim_core PRIVATE -Wall -Wextra)
# The models are found at run time beside the executable (find_share_dir):
# a plain CMake build links them into <build>/share; catkin's devel space
# gets its own link (../CMakeLists.txt) and the install space a copy.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/rltsc_sim)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/../mjcf ${CMAKE_BINARY_DIR}/share/rltsc_sim/mjcf SYMBOLIC)
target_link_libraries(rltsc_sim_core PUBLIC mujoco::mujoco ${CMAKE_DL_LIBS} PRIVATE PNG::PNG yaml-cpp)
if(rltsc_sim_render_backend STREQUAL "egl")
  if(NOT EGL_LIBRARY OR NOT EGL_INCLUDE_DIR)
    message(FATAL_ERROR "RLTSC_SIM_RENDER=egl but libEGL / EGL/egl.h were not found")
  endif()
  target_compile_definitions(rltsc_sim_core PRIVATE RLTSC_SIM_WITH_EGL)
  target_include_directories(rltsc_sim_core PRIVATE ${EGL_INCLUDE_DIR})
  target_link_libraries(rltsc_sim_core PUBLIC ${EGL_LIBRARY})
elseif(rltsc_sim_render_backend STREQUAL "osmesa")
  find_library(OSMESA_LIBRARY OSMesa REQUIRED)
  target_link_libraries(rltsc_sim_core PUBLIC ${OSMESA_LIBRARY})
else()
  message(FATAL_ERROR "RLTSC_SIM_RENDER must be osmesa, egl or auto, not '${RLTSC_SIM_RENDER}'")
endif()

# What a package linking the built core needs besides it, as files, in the
# form catkin_package(DEPENDS) exports: <name>_INCLUDE_DIRS, <name>_LIBRARIES.
get_target_property(mujoco_LIBRARIES mujoco::mujoco LOCATION)
get_target_property(mujoco_INCLUDE_DIRS mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
if(rltsc_sim_render_backend STREQUAL "egl")
  set(rltsc_sim_gl EGL)
  set(EGL_INCLUDE_DIRS ${EGL_INCLUDE_DIR})
  set(EGL_LIBRARIES ${EGL_LIBRARY})
else()
  set(rltsc_sim_gl OSMesa)
  set(OSMesa_INCLUDE_DIRS "")
  set(OSMesa_LIBRARIES ${OSMESA_LIBRARY})
endif()
get_target_property(yaml-cpp_LIBRARIES yaml-cpp LOCATION)
set(yaml-cpp_INCLUDE_DIRS ${YAML_CPP_INCLUDE_DIR})
set(RLTSC_SIM_CORE_DEPENDS mujoco PNG yaml-cpp ${rltsc_sim_gl})
get_directory_property(rltsc_sim_core_has_parent PARENT_DIRECTORY)
if(rltsc_sim_core_has_parent)
  set(RLTSC_SIM_CORE_DEPENDS ${RLTSC_SIM_CORE_DEPENDS} PARENT_SCOPE)
  set(rltsc_sim_gl ${rltsc_sim_gl} PARENT_SCOPE)
  foreach(dep ${RLTSC_SIM_CORE_DEPENDS})
    set(${dep}_INCLUDE_DIRS "${${dep}_INCLUDE_DIRS}" PARENT_SCOPE)
    set(${dep}_LIBRARIES "${${dep}_LIBRARIES}" PARENT_SCOPE)
  endforeach()
endif()

add_executable(rltsc_task tools/task_tool.cpp)
target_link_libraries(rltsc_task PRIVATE rltsc_sim_core)
target_compile_options(rltsc_task PRIVATE -Wall -Wextra)

add_executable(rltsc_rollout tools/rollout.cpp)
target_link_libraries(rltsc_rollout PRIVATE rltsc_sim_core)
target_compile_options(rltsc_rollout PRIVATE -Wall -Wextra)

# The core unit tests; the catkin package registers the same sources with
# catkin_add_gtest instead, so they run under `catkin_make run_tests`.
set(RLTSC_SIM_CORE_TEST_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_tolerance.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_tasks.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_environment.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_rendering.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_task_files.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/test/test_randomization.cpp)
# Where the tests find the suite's task files (config/task_files).
get_filename_component(RLTSC_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
if(rltsc_sim_core_has_parent)
  set(RLTSC_SIM_CORE_TEST_SOURCES ${RLTSC_SIM_CORE_TEST_SOURCES} PARENT_SCOPE)
  set(RLTSC_SOURCE_DIR ${RLTSC_SOURCE_DIR} PARENT_SCOPE)
endif()
option(RLTSC_SIM_CORE_TESTS "Build the core unit tests with plain CTest" OFF)
if(RLTSC_SIM_CORE_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_executable(rltsc_sim_core_test ${RLTSC_SIM_CORE_TEST_SOURCES})
  target_link_libraries(rltsc_sim_core_test PRIVATE rltsc_sim_core GTest::gtest_main)
  target_compile_definitions(rltsc_sim_core_test PRIVATE RLTSC_SOURCE_DIR="${RLTSC_SOURCE_DIR}")
  add_test(NAME rltsc_sim_core_test COMMAND rltsc_sim_core_test)
endif()

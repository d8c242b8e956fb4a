# The Debian 12 packages behind every dependency key the package.xml files
# use (rosdep's role, offline). tools/check_dependencies.py fails when a
# package.xml key is missing here, when one of these packages is missing
# from rltsc.sh's PACKAGES, or when PACKAGES holds one no key asks for
# (outside `tooling`).
keys:
  catkin: [catkin]
  python3-setuptools: [python3-setuptools]
  message_generation: [ros-message-generation]
  message_runtime: [ros-message-runtime]
  roscpp: [libroscpp-dev, ros-core-dev, ros-core]
  rospy: [python3-rospy]
  std_msgs: [libstd-msgs-dev]
  std_srvs: [libstd-srvs-dev, python3-std-srvs]
  sensor_msgs: [libsensor-msgs-dev, python3-sensor-msgs]
  geometry_msgs: [libgeometry-msgs-dev, python3-geometry-msgs]
  rosgraph_msgs: [libros-rosgraph-msgs-dev]
  diagnostic_msgs: [python3-diagnostic-msgs, libdiagnostic-msgs-dev]
  tf2_ros: [libtf2-ros-dev, libtf2-dev]
  tf2_msgs: [libtf2-msgs-dev, python3-tf2-msgs]
  diagnostic_updater: [libdiagnostic-updater-dev]
  cv_bridge: [libcv-bridge-dev]
  rosbag_storage: [librosbag-storage-dev, librosbag-dev]
  rosbag: [python3-rosbag]
  rostest: [python3-rostest, python3-roslaunch]
  rosnode: [python3-rosnode]
  rosgraph: [python3-rosgraph]
  rostopic: [python3-rostopic]
  rosservice: [python3-rosservice]
  rosparam: [python3-rosparam]
  rosout: [rosout]
  rosbash: [rosbash]
  python3-numpy: [python3-numpy]
  python3-matplotlib: [python3-matplotlib]
  python3-yaml: [python3-yaml]
  slurm-wlm: [slurmctld, slurmd, slurm-client]
  munge: [munge]
  python3-paramiko: [python3-paramiko]
  openssh-server: [openssh-server, openssh-client]
  iproute2: [iproute2]
  mujoco: [libmujoco-dev, libqhull-dev]
  libosmesa6-dev: [libosmesa6-dev]
  libpng-dev: [libpng-dev]
  yaml-cpp: [libyaml-cpp-dev]
  libtorch-dev: [libtorch-dev]
  libdnnl-dev: [libdnnl-dev]
  libopenblas-dev: [libopenblas-dev, libopenblas0-pthread]
  gtest: [libgtest-dev, googletest]
# Build and check tools that are not dependencies of a package.
tooling:
  g++: the C++ compiler
  cmake: catkin's build
  make: catkin_make's build
  catkin-tools: catkin build, one of the isolated builds of tools/isolated_build.sh
  pkg-config: OSMesa and EGL lookup
  clang-format: the format check of ./rltsc.sh test
  clang: the libFuzzer targets (tools/fuzz.sh, fuzz/)
  libclang-rt-14-dev: libFuzzer and the sanitizer runtimes for clang

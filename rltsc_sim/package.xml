<?xml version="1.0"?>
<package format="2">
  <name>rltsc_sim</name>
  <version>0.1.0</version>
  <description>MuJoCo simulator for pixel-based RL: six DeepMind-Control-equivalent tasks in a ROS-free core library, offscreen rendering, and a ROS node with lockstep Step/Reset services, camera topics, tf and /clock.</description>
  <maintainer email="dev@rltsc.invalid">RLTSC developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <buildtool_depend>python3-setuptools</buildtool_depend>
  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>rltsc_msgs</depend>
  <depend>mujoco</depend>
  <depend>libpng-dev</depend>
  <depend>libosmesa6-dev</depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>rosbash</test_depend>
  <test_depend>gtest</test_depend>
</package>

<?xml version="1.0"?>
<package format="2">
  <name>rltsc_tools</name>
  <version>0.1.0</version>
  <description>Tools around RLTSC sessions: an episode recorder writing rosbags, deterministic re-simulation of recorded episodes, offline evaluation of checkpoints on them, learning-curve plots, and sweeps of training runs (locally or as Slurm job arrays).</description>
  <maintainer email="dev@rltsc.invalid">RLTSC developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>roscpp</depend>
  <depend>rosbag_storage</depend>
  <depend>sensor_msgs</depend>
  <depend>tf2_msgs</depend>
  <depend>std_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>rltsc_msgs</depend>
  <depend>rltsc_sim</depend>
  <depend>rltsc_agent</depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>rosbag</test_depend>
  <test_depend>rosnode</test_depend>
  <!-- a one-node cluster for rltsc_sweep's test (tools/slurm_cluster.sh) -->
  <test_depend>slurm-wlm</test_depend>
  <test_depend>munge</test_depend>
</package>

<?xml version="1.0"?>
<package format="2">
  <name>rltsc_agent</name>
  <version>0.1.0</version>
  <description>The TSC-SAC learner (libtorch): replay buffer, augmentation, networks, every mode of the RLTSC paper, checkpoints and the in-process trainer, as a ROS-free core library; rltsc_agent_node trains, runs and evaluates it through simulator nodes.</description>
  <maintainer email="dev@rltsc.invalid">RLTSC developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>sensor_msgs</depend>
  <depend>cv_bridge</depend>
  <depend>diagnostic_updater</depend>
  <depend>rltsc_msgs</depend>
  <depend>rltsc_sim</depend>
  <depend>libtorch-dev</depend>
  <depend>libdnnl-dev</depend>
  <depend>yaml-cpp</depend>
  <depend>libopenblas-dev</depend>
  <!-- the launch files (launch/, installed with this package) and scripts -->
  <exec_depend>rosout</exec_depend>
  <exec_depend>rosbash</exec_depend>
  <exec_depend>rospy</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>rosbag</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>diagnostic_msgs</test_depend>
  <test_depend>rostopic</test_depend>
  <test_depend>rosservice</test_depend>
  <test_depend>rosparam</test_depend>
  <test_depend>rosnode</test_depend>
  <test_depend>rosgraph</test_depend>
  <test_depend>tf2_msgs</test_depend>
  <!-- train_remote.launch: roslaunch's <machine> connects over ssh (paramiko) -->
  <exec_depend>python3-paramiko</exec_depend>
  <!-- tools/remote_session.py: a second host in a network namespace with sshd -->
  <test_depend>openssh-server</test_depend>
  <test_depend>iproute2</test_depend>
</package>

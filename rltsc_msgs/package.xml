<?xml version="1.0"?>
<package format="2">
  <name>rltsc_msgs</name>
  <version>0.1.0</version>
  <description>Messages and services of the RLTSC node suite: lockstep simulator control (Step, Reset, LoadTask, GetSpec), state access (GetState, SetState), episode records and summaries, training progress.</description>
  <maintainer email="dev@rltsc.invalid">RLTSC developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>

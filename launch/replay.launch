<!-- Replays a recorded bag (rltsc_recorder) and shows it in rviz with the
     simulator's layout: the camera image of `sim` and the tf tree.
       roslaunch launch/replay.launch bag:=$PWD/runs/train/bags/rltsc_20261213-120000_0.bag
     The bag's time is the messages' stamps (simulated time, as rltsc_recorder
     writes them): rosbag play publishes it on /clock (dash-dash-clock) and the
     session runs on sim time, so rviz shows tf and images in step. -->
<launch>
  <arg name="bag" doc="the bag to play"/>
  <arg name="rate" default="1.0" doc="playback speed factor"/>
  <arg name="sim" default="sim_0" doc="namespace the episodes were recorded from"/>
  <arg name="rviz" default="true"/>
  <arg name="loop" default="false" doc="play the bag again and again"/>
  <param name="/use_sim_time" value="true"/>

  <node unless="$(arg loop)" name="player" pkg="rosbag" type="play" args="--quiet --clock -r $(arg rate) $(arg bag)" required="true"/>
  <node if="$(arg loop)" name="player" pkg="rosbag" type="play" args="--quiet --clock --loop -r $(arg rate) $(arg bag)" required="true"/>
  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz" args="-d $(dirname)/../config/rviz/sim.rviz">
    <remap from="/sim/camera/image_raw" to="/$(arg sim)/camera/image_raw"/>
  </node>
</launch>

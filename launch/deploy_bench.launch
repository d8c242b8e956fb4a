<!-- Latency of a deployed pixel policy: rltsc_deploy_bench sends rendered
     84x84 frames to rltsc_policy_node (acting on every frame) and times each
     command's return; prints median / p99 latency, the rates held, and the
     in-process baseline.
       roslaunch launch/deploy_bench.launch checkpoint:=$PWD/runs/train [transport:=jpeg|png] -->
<launch>
  <arg name="checkpoint"/>
  <arg name="frames" default="2000"/>
  <arg name="rates" default="25 50 100 200 400"/>
  <arg name="transport" default="raw" doc="raw (sensor_msgs/Image), jpeg or png (CompressedImage on image/compressed)"/>
  <node name="policy" pkg="rltsc_agent" type="rltsc_policy_node" output="log">
    <param name="checkpoint" value="$(arg checkpoint)"/>
    <param name="trigger" value="frame"/>
    <param name="threads" value="1"/>
    <param name="transport" value="$(eval 'raw' if transport == 'raw' else 'compressed')"/>
  </node>
  <node name="bench" pkg="rltsc_agent" type="rltsc_deploy_bench" output="screen" required="true">
    <param name="checkpoint" value="$(arg checkpoint)"/>
    <param name="frames" value="$(arg frames)"/>
    <param name="rates" value="$(arg rates)"/>
    <param name="transport" value="$(arg transport)"/>
  </node>
</launch>

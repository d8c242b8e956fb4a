<!-- What rltsc_chaos fires at: two training simulators, an evaluation
     simulator and a recorder, all respawned when killed. rltsc_chaos starts
     (and kills, and resumes) the agent itself.
       roslaunch launch/chaos.launch &
       rosrun rltsc_agent rltsc_chaos (output folder option: see its help), or tools/chaos.sh -->
<launch>
  <arg name="task" default="cartpole_swingup"/>
  <arg name="output_dir" default="$(env PWD)/runs/chaos"/>
  <include file="$(dirname)/sim.launch">
    <arg name="ns" value="sim_0"/> <arg name="task" value="$(arg task)"/> <arg name="seed" value="1"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="false"/>
  </include>
  <include file="$(dirname)/sim.launch">
    <arg name="ns" value="sim_1"/> <arg name="task" value="$(arg task)"/> <arg name="frame_prefix" value="sim_1/"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="false"/>
  </include>
  <include file="$(dirname)/sim.launch">
    <arg name="ns" value="sim_eval"/> <arg name="task" value="$(arg task)"/> <arg name="frame_prefix" value="sim_eval/"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="false"/>
  </include>
  <node name="recorder" pkg="rltsc_tools" type="rltsc_recorder" output="screen" respawn="true" respawn_delay="1">
    <param name="sim" value="sim_0"/>
    <param name="output_dir" value="$(arg output_dir)/bags"/>
    <param name="images" value="false"/>
  </node>
</launch>

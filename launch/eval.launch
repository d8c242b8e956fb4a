<!-- A checkpoint's deterministic policy evaluated for N episodes on its own
     simulator; prints and publishes (/agent/evaluation) the mean and std,
     then ends.
       roslaunch launch/eval.launch checkpoint:=$PWD/runs/train/checkpoint episodes:=10
     The task comes from the run's config.yaml (beside or above the checkpoint):
     the agent makes the simulator load it. -->
<launch>
  <arg name="checkpoint" doc="a checkpoint folder or learner.pt of a finished or stopped run"/>
  <arg name="episodes" default="10"/>
  <arg name="seed" default="1" doc="evaluation episodes' seeds derive from it"/>
  <arg name="act_only" default="false" doc="run the policy on sim_0 (episodes 0: until Ctrl-C) instead"/>
  <arg name="rviz" default="false"/>
  <arg name="sim_time" default="$(arg rviz)" doc="the simulator publishes /clock and the session runs on sim time"/>

  <include file="$(dirname)/sim.launch">
    <arg name="ns" value="$(eval 'sim_0' if act_only else 'sim_eval')"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/>
    <arg name="publish_clock" value="$(arg sim_time)"/>
  </include>

  <node name="agent" pkg="rltsc_agent" type="rltsc_agent_node" output="screen" required="true">
    <param name="run_mode" value="$(eval 'act' if act_only else 'eval')"/>
    <param name="checkpoint" value="$(arg checkpoint)"/>
    <param name="episodes" value="$(arg episodes)"/>
    <param name="seed" value="$(arg seed)"/>
  </node>

  <group if="$(arg rviz)">
    <node name="rviz" pkg="rviz" type="rviz" args="-d $(dirname)/../config/rviz/sim.rviz">
      <remap from="/sim/camera/image_raw" to="$(eval '/sim_0' if act_only else '/sim_eval')/camera/image_raw"/>
    </node>
  </group>
</launch>

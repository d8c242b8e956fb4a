<!-- A checkpoint's deterministic policy evaluated for N episodes on its own
     simulator; prints and publishes (/agent/evaluation) the mean and std,
     then ends.
       roslaunch launch/eval.launch checkpoint:=$PWD/runs/train/checkpoint episodes:=10
     The task comes from the run's config.yaml (beside or above the checkpoint):
     the agent makes the simulator load it, and loads it again into a
     simulator that comes back from a respawn. task:= starts the simulator on
     that task already (a respawn then comes back on it too). -->
<launch>
  <arg name="checkpoint" doc="a checkpoint folder or learner.pt of a finished or stopped run"/>
  <arg name="episodes" default="10"/>
  <arg name="seed" default="1" doc="evaluation episodes' seeds derive from it"/>
  <arg name="act_only" default="false" doc="run the policy on sim_0 (episodes 0: until Ctrl-C) instead"/>
  <arg name="task" default="cartpole_swingup" doc="the task the simulator starts with (the checkpoint's own is loaded if it differs)"/>
  <arg name="sim_timeout" default="30" doc="seconds the agent waits for a simulator that went away"/>
  <arg name="service_timeout" default="10" doc="seconds the agent gives each service call"/>
  <arg name="rviz" default="false"/>
  <arg name="sim_time" default="$(arg rviz)" doc="the simulator publishes /clock and the session runs on sim time"/>

  <include file="$(dirname)/sim.launch">
    <arg name="ns" value="$(eval 'sim_0' if act_only else 'sim_eval')"/>
    <arg name="task" value="$(arg task)"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/>
    <arg name="publish_clock" value="$(arg sim_time)"/>
  </include>

  <node name="agent" pkg="rltsc_agent" type="rltsc_agent_node" output="screen" required="true">
    <param name="run_mode" value="$(eval 'act' if act_only else 'eval')"/>
    <param name="checkpoint" value="$(arg checkpoint)"/>
    <param name="episodes" value="$(arg episodes)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="sim_timeout" value="$(arg sim_timeout)"/>
    <param name="service_timeout" value="$(arg service_timeout)"/>
  </node>

  <group if="$(arg rviz)">
    <node name="rviz" pkg="rviz" type="rviz" args="-d $(dirname)/../config/rviz/sim.rviz">
      <remap from="/sim/camera/image_raw" to="$(eval '/sim_0' if act_only else '/sim_eval')/camera/image_raw"/>
    </node>
  </group>
</launch>

<!-- The agent benchmark: four training simulators and an evaluation one, and
     rltsc_agent_bench timing the trainer through them against in-process
     environments (learning off). ./rltsc.sh bench-agent [rounds:=N] -->
<launch>
  <arg name="rounds" default="1"/>
  <arg name="mode" default="rltsc" doc="rltsc: pixels through the services; sac_state: states only"/>
  <arg name="env_steps" default="8000" doc="per training simulator"/>
  <include file="$(dirname)/sim.launch"><arg name="ns" value="sim_0"/><arg name="publish_clock" value="false"/></include>
  <include file="$(dirname)/sim.launch"><arg name="ns" value="sim_1"/><arg name="publish_clock" value="false"/></include>
  <include file="$(dirname)/sim.launch"><arg name="ns" value="sim_2"/><arg name="publish_clock" value="false"/></include>
  <include file="$(dirname)/sim.launch"><arg name="ns" value="sim_3"/><arg name="publish_clock" value="false"/></include>
  <include file="$(dirname)/sim.launch"><arg name="ns" value="sim_eval"/><arg name="publish_clock" value="false"/></include>
  <node name="agent_bench" pkg="rltsc_agent" type="rltsc_agent_bench" output="screen" required="true">
    <param name="rounds" value="$(arg rounds)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="env_steps" value="$(arg env_steps)"/>
  </node>
</launch>

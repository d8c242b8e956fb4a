<!-- Simulator benchmark: core loop vs the Step service, every task; then the
     three suite tasks as task files vs their classes (files_only:=true for
     that part alone, without a simulator node); then every task under
     domain randomisation vs its fixed look (randomize_only:=true alone). -->
<launch>
  <arg name="steps" default="200"/>
  <arg name="rounds" default="3"/>
  <arg name="files_only" default="false"/>
  <arg name="file_steps" default="5000"/>
  <arg name="randomize_only" default="false"/>
  <arg name="randomize_level" default="all"/>
  <arg name="randomize_physics" default="" doc="physical keys too, e.g. 'physics.mass=0.8,1.2 physics.latency=1'"/>
  <arg name="randomize_steps" default="1000"/>
  <group unless="$(arg files_only)">
    <include unless="$(arg randomize_only)" file="$(dirname)/sim.launch"/>
  </group>
  <node name="sim_bench" pkg="rltsc_sim" type="rltsc_sim_bench" output="screen" required="true">
    <param name="sim" value="/sim"/>
    <param name="steps" value="$(arg steps)"/>
    <param name="rounds" value="$(arg rounds)"/>
    <param name="files_only" value="$(arg files_only)"/>
    <param name="file_steps" value="$(arg file_steps)"/>
    <param name="randomize_only" value="$(arg randomize_only)"/>
    <param name="randomize_level" value="$(arg randomize_level)"/>
    <param name="randomize_physics" value="$(arg randomize_physics)"/>
    <param name="randomize_steps" value="$(arg randomize_steps)"/>
  </node>
</launch>

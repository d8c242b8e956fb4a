<!-- Simulator benchmark: core loop vs the Step service, every task; then the
     three suite tasks as task files vs their classes (files_only:=true for
     that part alone, without a simulator node). -->
<launch>
  <arg name="steps" default="200"/>
  <arg name="rounds" default="3"/>
  <arg name="files_only" default="false"/>
  <arg name="file_steps" default="5000"/>
  <include unless="$(arg files_only)" file="$(dirname)/sim.launch"/>
  <node name="sim_bench" pkg="rltsc_sim" type="rltsc_sim_bench" output="screen" required="true">
    <param name="sim" value="/sim"/>
    <param name="steps" value="$(arg steps)"/>
    <param name="rounds" value="$(arg rounds)"/>
    <param name="files_only" value="$(arg files_only)"/>
    <param name="file_steps" value="$(arg file_steps)"/>
  </node>
</launch>

<!-- Simulator benchmark: core loop vs the Step service, every task. -->
<launch>
  <arg name="steps" default="200"/>
  <arg name="rounds" default="3"/>
  <include file="$(dirname)/sim.launch"/>
  <node name="sim_bench" pkg="rltsc_sim" type="rltsc_sim_bench" output="screen" required="true">
    <param name="sim" value="/sim"/>
    <param name="steps" value="$(arg steps)"/>
    <param name="rounds" value="$(arg rounds)"/>
  </node>
</launch>

<mujoco model="ball_in_cup">
  <include file="common/skybox.xml"/>
  <include file="common/visual.xml"/>
  <include file="common/materials.xml"/>

  <option timestep="0.002"/>

  <default>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
    <default class="cup">
      <joint type="slide" damping="3" stiffness="20"/>
      <geom type="capsule" size=".008" material="self"/>
    </default>
  </default>

  <worldbody>
    <light name="light" directional="true" diffuse=".6 .6 .6" pos="0 0 2" specular=".3 .3 .3"/>
    <geom name="ground" type="plane" pos="0 0 0" size=".6 .2 10" material="grid"/>
    <camera name="cam0" pos="0 -1 .8" xyaxes="1 0 0 0 1 2"/>

    <body name="cup" pos="0 0 .6" childclass="cup">
      <joint name="cup_x" axis="1 0 0"/>
      <joint name="cup_z" axis="0 0 1"/>
      <geom name="cup_part_0" fromto="-.05 0 0 -.05 0 -.075"/>
      <geom name="cup_part_1" fromto="-.05 0 -.075 -.025 0 -.1"/>
      <geom name="cup_part_2" fromto="-.025 0 -.1 .025 0 -.1"/>
      <geom name="cup_part_3" fromto=".025 0 -.1 .05 0 -.075"/>
      <geom name="cup_part_4" fromto=".05 0 -.075 .05 0 0"/>
      <site name="cup" pos="0 0 -.108" size=".005" rgba=".5 .5 .5 1"/>
      <site name="target" type="box" pos="0 0 -.05" size=".05 .006 .05" group="4"/>
    </body>

    <body name="ball" pos="0 0 .2">
      <joint name="ball_x" type="slide" axis="1 0 0"/>
      <joint name="ball_z" type="slide" axis="0 0 1"/>
      <geom name="ball" type="sphere" size=".025" material="self"/>
      <site name="ball" size=".005" rgba=".5 .5 .5 1"/>
    </body>
  </worldbody>

  <!-- The string: a rope of at most 0.3 m between ball and cup. -->
  <tendon>
    <spatial name="string" limited="true" range="0 0.3" width="0.003" rgba=".5 .5 .5 1">
      <site site="ball"/>
      <site site="cup"/>
    </spatial>
  </tendon>

  <actuator>
    <motor name="x" joint="cup_x" gear="5"/>
    <motor name="z" joint="cup_z" gear="5"/>
  </actuator>
</mujoco>

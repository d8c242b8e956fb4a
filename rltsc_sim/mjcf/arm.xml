<!-- A three-joint arm written for RLTSC (not a control suite model): a base
     that turns about z, a shoulder and an elbow that pitch, position servos
     in radians (as a robot's joint-position driver takes them), a fixed
     camera over the workspace and a target the task places at random
     (config/task_files/arm_reach.yaml). REP-103: x forward, z up, SI units. -->
<mujoco model="arm">
  <include file="common/skybox.xml"/>
  <include file="common/visual.xml"/>
  <include file="common/materials.xml"/>

  <option timestep="0.005" integrator="implicit"/>

  <default>
    <joint type="hinge" damping="0.8" armature="0.01" limited="true"/>
    <geom type="capsule" material="self" density="500" contype="0" conaffinity="0"/>
    <position kp="8" ctrllimited="true"/>
  </default>

  <worldbody>
    <light name="light" pos="0 0 1.5" dir="0 0 -1"/>
    <camera name="workspace" pos="0 -0.45 0.5" xyaxes="1 0 0 0 0.8 0.6" fovy="60"/>
    <geom name="floor" type="plane" size="0.6 0.6 0.1" material="grid" contype="1" conaffinity="1"/>
    <geom name="pedestal" type="cylinder" fromto="0 0 0 0 0 0.06" size="0.05" material="decoration"/>

    <body name="base" pos="0 0 0.06">
      <joint name="base_yaw" axis="0 0 1" range="-170 170"/>
      <geom name="base" type="cylinder" fromto="0 0 0 0 0 0.04" size="0.04"/>
      <body name="upper_arm" pos="0 0 0.04">
        <joint name="shoulder" axis="0 -1 0" range="-10 110"/>
        <geom name="upper_arm" fromto="0 0 0 0 0 0.2" size="0.02"/>
        <body name="forearm" pos="0 0 0.2">
          <joint name="elbow" axis="0 -1 0" range="-150 0"/>
          <geom name="forearm" fromto="0 0 0 0.2 0 0" size="0.016"/>
          <body name="hand" pos="0.2 0 0">
            <geom name="hand" type="sphere" size="0.022" material="effector"/>
            <site name="tip" pos="0 0 0" size="0.005"/>
          </body>
        </body>
      </body>
    </body>

    <!-- A mocap body: the reset's draw of its position lives in mjData. -->
    <body name="target" mocap="true" pos="0.2 0 0.04">
      <geom name="target" type="sphere" size="0.03" material="target"/>
    </body>
  </worldbody>

  <actuator>
    <!-- Targets in radians over each joint's range. -->
    <position name="base_yaw" joint="base_yaw" ctrlrange="-2.9 2.9"/>
    <position name="shoulder" joint="shoulder" ctrlrange="-0.17 1.9"/>
    <position name="elbow" joint="elbow" ctrlrange="-2.6 0"/>
  </actuator>
</mujoco>

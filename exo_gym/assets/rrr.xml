<!--
  3-DoF spatial RRR manipulator of the paper's Fig. 3 (Hejrati & Mattila 2022): joint 1 about the vertical z
  axis, joints 2 and 3 about horizontal axes (body y). One hinge per body at the body's origin, explicit
  inertials, torque motors, no friction or damping, 1 kHz. Zero configuration: links 2 and 3 horizontal along x.
-->
<mujoco model="rrr">
  <compiler angle="degree" autolimits="true" fusestatic="false"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="Euler"/>
  <default>
    <geom contype="0" conaffinity="0" density="0" type="capsule" rgba="0.3 0.35 0.4 1"/>
    <joint type="hinge" pos="0 0 0" armature="0.01" damping="0" frictionloss="0"/>
  </default>
  <worldbody>
    <light pos="1 -1 2.5" dir="-0.4 0.4 -1"/>
    <geom name="floor" type="plane" size="1.5 1.5 0.05" rgba="0.35 0.38 0.42 1"/>
    <body name="link1" pos="0 0 0.1">
      <joint name="joint1" axis="0 0 1"/>
      <inertial pos="0 0 0.2" mass="3.0" diaginertia="0.045 0.045 0.006"/>
      <geom name="link1_geom" fromto="0 0 0 0 0 0.4" size="0.05"/>
      <body name="link2" pos="0 0 0.4">
        <joint name="joint2" axis="0 1 0"/>
        <inertial pos="0.225 0 0" mass="2.0" diaginertia="0.002 0.034 0.034"/>
        <geom name="link2_geom" fromto="0 0 0 0.45 0 0" size="0.04"/>
        <body name="link3" pos="0.45 0 0">
          <joint name="joint3" axis="0 1 0"/>
          <inertial pos="0.2 0 0" mass="1.0" diaginertia="0.001 0.0135 0.0135"/>
          <geom name="link3_geom" fromto="0 0 0 0.4 0 0" size="0.03"/>
          <site name="tip" pos="0.4 0 0" size="0.02"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="joint1" joint="joint1" gear="1" ctrllimited="true" ctrlrange="-80 80"/>
    <motor name="joint2" joint="joint2" gear="1" ctrllimited="true" ctrlrange="-80 80"/>
    <motor name="joint3" joint="joint3" gear="1" ctrllimited="true" ctrlrange="-80 80"/>
  </actuator>
</mujoco>

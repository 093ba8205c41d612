<!--
  ABLE-like 7-DoF right-arm upper-limb exoskeleton worn by a person (exo-gym, docs/design.md §4).

  World: z up, gravity -9.81 z, the wearer faces +x, the right side is -y, the shoulder centre is at
  (0, 0, 1.4) m. Zero configuration: arm hanging straight down, palm facing the body (+y).
  One hinge per body, each joint at its body's origin, axes in the body's own frame in the paper's order
  z, z, z, z, x, z, y. Positive directions: 1 flexion (arm forward), 2 abduction (arm out to -y),
  3 external humeral rotation, 4 elbow flexion, 5 supination, 6 wrist flexion, 7 ulnar deviation.
  Exo links carry explicit inertials (total moving mass 6.2 kg). The wearer's arm is the jointless
  child bodies human_upper_arm / human_forearm / human_hand (segment long axis = local z); their mass,
  CoM and inertia are overwritten per episode by exo_gym.human from de Leva's tables.
  All geoms are visual only (contype = conaffinity = 0): no contacts. Joint limits stay active.
-->
<mujoco model="exo_arm">
  <compiler angle="degree" autolimits="true" fusestatic="false"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="Euler"/>
  <size memory="1M"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
  </visual>

  <default>
    <geom contype="0" conaffinity="0" density="0"/>
    <default class="exo">
      <geom type="capsule" rgba="0.25 0.27 0.30 1"/>
    </default>
    <default class="motor_housing">
      <geom type="cylinder" rgba="0.85 0.45 0.10 1"/>
    </default>
    <default class="skin">
      <geom type="capsule" rgba="0.90 0.72 0.60 1"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.28 0.32" rgb2="0.35 0.38 0.42" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="key" pos="1.5 -1.5 3.0" dir="-0.5 0.5 -1" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <light name="fill" pos="-1.0 1.0 2.5" dir="0.3 -0.3 -1" diffuse="0.4 0.4 0.4" castshadow="false"/>
    <geom name="floor" type="plane" size="2 2 0.05" material="floor"/>
    <camera name="front_right" pos="1.6 -1.4 1.6" xyaxes="0.66 0.75 0 -0.25 0.22 0.94" fovy="45"/>
    <!-- the wearer's torso and head and the exo's fixed frame (static, visual only) -->
    <geom name="torso" class="skin" fromto="0 0.19 1.38 0 0.19 0.95" size="0.14" rgba="0.30 0.40 0.60 1"/>
    <geom name="head" type="sphere" class="skin" pos="0 0.19 1.62" size="0.10"/>
    <geom name="neck" class="skin" fromto="0 0.19 1.40 0 0.19 1.52" size="0.05"/>
    <geom name="backplate" type="box" class="exo" pos="-0.17 0.17 1.2" size="0.03 0.16 0.22"/>
    <geom name="shoulder_mount" class="exo" fromto="-0.17 0.0 1.4 -0.02 0.0 1.52" size="0.025"/>

    <!-- joint 1: shoulder flexion/extension, body z = world -y -->
    <body name="shoulder_flex_link" pos="0 0 1.4" xyaxes="1 0 0 0 0 1">
      <joint name="shoulder_flexion" type="hinge" pos="0 0 0" axis="0 0 1" range="-40 150"
             armature="0.05" damping="0.3" frictionloss="0.3"/>
      <inertial pos="0 0 0.10" mass="1.3" diaginertia="0.004 0.004 0.003"/>
      <geom name="j1_housing" class="motor_housing" fromto="0 0 0.08 0 0 0.14" size="0.055"/>
      <geom name="j1_bracket" class="exo" fromto="0 0 0.11 0 0.15 0.11" size="0.025"/>

      <!-- joint 2: shoulder abduction/adduction, body z = world -x -->
      <body name="shoulder_abd_link" pos="0 0 0" xyaxes="0 -1 0 0 0 1">
        <joint name="shoulder_abduction" type="hinge" pos="0 0 0" axis="0 0 1" range="-10 140"
               armature="0.05" damping="0.3" frictionloss="0.3"/>
        <inertial pos="0 0.05 0.08" mass="1.2" diaginertia="0.003 0.003 0.002"/>
        <geom name="j2_housing" class="motor_housing" fromto="0 0 0.10 0 0 0.16" size="0.05"/>
        <geom name="j2_bracket" class="exo" fromto="0 0 0.13 0 0.11 0.13" size="0.022"/>
        <geom name="j2_strut" class="exo" fromto="0 0.11 0.13 0 0.11 0.0" size="0.022"/>

        <!-- joint 3: humeral rotation about the upper arm's long axis, body z = world -z (distal) -->
        <body name="upper_arm_link" pos="0 0 0" xyaxes="0 0 -1 0 1 0">
          <joint name="humeral_rotation" type="hinge" pos="0 0 0" axis="0 0 1" range="-70 60"
                 armature="0.02" damping="0.2" frictionloss="0.2"/>
          <inertial pos="0 0.07 0.15" mass="1.8" diaginertia="0.0135 0.0135 0.002"/>
          <geom name="j3_ring" class="motor_housing" fromto="0 0 0.06 0 0 0.10" size="0.07"/>
          <geom name="upper_arm_strut" class="exo" fromto="0 0.075 0.08 0 0.075 0.28" size="0.02"/>
          <geom name="upper_arm_cuff" class="exo" fromto="0 0.06 0.17 0 0.06 0.21" size="0.055" rgba="0.25 0.27 0.30 0.5"/>
          <body name="human_upper_arm" pos="0 0 0">
            <inertial pos="0 0 0.163" mass="2.03" diaginertia="0.0113 0.0105 0.0021"/>
            <geom name="human_upper_arm_geom" class="skin" fromto="0 0 0.02 0 0 0.29" size="0.045"/>
          </body>

          <!-- joint 4: elbow flexion, at the elbow (0.30 m), body z = world -y, x along the forearm -->
          <body name="forearm_link" pos="0 0 0.30" xyaxes="0 0 1 1 0 0">
            <joint name="elbow_flexion" type="hinge" pos="0 0 0" axis="0 0 1" range="0 140"
                   armature="0.02" damping="0.2" frictionloss="0.2"/>
            <inertial pos="0.04 0 0.05" mass="0.8" diaginertia="0.0008 0.002 0.002"/>
            <geom name="j4_housing" class="motor_housing" fromto="0 0 0.05 0 0 0.10" size="0.045"/>
            <geom name="forearm_strut" class="exo" fromto="0 0 0.075 0.11 0 0.075" size="0.018"/>
            <body name="human_forearm" pos="0 0 0" xyaxes="0 1 0 0 0 1">
              <inertial pos="0 0 0.123" mass="1.22" diaginertia="0.0063 0.0060 0.0012"/>
              <geom name="human_forearm_geom" class="skin" fromto="0 0 0.0 0 0 0.25" size="0.035"/>
              <geom name="human_elbow" type="sphere" class="skin" pos="0 0 0" size="0.042"/>
            </body>

            <!-- joint 5: forearm pronation/supination about the forearm axis (body x), 0.11 m past the elbow -->
            <body name="forearm_rot_link" pos="0.11 0 0">
              <joint name="forearm_pronation" type="hinge" pos="0 0 0" axis="1 0 0" range="-80 80"
                     armature="0.002" damping="0.05" frictionloss="0.05"/>
              <inertial pos="0.08 0 0" mass="0.5" diaginertia="0.0004 0.0012 0.0012"/>
              <geom name="j5_ring" class="motor_housing" fromto="0 0 0 0.04 0 0" size="0.062"/>
              <geom name="forearm_rail" class="exo" fromto="0.04 0 0.06 0.15 0 0.06" size="0.015"/>
              <geom name="forearm_rail2" class="exo" fromto="0.15 0 0.06 0.155 0 0.0" size="0.015"/>

              <!-- joint 6: wrist flexion/extension at the wrist (0.265 m past the elbow), body z = world x -->
              <body name="wrist_flex_link" pos="0.155 0 0" xyaxes="1 0 0 0 0 -1">
                <joint name="wrist_flexion" type="hinge" pos="0 0 0" axis="0 0 1" range="-70 70"
                       armature="0.001" damping="0.05" frictionloss="0.05"/>
                <inertial pos="0.01 0 0" mass="0.2" diaginertia="0.0001 0.0001 0.0001"/>
                <geom name="j6_housing" class="motor_housing" fromto="0 0 0.05 0 0 0.07" size="0.025"/>

                <!-- joint 7: wrist radial/ulnar deviation, same point, axis body y = world y -->
                <body name="handle_link" pos="0 0 0">
                  <joint name="wrist_deviation" type="hinge" pos="0 0 0" axis="0 1 0" range="-20 30"
                         armature="0.001" damping="0.05" frictionloss="0.05"/>
                  <inertial pos="0.07 0 0" mass="0.4" diaginertia="0.0002 0.0004 0.0004"/>
                  <geom name="j7_housing" class="motor_housing" fromto="0 -0.06 0 0 -0.08 0" size="0.022"/>
                  <geom name="handle_bar" class="exo" fromto="0.09 0 0.05 0.09 0 -0.05" size="0.016" rgba="0.1 0.1 0.1 1"/>
                  <geom name="handle_fork" class="exo" fromto="0.0 -0.06 0 0.09 -0.06 0.0" size="0.012"/>
                  <site name="handle" pos="0.09 0 0" size="0.012" rgba="1 0.2 0.2 1"/>
                  <body name="human_hand" pos="0 0 0" xyaxes="0 1 0 0 0 1">
                    <inertial pos="0 0 0.068" mass="0.46" diaginertia="0.0013 0.0009 0.0005"/>
                    <geom name="human_hand_geom" class="skin" type="box" pos="0 0 0.05" size="0.012 0.04 0.05"/>
                    <geom name="human_fist" class="skin" fromto="0 0.0 0.09 0 0 0.11" size="0.028"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder_flexion" joint="shoulder_flexion" gear="1" ctrllimited="true" ctrlrange="-40 40"/>
    <motor name="shoulder_abduction" joint="shoulder_abduction" gear="1" ctrllimited="true" ctrlrange="-40 40"/>
    <motor name="humeral_rotation" joint="humeral_rotation" gear="1" ctrllimited="true" ctrlrange="-15 15"/>
    <motor name="elbow_flexion" joint="elbow_flexion" gear="1" ctrllimited="true" ctrlrange="-20 20"/>
    <motor name="forearm_pronation" joint="forearm_pronation" gear="1" ctrllimited="true" ctrlrange="-5 5"/>
    <motor name="wrist_flexion" joint="wrist_flexion" gear="1" ctrllimited="true" ctrlrange="-5 5"/>
    <motor name="wrist_deviation" joint="wrist_deviation" gear="1" ctrllimited="true" ctrlrange="-5 5"/>
  </actuator>
</mujoco>

<!--
  A 7-joint arm in the spirit of one arm of the ABB YuMi (IRB 14000), written for dmp-teach.
  Not the manufacturer's geometry: primitive shapes, ~0.64 m from shoulder to peg tip.

  Joints in kinematic order with the YuMi names (the YuMi's 7th axis is the upper-arm roll,
  between axes 2 and 3): yumi_joint_1_l (j1), _2_l (j2), _7_l (j7), _3_l (j3), _4_l (j4),
  _5_l (j5), _6_l (j6). Ranges are the published YuMi ranges; velocity limits (used by
  dmp_teach.sim) 180 deg/s for j1, j2, j7, j3 and 400 deg/s for j4, j5, j6.

  Actuators: per joint a position servo "p_*" (kp) and a velocity servo "v_*" (kv) - together
  a PD joint controller with velocity reference, like the IRC5 joint controller fed by ExtCtrl;
  force-limited like a small collaborative arm. Links are gravity compensated (gravcomp="1").
  The gripper holds a "stop button" peg; sites: tcp (between the fingers), peg_tip.
  The mocap body "hand" and the (inactive) weld "hand_weld" are the operator's hand in
  lead-through mode.

  Classes: "visual" (no collision, group 2) and "collision" (group 3, contype 2 / conaffinity 1:
  the arm collides with the world, not with itself).
-->
<mujoco model="yumi-sim-left">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="pyramidal" iterations="20"
          ls_iterations="8" tolerance="1e-8"/>

  <default>
    <default class="yumi">
      <joint damping="0.2" armature="0.05" frictionloss="0"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" rgba="0.82 0.83 0.85 1"/>
        <default class="visual_dark">
          <geom rgba="0.25 0.26 0.28 1"/>
        </default>
      </default>
      <default class="collision">
        <geom contype="2" conaffinity="1" group="3" rgba="0.2 0.6 0.9 0.4" density="0"
              friction="0.4 0.005 0.0001" condim="3"/>
      </default>
      <default class="wrist">
        <joint armature="0.01" damping="0.05"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="torso" pos="0 0 0" childclass="yumi">
      <geom name="torso_vis" class="visual" rgba="0.55 0.57 0.6 1" type="box" pos="-0.05 0 0.125" size="0.09 0.12 0.125"/>
      <geom name="torso" class="collision" type="box" pos="-0.05 0 0.125" size="0.09 0.12 0.125"/>
      <body name="yumi_link_1_l" pos="0 0 0.25" gravcomp="1">
        <inertial pos="0 0 0.05" mass="0.8" diaginertia="0.003 0.003 0.002"/>
        <joint name="yumi_joint_1_l" axis="0 0 1" range="-2.9409 2.9409"/>
        <geom class="visual" type="cylinder" fromto="0 0 0 0 0 0.09" size="0.045"/>
        <body name="yumi_link_2_l" pos="0 0 0.1" gravcomp="1">
          <inertial pos="0 0 0" mass="0.6" diaginertia="0.001 0.001 0.001"/>
          <joint name="yumi_joint_2_l" axis="0 -1 0" range="-2.5045 0.7592"/>
          <geom class="visual_dark" type="cylinder" fromto="0 -0.045 0 0 0.045 0" size="0.04"/>
          <body name="yumi_link_3_l" pos="0 0 0" gravcomp="1">
            <inertial pos="0 0 0.13" mass="1.0" diaginertia="0.007 0.007 0.001"/>
            <joint name="yumi_joint_7_l" axis="0 0 1" range="-2.9409 2.9409"/>
            <geom class="visual" type="capsule" fromto="0 0 0.05 0 0 0.22" size="0.036"/>
            <geom name="upper_arm" class="collision" type="capsule" fromto="0 0 0.05 0 0 0.22" size="0.036"/>
            <body name="yumi_link_4_l" pos="0 0 0.25" gravcomp="1">
              <inertial pos="0 0 0" mass="0.5" diaginertia="0.0008 0.0008 0.0008"/>
              <joint name="yumi_joint_3_l" axis="0 -1 0" range="-2.1555 1.3963"/>
              <geom class="visual_dark" type="cylinder" fromto="0 -0.038 0 0 0.038 0" size="0.036"/>
              <geom name="elbow" class="collision" type="sphere" size="0.04"/>
              <body name="yumi_link_5_l" pos="0 0 0" gravcomp="1">
                <inertial pos="0 0 0.12" mass="0.8" diaginertia="0.004 0.004 0.0006"/>
                <joint name="yumi_joint_4_l" axis="0 0 1" range="-5.0615 5.0615" class="wrist"/>
                <geom class="visual" type="capsule" fromto="0 0 0.04 0 0 0.2" size="0.03"/>
                <geom name="forearm" class="collision" type="capsule" fromto="0 0 0.04 0 0 0.2" size="0.03"/>
                <body name="yumi_link_6_l" pos="0 0 0.23" gravcomp="1">
                  <inertial pos="0 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
                  <joint name="yumi_joint_5_l" axis="0 1 0" range="-1.5359 2.4086" class="wrist"/>
                  <geom class="visual_dark" type="cylinder" fromto="0 -0.03 0 0 0.03 0" size="0.028"/>
                  <geom name="wrist" class="collision" type="sphere" size="0.032"/>
                  <body name="yumi_link_7_l" pos="0 0 0" gravcomp="1">
                    <inertial pos="0 0 0.03" mass="0.2" diaginertia="0.0002 0.0002 0.0001"/>
                    <joint name="yumi_joint_6_l" axis="0 0 1" range="-3.9968 3.9968" class="wrist"/>
                    <geom class="visual" type="cylinder" fromto="0 0 0.02 0 0 0.05" size="0.025"/>
                    <body name="gripper" pos="0 0 0.05" gravcomp="1">
                      <inertial pos="0 0 0.04" mass="0.28" diaginertia="0.0004 0.0004 0.0002"/>
                      <geom name="palm_vis" class="visual_dark" type="box" pos="0 0 0.015" size="0.03 0.045 0.015"/>
                      <geom name="palm" class="collision" type="box" pos="0 0 0.015" size="0.03 0.045 0.015"/>
                      <geom name="finger_l_vis" class="visual" type="box" pos="0 0.021 0.05" size="0.012 0.005 0.02"/>
                      <geom name="finger_r_vis" class="visual" type="box" pos="0 -0.021 0.05" size="0.012 0.005 0.02"/>
                      <geom name="finger_l" class="collision" type="box" pos="0 0.021 0.05" size="0.012 0.005 0.02"/>
                      <geom name="finger_r" class="collision" type="box" pos="0 -0.021 0.05" size="0.012 0.005 0.02"/>
                      <site name="tcp" pos="0 0 0.05" size="0.004" rgba="0 1 0 0.8" group="4"/>
                      <body name="peg" pos="0 0 0" gravcomp="1">
                        <inertial pos="0 0 0.075" mass="0.03" diaginertia="1e-5 1e-5 1e-5"/>
                        <geom name="peg_head_vis" class="visual" type="cylinder" fromto="0 0 0.04 0 0 0.06" size="0.016" rgba="0.15 0.15 0.15 1"/>
                        <geom name="peg_cap_vis" class="visual" type="cylinder" fromto="0 0 0.034 0 0 0.042" size="0.012" rgba="0.85 0.05 0.05 1"/>
                        <geom name="peg_shaft_vis" class="visual" type="capsule" fromto="0 0 0.065 0 0 0.1" size="0.0095" rgba="0.15 0.15 0.15 1"/>
                        <geom name="peg_head" class="collision" type="box" pos="0 0 0.05" size="0.015 0.015 0.01"/>
                        <geom name="peg_shaft" class="collision" type="capsule" fromto="0 0 0.065 0 0 0.1" size="0.0095"/>
                        <site name="peg_tip" pos="0 0 0.1095" size="0.003" rgba="1 0 0 0.8" group="4"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="hand" mocap="true" pos="0.32 0 0.3">
      <geom name="hand_vis" type="sphere" size="0.012" contype="0" conaffinity="0" group="4"
            rgba="1 0.5 0.2 0.5"/>
    </body>
  </worldbody>

  <equality>
    <!-- the operator's hand: a soft spring-damper between the mocap body and the tcp frame -->
    <weld name="hand_weld" body1="hand" body2="gripper" relpose="0 0 -0.05 1 0 0 0"
          solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2" torquescale="1" active="false"/>
  </equality>

  <actuator>
    <position name="p_1" joint="yumi_joint_1_l" kp="500" forcerange="-30 30"/>
    <position name="p_2" joint="yumi_joint_2_l" kp="600" forcerange="-30 30"/>
    <position name="p_7" joint="yumi_joint_7_l" kp="150" forcerange="-20 20"/>
    <position name="p_3" joint="yumi_joint_3_l" kp="300" forcerange="-20 20"/>
    <position name="p_4" joint="yumi_joint_4_l" kp="35" forcerange="-8 8"/>
    <position name="p_5" joint="yumi_joint_5_l" kp="35" forcerange="-8 8"/>
    <position name="p_6" joint="yumi_joint_6_l" kp="25" forcerange="-5 5"/>
    <velocity name="v_1" joint="yumi_joint_1_l" kv="20" forcerange="-30 30"/>
    <velocity name="v_2" joint="yumi_joint_2_l" kv="25" forcerange="-30 30"/>
    <velocity name="v_7" joint="yumi_joint_7_l" kv="6" forcerange="-20 20"/>
    <velocity name="v_3" joint="yumi_joint_3_l" kv="12" forcerange="-20 20"/>
    <velocity name="v_4" joint="yumi_joint_4_l" kv="1.3" forcerange="-8 8"/>
    <velocity name="v_5" joint="yumi_joint_5_l" kv="1.4" forcerange="-8 8"/>
    <velocity name="v_6" joint="yumi_joint_6_l" kv="1.0" forcerange="-5 5"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 -0.6056 0 -1.6531 0 0.8828 0" ctrl="0 -0.6056 0 -1.6531 0 0.8828 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>

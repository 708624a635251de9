<!--
  Fetch mobile manipulator (arm, torso and parallel gripper), written for cvae-her from
  primitive geoms. Kinematic chain, joint axes, ranges, damping, armature and masses follow the
  numbers listed in assets/README.md (robot-facts A2-A3). The base, torso lift and head are
  fixed bodies here: in the reference their joints are held by dampings of 1e7-1e11 and never
  move, so they only cost solver time.
  Frames: the arm links extend along their local +x axis; the gripper closes along local y.
-->
<mujoco model="fetch">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="fetch">
      <joint armature="1" damping="50" frictionloss="0" stiffness="0"/>
      <!-- Links are visual only (they never reach the table in these tasks); the gripper
           palm and fingers carry the contacts. -->
      <geom contype="0" conaffinity="0" group="1" margin="0.001" solimp="0.99 0.99 0.01"
            solref="0.01 1" rgba="0.92 0.92 0.92 1"/>
      <default class="fetch_grey">
        <geom rgba="0.356 0.361 0.376 1"/>
      </default>
      <default class="fetch_blue">
        <geom rgba="0.086 0.506 0.767 1"/>
      </default>
      <default class="fetch_gripper">
        <geom type="box" contype="1" conaffinity="1" group="0" condim="4" margin="0.001"
              rgba="0.356 0.361 0.376 1"/>
        <joint type="slide" limited="true" armature="100" damping="1000"
               solimplimit="0.99 0.999 0.01" solreflimit="0.01 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_link" childclass="fetch">
      <geom name="base" type="cylinder" size="0.28 0.18" pos="-0.05 0 0.18" mass="70.1294"/>
      <geom name="base_bumper" class="fetch_grey" type="cylinder" size="0.285 0.02" pos="-0.05 0 0.04"
            mass="0.001"/>
      <body name="torso_fixed_link" pos="-0.0869 0 0.3774">
        <geom name="torso_fixed" class="fetch_grey" type="box" size="0.11 0.17 0.06" pos="0 0 -0.03"
              mass="13.2775"/>
      </body>
      <!-- torso_lift_joint sits at 0 in the reference (below its 0.0386 lower limit, held by
           damping 1e7): a fixed body at that height. -->
      <body name="torso_lift_link" pos="-0.0869 0 0.3774">
        <geom name="torso_lift" type="box" size="0.09 0.15 0.3" pos="0 0 0.3" mass="10.7796"/>
        <body name="head_pan_link" pos="0.0531 0 0.603">
          <geom name="head_pan" class="fetch_grey" type="box" size="0.09 0.12 0.04" pos="0.02 0 0.03"
                mass="2.2556"/>
          <body name="head_tilt_link" pos="0.1425 0 0.058">
            <geom name="head_tilt" class="fetch_blue" type="box" size="0.05 0.13 0.05" pos="0 0 0.02"
                  mass="0.9087"/>
          </body>
        </body>
        <body name="shoulder_pan_link" pos="0.1195 0 0.3486">
          <joint name="shoulder_pan_joint" type="hinge" axis="0 0 1" range="-1.6056 1.6056"/>
          <geom name="shoulder_pan" class="fetch_blue" type="capsule" size="0.06"
                fromto="0 0 0 0.117 0 0.06" mass="2.5587"/>
          <body name="shoulder_lift_link" pos="0.117 0 0.06">
            <joint name="shoulder_lift_joint" type="hinge" axis="0 1 0" range="-1.221 1.518"/>
            <geom name="shoulder_lift" type="capsule" size="0.055" fromto="0 0 0 0.219 0 0"
                  mass="2.6615"/>
            <body name="upperarm_roll_link" pos="0.219 0 0">
              <joint name="upperarm_roll_joint" type="hinge" axis="1 0 0" limited="false"/>
              <geom name="upperarm_roll" class="fetch_blue" type="capsule" size="0.05"
                    fromto="0 0 0 0.133 0 0" mass="2.3311"/>
              <body name="elbow_flex_link" pos="0.133 0 0">
                <joint name="elbow_flex_joint" type="hinge" axis="0 1 0" range="-2.251 2.251"/>
                <geom name="elbow_flex" type="capsule" size="0.05" fromto="0 0 0 0.197 0 0"
                      mass="2.1299"/>
                <body name="forearm_roll_link" pos="0.197 0 0">
                  <joint name="forearm_roll_joint" type="hinge" axis="1 0 0" limited="false"
                         damping="3.5247" armature="2.7538" stiffness="10"/>
                  <geom name="forearm_roll" class="fetch_blue" type="capsule" size="0.045"
                        fromto="0 0 0 0.1245 0 0" mass="1.6563"/>
                  <body name="wrist_flex_link" pos="0.1245 0 0">
                    <joint name="wrist_flex_joint" type="hinge" axis="0 1 0" range="-2.16 2.16"/>
                    <geom name="wrist_flex" type="capsule" size="0.045" fromto="0 0 0 0.1385 0 0"
                          mass="1.725"/>
                    <body name="wrist_roll_link" pos="0.1385 0 0">
                      <joint name="wrist_roll_joint" type="hinge" axis="1 0 0" limited="false"/>
                      <geom name="wrist_roll" class="fetch_blue" type="cylinder" size="0.04"
                            fromto="0 0 0 0.07 0 0" mass="0.1354"/>
                      <body name="gripper_link" pos="0.1664 0 0">
                        <!-- The palm stays behind the fingers (local x < -0.04) so a grasped
                             5 cm block never touches it. -->
                        <geom name="gripper_palm" class="fetch_gripper" size="0.03 0.06 0.035"
                              pos="-0.07 0 0" mass="1.5175"/>
                        <site name="grip" pos="0.02 0 0" size="0.02" rgba="1 0 0 0" group="5"/>
                        <body name="r_gripper_finger_link" pos="0 0.0159 0" childclass="fetch_gripper">
                          <joint name="r_gripper_finger_joint" axis="0 1 0" range="0 0.05"/>
                          <inertial pos="0 0 0" mass="4" diaginertia="0.1 0.1 0.1"/>
                          <geom name="r_finger" size="0.0385 0.007 0.0135" pos="0 -0.008 0"
                                friction="1 0.05 0.01"/>
                        </body>
                        <body name="l_gripper_finger_link" pos="0 -0.0159 0" childclass="fetch_gripper">
                          <joint name="l_gripper_finger_joint" axis="0 -1 0" range="0 0.05"/>
                          <inertial pos="0 0 0" mass="4" diaginertia="0.1 0.1 0.1"/>
                          <geom name="l_finger" size="0.0385 0.007 0.0135" pos="0 0.008 0"
                                friction="1 0.05 0.01"/>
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
    </body>
  </worldbody>

  <contact>
    <exclude body1="r_gripper_finger_link" body2="l_gripper_finger_link"/>
  </contact>

  <actuator>
    <!-- Position servos on the fingers; ctrl is the finger opening target in metres. -->
    <position name="r_gripper_finger" joint="r_gripper_finger_joint" kp="30000" ctrlrange="0 0.2"/>
    <position name="l_gripper_finger" joint="l_gripper_finger_joint" kp="30000" ctrlrange="0 0.2"/>
  </actuator>

  <sensor>
    <framelinvel name="grip_linvel" objtype="site" objname="grip"/>
  </sensor>
</mujoco>

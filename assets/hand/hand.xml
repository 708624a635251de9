<!--
  Shadow Dexterous Hand (24 joints, 20 position actuators), written for cvae-her from primitive
  geoms. Body offsets, joint axes and ranges, masses, collision shapes, the coupling of each
  finger's two distal joints and the actuators follow the numbers listed in assets/README.md
  (robot-facts B3-B6). The forearm's convex mesh is replaced by a visual capsule.
  Frames: the palm's local -y is the palm normal; fingers extend along local +z.
-->
<mujoco model="shadow_hand">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="hand">
      <joint limited="true" damping="0.1" armature="0.001" margin="0.01" frictionloss="0.001"/>
      <geom friction="1 0.005 0.001" condim="3" margin="0.0005" contype="0" conaffinity="0"
            group="1" rgba="0.75 0.75 0.78 1"/>
      <position ctrllimited="true" forcelimited="true"/>
      <!-- Hand geoms collide with objects (conaffinity 1 there) but not with each other. -->
      <default class="hand_collision">
        <geom contype="1" conaffinity="0" group="0" rgba="0.3 0.32 0.36 1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="mount" childclass="hand">
      <inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>
      <body name="forearm" pos="0 0.01 0">
        <geom name="V_forearm" type="capsule" size="0.035" fromto="0 0 0.02 0 0 0.2" mass="4"
              rgba="0.15 0.15 0.17 1"/>
        <body name="wrist" pos="0 0 0.256">
          <joint name="WRJ1" axis="0 1 0" range="-0.489 0.14" damping="0.5" armature="0.005"/>
          <geom name="C_wrist" class="hand_collision" type="capsule" size="0.015"
                fromto="0 -0.01 0 0 0.01 0" mass="0.3"/>
          <body name="palm" pos="0 0 0.034">
            <joint name="WRJ0" axis="1 0 0" range="-0.698 0.489" damping="0.5" armature="0.005"/>
            <geom name="C_palm0" class="hand_collision" type="box" size="0.032 0.0111 0.049"
                  pos="0.011 0 0.038" mass="0.25"/>
            <geom name="C_palm1" class="hand_collision" type="box" size="0.011 0.0111 0.025"
                  pos="-0.032 0 0.014" mass="0.05"/>
          <body name="ffknuckle" pos="0.033 0 0.095">
            <inertial pos="0 0 0" mass="0.008" diaginertia="1e-6 1e-6 1e-6"/>
            <joint name="FFJ3" axis="0 1 0" range="-0.349 0.349"/>
            <body name="ffproximal" pos="0 0 0">
              <joint name="FFJ2" axis="1 0 0" range="0 1.571"/>
              <geom name="C_ffproximal" class="hand_collision" type="capsule" size="0.01" fromto="0 0 0 0 0 0.045" mass="0.014"/>
              <body name="ffmiddle" pos="0 0 0.045">
                <joint name="FFJ1" axis="1 0 0" range="0 1.571"/>
                <geom name="C_ffmiddle" class="hand_collision" type="capsule" size="0.00805" fromto="0 0 0 0 0 0.025" mass="0.012"/>
                <body name="ffdistal" pos="0 0 0.025">
                  <joint name="FFJ0" axis="1 0 0" range="0 1.571"/>
                  <geom name="C_ffdistal" class="hand_collision" type="capsule" size="0.00705" fromto="0 0 0 0 0 0.024" condim="4" mass="0.01"/>
                  <site name="fftip" pos="0 0 0.026" size="0.005" rgba="0.9 0.2 0.2 0" group="5"/>
                </body>
              </body>
            </body>
          </body>
          <body name="mfknuckle" pos="0.011 0 0.099">
            <inertial pos="0 0 0" mass="0.008" diaginertia="1e-6 1e-6 1e-6"/>
            <joint name="MFJ3" axis="0 1 0" range="-0.349 0.349"/>
            <body name="mfproximal" pos="0 0 0">
              <joint name="MFJ2" axis="1 0 0" range="0 1.571"/>
              <geom name="C_mfproximal" class="hand_collision" type="capsule" size="0.01" fromto="0 0 0 0 0 0.045" mass="0.014"/>
              <body name="mfmiddle" pos="0 0 0.045">
                <joint name="MFJ1" axis="1 0 0" range="0 1.571"/>
                <geom name="C_mfmiddle" class="hand_collision" type="capsule" size="0.00805" fromto="0 0 0 0 0 0.025" mass="0.012"/>
                <body name="mfdistal" pos="0 0 0.025">
                  <joint name="MFJ0" axis="1 0 0" range="0 1.571"/>
                  <geom name="C_mfdistal" class="hand_collision" type="capsule" size="0.00705" fromto="0 0 0 0 0 0.024" condim="4" mass="0.01"/>
                  <site name="mftip" pos="0 0 0.026" size="0.005" rgba="0.9 0.2 0.2 0" group="5"/>
                </body>
              </body>
            </body>
          </body>
          <body name="rfknuckle" pos="-0.011 0 0.095">
            <inertial pos="0 0 0" mass="0.008" diaginertia="1e-6 1e-6 1e-6"/>
            <joint name="RFJ3" axis="0 1 0" range="-0.349 0.349"/>
            <body name="rfproximal" pos="0 0 0">
              <joint name="RFJ2" axis="1 0 0" range="0 1.571"/>
              <geom name="C_rfproximal" class="hand_collision" type="capsule" size="0.01" fromto="0 0 0 0 0 0.045" mass="0.014"/>
              <body name="rfmiddle" pos="0 0 0.045">
                <joint name="RFJ1" axis="1 0 0" range="0 1.571"/>
                <geom name="C_rfmiddle" class="hand_collision" type="capsule" size="0.00805" fromto="0 0 0 0 0 0.025" mass="0.012"/>
                <body name="rfdistal" pos="0 0 0.025">
                  <joint name="RFJ0" axis="1 0 0" range="0 1.571"/>
                  <geom name="C_rfdistal" class="hand_collision" type="capsule" size="0.00705" fromto="0 0 0 0 0 0.024" condim="4" mass="0.01"/>
                  <site name="rftip" pos="0 0 0.026" size="0.005" rgba="0.9 0.2 0.2 0" group="5"/>
                </body>
              </body>
            </body>
          </body>
          <body name="lfmetacarpal" pos="-0.017 0 0.044">
            <joint name="LFJ4" axis="0.571 0 0.821" range="0 0.785"/>
            <geom name="C_lfmetacarpal" class="hand_collision" type="box" size="0.0095 0.0111 0.025" pos="-0.0165 0 0.01" mass="0.075"/>
            <body name="lfknuckle" pos="-0.017 0 0.044">
              <inertial pos="0 0 0" mass="0.008" diaginertia="1e-6 1e-6 1e-6"/>
              <joint name="LFJ3" axis="0 1 0" range="-0.349 0.349"/>
              <body name="lfproximal" pos="0 0 0">
                <joint name="LFJ2" axis="1 0 0" range="0 1.571"/>
                <geom name="C_lfproximal" class="hand_collision" type="capsule" size="0.01" fromto="0 0 0 0 0 0.045" mass="0.014"/>
                <body name="lfmiddle" pos="0 0 0.045">
                  <joint name="LFJ1" axis="1 0 0" range="0 1.571"/>
                  <geom name="C_lfmiddle" class="hand_collision" type="capsule" size="0.00805" fromto="0 0 0 0 0 0.025" mass="0.012"/>
                  <body name="lfdistal" pos="0 0 0.025">
                    <joint name="LFJ0" axis="1 0 0" range="0 1.571"/>
                    <geom name="C_lfdistal" class="hand_collision" type="capsule" size="0.00705" fromto="0 0 0 0 0 0.024" condim="4" mass="0.01"/>
                    <site name="lftip" pos="0 0 0.026" size="0.005" rgba="0.9 0.2 0.2 0" group="5"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
          <body name="thbase" pos="0.034 -0.009 0.029" axisangle="0 1 0 0.785">
            <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
            <joint name="THJ4" axis="0 0 -1" range="-1.047 1.047"/>
            <body name="thproximal" pos="0 0 0">
              <joint name="THJ3" axis="1 0 0" range="0 1.222"/>
              <geom name="C_thproximal" class="hand_collision" type="capsule" size="0.013" fromto="0 0 0 0 0 0.038" mass="0.016"/>
              <body name="thhub" pos="0 0 0.038">
                <inertial pos="0 0 0" mass="0.002" diaginertia="1e-7 1e-7 1e-7"/>
                <joint name="THJ2" axis="1 0 0" range="-0.209 0.209"/>
                <body name="thmiddle" pos="0 0 0">
                  <joint name="THJ1" axis="0 1 0" range="-0.524 0.524"/>
                  <geom name="C_thmiddle" class="hand_collision" type="capsule" size="0.011" fromto="0 0 0 0 0 0.032" mass="0.016"/>
                  <body name="thdistal" pos="0 0 0.032">
                    <joint name="THJ0" axis="0 1 0" range="-1.571 0"/>
                    <geom name="C_thdistal" class="hand_collision" type="capsule" size="0.00918" fromto="0 0 0 0 0 0.026" condim="4" mass="0.016"/>
                    <site name="thtip" pos="0 0 0.0275" size="0.005" rgba="0.9 0.2 0.2 0" group="5"/>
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
    <!-- Hand geoms do not collide with each other (conaffinity 0) except these 19 pairs:
         neighbouring fingertips, thumb against the fingers, thumb against the palm
         (robot-facts B2 gives the count and condim 1; the choice of pairs is ours). -->
    <pair geom1="C_ffdistal" geom2="C_mfdistal" condim="1"/>
    <pair geom1="C_mfdistal" geom2="C_rfdistal" condim="1"/>
    <pair geom1="C_rfdistal" geom2="C_lfdistal" condim="1"/>
    <pair geom1="C_thdistal" geom2="C_ffdistal" condim="1"/>
    <pair geom1="C_thdistal" geom2="C_ffmiddle" condim="1"/>
    <pair geom1="C_thdistal" geom2="C_mfdistal" condim="1"/>
    <pair geom1="C_thdistal" geom2="C_mfmiddle" condim="1"/>
    <pair geom1="C_thdistal" geom2="C_rfdistal" condim="1"/>
    <pair geom1="C_thdistal" geom2="C_rfmiddle" condim="1"/>
    <pair geom1="C_thdistal" geom2="C_lfdistal" condim="1"/>
    <pair geom1="C_thdistal" geom2="C_lfmiddle" condim="1"/>
    <pair geom1="C_thmiddle" geom2="C_ffdistal" condim="1"/>
    <pair geom1="C_thmiddle" geom2="C_mfdistal" condim="1"/>
    <pair geom1="C_thmiddle" geom2="C_rfdistal" condim="1"/>
    <pair geom1="C_thmiddle" geom2="C_lfdistal" condim="1"/>
    <pair geom1="C_palm0" geom2="C_thdistal" condim="1"/>
    <pair geom1="C_palm0" geom2="C_thmiddle" condim="1"/>
    <pair geom1="C_palm1" geom2="C_thmiddle" condim="1"/>
    <pair geom1="C_palm1" geom2="C_thdistal" condim="1"/>
  </contact>
  <tendon>
    <!-- Couples each finger's distal joint (J0) to its middle joint (J1): the length
         0.00705 J0 - 0.00805 J1 stays within +-0.001 (robot-facts B5). -->
    <fixed name="T_FFJ1c" limited="true" range="-0.001 0.001">
      <joint joint="FFJ0" coef="0.00705"/>
      <joint joint="FFJ1" coef="-0.00805"/>
    </fixed>
    <fixed name="T_MFJ1c" limited="true" range="-0.001 0.001">
      <joint joint="MFJ0" coef="0.00705"/>
      <joint joint="MFJ1" coef="-0.00805"/>
    </fixed>
    <fixed name="T_RFJ1c" limited="true" range="-0.001 0.001">
      <joint joint="RFJ0" coef="0.00705"/>
      <joint joint="RFJ1" coef="-0.00805"/>
    </fixed>
    <fixed name="T_LFJ1c" limited="true" range="-0.001 0.001">
      <joint joint="LFJ0" coef="0.00705"/>
      <joint joint="LFJ1" coef="-0.00805"/>
    </fixed>
  </tendon>
  <actuator>
    <position name="A_WRJ1" joint="WRJ1" ctrlrange="-0.489 0.14" kp="5" forcerange="-4.785 4.785"/>
    <position name="A_WRJ0" joint="WRJ0" ctrlrange="-0.698 0.489" kp="5" forcerange="-2.175 2.175"/>
    <position name="A_FFJ3" joint="FFJ3" ctrlrange="-0.349 0.349" kp="1" forcerange="-0.9 0.9"/>
    <position name="A_FFJ2" joint="FFJ2" ctrlrange="0 1.571" kp="1" forcerange="-0.9 0.9"/>
    <position name="A_FFJ1" joint="FFJ1" ctrlrange="0 1.571" kp="1" forcerange="-0.7245 0.7245"/>
    <position name="A_MFJ3" joint="MFJ3" ctrlrange="-0.349 0.349" kp="1" forcerange="-0.9 0.9"/>
    <position name="A_MFJ2" joint="MFJ2" ctrlrange="0 1.571" kp="1" forcerange="-0.9 0.9"/>
    <position name="A_MFJ1" joint="MFJ1" ctrlrange="0 1.571" kp="1" forcerange="-0.7245 0.7245"/>
    <position name="A_RFJ3" joint="RFJ3" ctrlrange="-0.349 0.349" kp="1" forcerange="-0.9 0.9"/>
    <position name="A_RFJ2" joint="RFJ2" ctrlrange="0 1.571" kp="1" forcerange="-0.9 0.9"/>
    <position name="A_RFJ1" joint="RFJ1" ctrlrange="0 1.571" kp="1" forcerange="-0.7245 0.7245"/>
    <position name="A_LFJ4" joint="LFJ4" ctrlrange="0 0.785" kp="1" forcerange="-0.9 0.9"/>
    <position name="A_LFJ3" joint="LFJ3" ctrlrange="-0.349 0.349" kp="1" forcerange="-0.9 0.9"/>
    <position name="A_LFJ2" joint="LFJ2" ctrlrange="0 1.571" kp="1" forcerange="-0.9 0.9"/>
    <position name="A_LFJ1" joint="LFJ1" ctrlrange="0 1.571" kp="1" forcerange="-0.7245 0.7245"/>
    <position name="A_THJ4" joint="THJ4" ctrlrange="-1.047 1.047" kp="1" forcerange="-2.3722 2.3722"/>
    <position name="A_THJ3" joint="THJ3" ctrlrange="0 1.222" kp="1" forcerange="-1.45 1.45"/>
    <position name="A_THJ2" joint="THJ2" ctrlrange="-0.209 0.209" kp="1" forcerange="-0.99 0.99"/>
    <position name="A_THJ1" joint="THJ1" ctrlrange="-0.524 0.524" kp="1" forcerange="-0.99 0.99"/>
    <position name="A_THJ0" joint="THJ0" ctrlrange="-1.571 0" kp="1" forcerange="-0.81 0.81"/>
  </actuator>
</mujoco>

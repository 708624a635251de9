<!--
  The scene of the hand tasks, written for cvae-her: floor, lights and the reference camera
  (distance 0.5, azimuth 55 deg, elevation -25 deg, look-at (1, 0.96, 0.14); robot-facts B1).
-->
<mujoco model="hand_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" iterations="20">
    <flag warmstart="enable"/>
  </option>
  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.45 0.55 0.65" rgb2="0.1 0.12 0.15"
             width="256" height="256"/>
    <texture name="floor_grid" type="2d" builtin="checker" rgb1="0.32 0.34 0.36" rgb2="0.26 0.28 0.3"
             width="256" height="256"/>
    <material name="floor" texture="floor_grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light name="top" directional="true" pos="1 1 4" dir="0 0 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" pos="1 1 0" size="1 1 1" material="floor"/>
    <camera name="front" pos="0.7401 0.5888 0.3513" xyaxes="0.8192 -0.5736 0 0.2424 0.3462 0.9063"
            fovy="45"/>
  </worldbody>
</mujoco>

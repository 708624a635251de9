<!--
  The table-top scene of the Fetch tasks, written for cvae-her: floor, table, light and the
  two cameras. Sizes and positions are those of the reference scene (assets/README.md).
-->
<mujoco model="fetch_scene">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002">
    <flag warmstart="enable"/>
  </option>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <quality shadowsize="4096"/>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.45 0.55 0.65" rgb2="0.1 0.12 0.15"
             width="256" height="256"/>
    <texture name="floor_grid" type="2d" builtin="checker" rgb1="0.32 0.34 0.36" rgb2="0.26 0.28 0.3"
             width="256" height="256"/>
    <material name="floor" texture="floor_grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="table" rgba="0.62 0.5 0.38 1" specular="0.2"/>
  </asset>
  <worldbody>
    <light name="top" directional="true" pos="0 0 4" dir="0 0 -1" diffuse="0.6 0.6 0.6"
           castshadow="true"/>
    <geom name="floor" type="plane" pos="0.8 0.75 0" size="0.85 0.7 1" condim="3" material="floor"/>
    <!-- Top face at z = 0.4. -->
    <geom name="table" type="box" pos="1.3 0.75 0.2" size="0.25 0.35 0.2" material="table"/>
    <!-- The reference view: distance 2.5, azimuth 132 deg, elevation -14 deg,
         look-at (1.3, 0.75, 0.55); position and axes derived from those four numbers. -->
    <camera name="front" pos="2.9231 -1.0527 1.1548" xyaxes="0.7431 0.6691 0 -0.1619 0.1798 0.9703"
            fovy="45"/>
    <!-- A closer view of the table for videos: distance 1.1, azimuth 150, elevation -25. -->
    <camera name="close" pos="2.1634 0.2515 0.9649" xyaxes="0.5 0.866 0 -0.366 0.2113 0.9063"
            fovy="45"/>
    <camera name="top" pos="1.3 0.75 1.25" xyaxes="0 -1 0 1 0 0" fovy="50"/>
    <camera name="side" pos="1.3 -0.6 0.75" xyaxes="1 0 0 0 0.15 1" fovy="45"/>
  </worldbody>
</mujoco>

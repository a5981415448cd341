<mujoco model="hurex_knee_scene">
  <include file="hurex_knee.xml"/>

  <statistic center="0 0 0.6" extent="1.0"/>

  <visual>
    <global offwidth="1280" offheight="720" azimuth="90" elevation="-10"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light name="key_light" pos="0.6 -1.5 2.5" dir="-0.3 0.6 -1" directional="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane" contype="0" conaffinity="0"/>
    <geom name="trainer_post" type="box" pos="0 0.16 0.55" size="0.02 0.02 0.55" rgba="0.4 0.4 0.45 1" contype="0" conaffinity="0"/>
    <geom name="trainer_arm" type="box" pos="0 0.10 1.0" size="0.03 0.08 0.03" rgba="0.4 0.4 0.45 1" contype="0" conaffinity="0"/>
    <!-- Sagittal view: looks along +y at the leg (x forward to the right). -->
    <camera name="side" pos="0 -2.0 0.6" xyaxes="1 0 0 0 0 1" fovy="40"/>
    <camera name="three_quarter" pos="1.3 -1.5 1.1" xyaxes="0.76 0.65 0 -0.22 0.26 0.94" fovy="45"/>
    <camera name="knee_closeup" pos="0 -0.8 0.55" xyaxes="1 0 0 0 0 1" fovy="35"/>
  </worldbody>
</mujoco>

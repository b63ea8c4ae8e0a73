<!-- Underwater environment of the AUV models: blue-green water (skybox, haze and fog), light,
     and a visual seabed 3 m below the start. The paper's helix spans x, y in [-2.5, 2.5] m and
     z from 0 to +6 m over 60 s, so the seabed never obstructs the run. Nothing here collides
     (contacts are disabled in auv_common.xml and every geom has contype = conaffinity = 0). -->
<mujoco>
  <statistic center="0 0 1" extent="4" meansize="0.1"/>

  <visual>
    <headlight diffuse="0.5 0.55 0.6" ambient="0.25 0.3 0.35" specular="0 0 0"/>
    <rgba haze="0.05 0.25 0.35 1" fog="0.05 0.25 0.35 1"/>
    <map fogstart="6" fogend="30" znear="0.02" zfar="60"/>
    <global azimuth="150" elevation="-15" offwidth="1280" offheight="720"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture name="water" type="skybox" builtin="gradient" rgb1="0.1 0.4 0.55"
             rgb2="0.0 0.06 0.12" width="512" height="3072"/>
    <texture name="seabed" type="2d" builtin="checker" mark="edge" rgb1="0.55 0.5 0.36"
             rgb2="0.48 0.44 0.32" markrgb="0.62 0.58 0.45" width="300" height="300"/>
    <material name="seabed" texture="seabed" texuniform="true" texrepeat="4 4"
              reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 12" dir="0 0 -1" directional="true" diffuse="0.6 0.7 0.8"
           specular="0.2 0.2 0.2" castshadow="true"/>
    <light name="fill" pos="-4 4 6" dir="0.5 -0.5 -0.7" diffuse="0.2 0.3 0.35"
           castshadow="false"/>
    <geom name="seabed" type="plane" size="0 0 0.05" pos="0 0 -3" material="seabed"
          contype="0" conaffinity="0" group="0"/>
  </worldbody>
</mujoco>

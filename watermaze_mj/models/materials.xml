<!-- Named materials: every colour in the maze is defined once, here.
     Panels are emissive and matte so that they render as flat colours that
     perception's HSV classes (perception/colours.py) recognise. -->
<mujoco model="materials">
  <asset>
    <material name="panel_green" rgba="0.10 0.75 0.15 1" emission="1" specular="0" shininess="0" reflectance="0"/>
    <material name="panel_yellow" rgba="0.90 0.85 0.10 1" emission="1" specular="0" shininess="0" reflectance="0"/>
    <material name="panel_blue" rgba="0.10 0.25 0.90 1" emission="1" specular="0" shininess="0" reflectance="0"/>
    <material name="panel_red" rgba="0.90 0.10 0.10 1" emission="1" specular="0" shininess="0" reflectance="0"/>
    <material name="wall" rgba="0.62 0.62 0.60 1" specular="0" shininess="0" reflectance="0"/>
    <material name="floor" rgba="0.35 0.36 0.38 1" specular="0" shininess="0" reflectance="0"/>
    <material name="platform" rgba="0.95 0.95 0.95 0.35" specular="0" shininess="0" reflectance="0"/>
    <material name="chassis" rgba="0.20 0.20 0.22 1" specular="0" shininess="0" reflectance="0"/>
    <material name="wheel" rgba="0.08 0.08 0.08 1" specular="0" shininess="0" reflectance="0"/>
    <material name="caster" rgba="0.50 0.50 0.50 1" specular="0" shininess="0" reflectance="0"/>
    <material name="marker" rgba="0.95 0.95 0.95 1" specular="0" shininess="0" reflectance="0"/>
  </asset>
</mujoco>

<!-- The water maze: the room and the robot, with render settings fast on
     software OpenGL (no shadows, no multisampling: docs/ARCHITECTURE.md,
     "Rendering facts the code relies on"). -->
<mujoco model="watermaze">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" integrator="implicitfast" cone="elliptic"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.15 0.17 1"/>
    <map znear="0.01" zfar="50"/>
  </visual>
  <include file="materials.xml"/>
  <include file="room.xml"/>
  <include file="robot.xml"/>
</mujoco>

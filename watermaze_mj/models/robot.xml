<!-- A differential-drive robot: free-joint chassis, two wheels on velocity
     servos, two low-friction casters, three 60 degree cameras (left, forward,
     right) at 0.40 m, a laser range finder as a fan of rangefinder sensors, and
     a platform sensor. The body frame: x forward, y left, z up, origin on the
     floor under the wheel axle (the robot's centre). -->
<mujoco model="diffbot">
  <default>
    <default class="diffbot">
      <!-- collision bits: 1 = touches the floor (wheels, casters), 2 = touches the walls (chassis) -->
      <geom contype="1" conaffinity="1" group="2" condim="3"/>
      <default class="wheel">
        <joint type="hinge" axis="0 1 0" armature="0.001" damping="0.0"/>
        <!-- the wheel collides as a sphere (one cheap, exact contact with the floor); its cylinder is drawn -->
        <geom type="sphere" size="0.05" material="wheel" friction="1.2 0.005 0.0001" mass="0.2" group="3"/>
        <default class="wheel_visual">
          <geom type="cylinder" size="0.05 0.015" zaxis="0 1 0" contype="0" conaffinity="0" mass="0" group="2"/>
        </default>
      </default>
      <default class="caster">
        <geom type="sphere" size="0.02" material="caster" friction="0.0 0.0 0.0" priority="1" mass="0.05"/>
      </default>
      <default class="rangefinder">
        <site type="sphere" size="0.005" group="5"/>
      </default>
      <default class="camera">
        <!-- fovy is VERTICAL: 2 atan(tan(30 deg) * 120 / 160) = 46.8264 deg gives 60 deg horizontally;
             watermaze_mj.world sets it from the configured image size -->
        <camera fovy="46.8264"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="robot" pos="5 4 0" childclass="diffbot">
      <freejoint name="root"/>
      <geom name="chassis" type="cylinder" size="0.17 0.04" pos="0 0 0.09" material="chassis" mass="2.0" contype="2" conaffinity="2"/>
      <geom name="heading_marker" type="box" size="0.06 0.02 0.005" pos="0.09 0 0.135" material="marker" contype="0" conaffinity="0" mass="0.001"/>
      <site name="centre" pos="0 0 0" size="0.01" group="5"/>
      <geom name="caster_front" class="caster" pos="0.13 0 0.02"/>
      <geom name="caster_back" class="caster" pos="-0.13 0 0.02"/>

      <body name="left_wheel" pos="0 0.125 0.05">
        <joint name="left_wheel" class="wheel"/>
        <geom name="left_wheel" class="wheel"/>
        <geom name="left_wheel_visual" class="wheel_visual"/>
      </body>
      <body name="right_wheel" pos="0 -0.125 0.05">
        <joint name="right_wheel" class="wheel"/>
        <geom name="right_wheel" class="wheel"/>
        <geom name="right_wheel_visual" class="wheel_visual"/>
      </body>

      <!-- Cameras look along -z of their frame; xyaxes = "sin(a) -cos(a) 0  0 0 1" looks along yaw a. -->
      <camera name="cam_left" class="camera" pos="0 0 0.40" xyaxes="0.866025 -0.5 0 0 0 1"/>
      <camera name="cam_forward" class="camera" pos="0 0 0.40" xyaxes="0 -1 0 0 0 1"/>
      <camera name="cam_right" class="camera" pos="0 0 0.40" xyaxes="-0.866025 -0.5 0 0 0 1"/>

      <!-- The laser range finder: rays along each site's +z, every 10 degrees from
           -90 (right) to +90 (left), at 0.30 m. watermaze_mj.world rebuilds the fan
           from the config; these are its defaults. -->
      <site name="laser_00" class="rangefinder" pos="0 0 0.3" zaxis="0 -1 0"/>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_wheel" joint="left_wheel" kv="0.2" forcerange="-0.6 0.6" ctrlrange="-40 40"/>
    <velocity name="right_wheel" joint="right_wheel" kv="0.2" forcerange="-0.6 0.6" ctrlrange="-40 40"/>
  </actuator>

  <sensor>
    <rangefinder name="laser_00" site="laser_00"/>
    <!-- the robot's centre in the platform's frame (metres): the infrared "on platform" sensor reads its xy norm -->
    <framepos name="platform_pos" objtype="site" objname="centre" reftype="site" refname="platform"/>
    <framepos name="robot_pos" objtype="site" objname="centre"/>
  </sensor>
</mujoco>

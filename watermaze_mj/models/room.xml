<!-- The room of Busch et al. (ICRA 2007): 10 m (x, east) by 8 m (y, north),
     origin at the south-west corner, 18 coloured panels on the walls and a
     hidden platform of radius 0.8 m.

     The panels below are the defaults of watermaze_mj/default.toml;
     watermaze_mj.world rebuilds them (and moves the platform) from the config
     with mujoco.MjSpec, and a test checks that the defaults here and there agree. -->
<mujoco model="room">
  <default>
    <default class="wall">
      <geom type="box" material="wall" contype="2" conaffinity="2" group="0"/>
    </default>
    <default class="panel">
      <!-- 2 mm thick, from z = 0.25 to 1.05 m, 1 mm off the wall, no collision -->
      <geom type="box" contype="0" conaffinity="0" group="1"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" directional="true" pos="5 4 6" dir="0.2 0.3 -1" diffuse="0.5 0.5 0.5" ambient="0.35 0.35 0.35" specular="0 0 0" castshadow="false"/>
    <geom name="floor" type="plane" pos="5 4 0" size="5 4 10" material="floor" contype="1" conaffinity="1" group="0"/>

    <body name="walls">
      <geom name="wall_north" class="wall" pos="5 8.05 0.75" size="5.1 0.05 0.75"/>
      <geom name="wall_south" class="wall" pos="5 -0.05 0.75" size="5.1 0.05 0.75"/>
      <geom name="wall_east" class="wall" pos="10.05 4 0.75" size="0.05 4 0.75"/>
      <geom name="wall_west" class="wall" pos="-0.05 4 0.75" size="0.05 4 0.75"/>
    </body>

    <body name="panels">
      <geom name="panel_north_0" class="panel" material="panel_green" pos="1 7.999 0.65" size="0.3 0.001 0.4"/>
      <geom name="panel_north_1" class="panel" material="panel_green" pos="2.9 7.999 0.65" size="0.6 0.001 0.4"/>
      <geom name="panel_north_2" class="panel" material="panel_green" pos="5 7.999 0.65" size="0.4 0.001 0.4"/>
      <geom name="panel_north_3" class="panel" material="panel_green" pos="7.1 7.999 0.65" size="0.5 0.001 0.4"/>
      <geom name="panel_north_4" class="panel" material="panel_green" pos="9 7.999 0.65" size="0.25 0.001 0.4"/>
      <geom name="panel_east_0" class="panel" material="panel_yellow" pos="9.999 1.2 0.65" size="0.001 0.35 0.4"/>
      <geom name="panel_east_1" class="panel" material="panel_yellow" pos="9.999 3.2 0.65" size="0.001 0.55 0.4"/>
      <geom name="panel_east_2" class="panel" material="panel_yellow" pos="9.999 5 0.65" size="0.001 0.25 0.4"/>
      <geom name="panel_east_3" class="panel" material="panel_yellow" pos="9.999 6.8 0.65" size="0.001 0.45 0.4"/>
      <geom name="panel_south_0" class="panel" material="panel_blue" pos="0.9 0.001 0.65" size="0.4 0.001 0.4"/>
      <geom name="panel_south_1" class="panel" material="panel_blue" pos="2.5 0.001 0.65" size="0.25 0.001 0.4"/>
      <geom name="panel_south_2" class="panel" material="panel_blue" pos="4.1 0.001 0.65" size="0.55 0.001 0.4"/>
      <geom name="panel_south_3" class="panel" material="panel_blue" pos="5.7 0.001 0.65" size="0.3 0.001 0.4"/>
      <geom name="panel_south_4" class="panel" material="panel_blue" pos="7.3 0.001 0.65" size="0.45 0.001 0.4"/>
      <geom name="panel_south_5" class="panel" material="panel_blue" pos="8.9 0.001 0.65" size="0.35 0.001 0.4"/>
      <geom name="panel_west_0" class="panel" material="panel_red" pos="0.001 1.6 0.65" size="0.001 0.5 0.4"/>
      <geom name="panel_west_1" class="panel" material="panel_red" pos="0.001 4 0.65" size="0.001 0.3 0.4"/>
      <geom name="panel_west_2" class="panel" material="panel_red" pos="0.001 6.4 0.65" size="0.001 0.65 0.4"/>
    </body>

    <!-- The hidden platform: a site (never collides, never hit by the range
         finder) in group 4, which the robot's cameras do not draw. -->
    <body name="platform" pos="7.5 6.0 0">
      <site name="platform" type="cylinder" size="0.8 0.002" pos="0 0 0.002" material="platform" group="4"/>
    </body>

    <!-- Top-down view for videos and `watermaze render`: orthographic, 8.4 m tall. -->
    <camera name="overhead" pos="5 4 12" xyaxes="1 0 0 0 1 0" projection="orthographic" fovy="8.4"/>
  </worldbody>
</mujoco>

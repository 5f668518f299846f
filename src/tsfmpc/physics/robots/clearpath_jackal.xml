<!--
  A four-wheel skid-steer of Clearpath Jackal size on a flat floor, for
  tsfmpc.physics.

  Sources (named once here, quoted at each number below):
  [SPEC]    Clearpath Robotics, Jackal UGV specifications: weight 17 kg,
            maximum speed 2.0 m/s.
  [CONTROL] jackal/jackal, jackal_control/config/control.yaml: the base
            driver's limits, 2.0 m/s and 4.0 rad/s, and its skid-steer
            wheel_separation_multiplier 1.5.
  [URDF]    jackal/jackal, jackal_description/urdf/jackal.urdf.xacro:
            wheel radius 0.098 m, wheelbase 0.262 m, track 0.37559 m, wheel
            mass 0.477 kg, chassis 0.420 x 0.310 x 0.184 m, chassis mass
            16.523 kg with its inertia and centre of mass (0.012, 0.002,
            0.067) m, base_link 0.0655 m above the footprint.
  [MENAGERIE] google-deepmind/mujoco_menagerie, clearpath_jackal/jackal.xml:
            the same wheels, wheel inertia (0.0024, 0.0013, 0.0013) kg m^2,
            velocity actuators with a control range of +-26 rad/s.
  [TUNED]   not published: chosen in this file so that the model's top
            speed, turn rate and step response match [SPEC] and [CONTROL]
            (tests/test_physics.py prints by how much).

  Frame: the free body is base_footprint (on the floor, at the centre of the
  four wheels, x forward, z up).
-->
<mujoco model="clearpath_jackal">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic"/>

  <default>
    <!-- contact: time constant of 2 timesteps; an impedance that starts at 0
         and reaches 0.99 at 0.5 mm of penetration [TUNED]: with a stiffer
         contact a rigid four-wheel chassis skidding on the spot chatters
         between two diagonal wheels (statically indeterminate); the wheels
         sink 0.3 mm -->
    <geom solref="0.004 1" solimp="0 0.99 0.0005"/>
    <default class="tyre">
      <!-- the tyre's vertical compliance, a spring-damper between hub and
           floor: 20 kN/m (2 mm under a quarter of 17 kg) and 400 N s/m
           (damping ratio 0.7 on 4.25 kg) [TUNED]; it lets all four wheels
           carry load while the robot skids -->
      <joint type="slide" axis="0 0 1" stiffness="20000" damping="400"/>
    </default>
    <default class="wheel">
      <!-- rotor and gear inertia seen at the wheel, not published [TUNED] -->
      <joint type="hinge" axis="0 1 0" armature="0.01"/>
      <!-- sphere of the wheel radius 0.098 m [URDF]: one contact point per
           wheel; rubber on a hard floor mu = 1.0 [TUNED] -->
      <geom type="sphere" size="0.098" condim="3" friction="1.0 0.005 0.0001"
            rgba="0.15 0.15 0.15 1"/>
    </default>
  </default>

  <worldbody>
    <!-- condim 1: every contact takes the robot geom's condim (MuJoCo uses
         the larger of the two) -->
    <geom name="floor" type="plane" size="0 0 0.05" condim="1"
          friction="1.0 0.005 0.0001" rgba="0.8 0.8 0.8 1"/>
    <body name="base_footprint" pos="0 0 0">
      <freejoint name="root"/>
      <!-- chassis box 0.420 x 0.310 x 0.184 m, 0.092 m above base_link,
           which is 0.0655 m above the footprint [URDF] -->
      <geom name="chassis" type="box" size="0.210 0.155 0.092" pos="0 0 0.1575"
            mass="0" rgba="0.8 0.8 0 1"/>
      <!-- chassis mass: 17 kg [SPEC] less four wheels of 0.477 kg [URDF] =
           15.092 kg; centre of mass (0.012, 0.002, 0.0655 + 0.067) [URDF];
           inertia (0.3136, 0.3922, 0.4485) kg m^2 [URDF] scaled by
           15.092 / 16.523 -->
      <inertial pos="0.012 0.002 0.1325" mass="15.092"
                diaginertia="0.28644 0.35823 0.40966"/>
      <body name="wheel_front_left" pos="0.131 0.187795 0.098">
        <inertial pos="0 0 0" mass="0.477" diaginertia="0.0013 0.0024 0.0013"/>
        <joint name="tyre_front_left" class="tyre"/>
        <joint name="wheel_front_left" class="wheel"/>
        <geom name="wheel_front_left" class="wheel" mass="0"/>
      </body>
      <body name="wheel_front_right" pos="0.131 -0.187795 0.098">
        <inertial pos="0 0 0" mass="0.477" diaginertia="0.0013 0.0024 0.0013"/>
        <joint name="tyre_front_right" class="tyre"/>
        <joint name="wheel_front_right" class="wheel"/>
        <geom name="wheel_front_right" class="wheel" mass="0"/>
      </body>
      <body name="wheel_rear_left" pos="-0.131 0.187795 0.098">
        <inertial pos="0 0 0" mass="0.477" diaginertia="0.0013 0.0024 0.0013"/>
        <joint name="tyre_rear_left" class="tyre"/>
        <joint name="wheel_rear_left" class="wheel"/>
        <geom name="wheel_rear_left" class="wheel" mass="0"/>
      </body>
      <body name="wheel_rear_right" pos="-0.131 -0.187795 0.098">
        <inertial pos="0 0 0" mass="0.477" diaginertia="0.0013 0.0024 0.0013"/>
        <joint name="tyre_rear_right" class="tyre"/>
        <joint name="wheel_rear_right" class="wheel"/>
        <geom name="wheel_rear_right" class="wheel" mass="0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- wheel velocity loops: set point clamped to +-26 rad/s [MENAGERIE];
         gain 20 N m s and torque limit 20 N m [TUNED]: the torque limit gives
         10 m/s^2 (the friction limit mu g) and lets the robot turn on the
         spot at 4.0 rad/s [CONTROL]; left side first, the order of
         tsfmpc.physics.JACKAL's wheels -->
    <velocity name="wheel_front_left" joint="wheel_front_left" kv="20" ctrlrange="-26 26" forcerange="-20 20"/>
    <velocity name="wheel_rear_left" joint="wheel_rear_left" kv="20" ctrlrange="-26 26" forcerange="-20 20"/>
    <velocity name="wheel_front_right" joint="wheel_front_right" kv="20" ctrlrange="-26 26" forcerange="-20 20"/>
    <velocity name="wheel_rear_right" joint="wheel_rear_right" kv="20" ctrlrange="-26 26" forcerange="-20 20"/>
  </actuator>
</mujoco>

<!--
  TurtleBot3 Burger on a flat floor, for tsfmpc.physics.

  Sources (named once here, quoted at each number below):
  [SPEC]  ROBOTIS e-Manual, TurtleBot3, "Specifications" (Burger): maximum
          translational velocity 0.22 m/s, maximum rotational velocity
          2.84 rad/s, weight (with SBC, battery and sensors) about 1 kg,
          size 138 x 178 x 192 mm, actuator Dynamixel XL430-W250, 11.1 V LiPo.
  [URDF]  ROBOTIS-GIT/turtlebot3, turtlebot3_description/urdf/
          turtlebot3_burger.urdf: link masses and inertias, wheel joints at
          (0, +-0.080, 0.023) from base_link, base_link 0.010 above
          base_footprint, wheel cylinders r = 0.033 m, caster at x = -0.081 m,
          chassis box 0.140 x 0.140 x 0.143 m centred at x = -0.032 m,
          LDS-01 0.114 kg at x = -0.032 m, z = 0.172 m.
  [XL430] ROBOTIS e-Manual, XL430-W250-T: stall torque 1.5 N m and no-load
          speed 61 rpm at 12 V (1.4 N m / 57 rpm at 11.1 V), gear ratio
          258.5:1, 4096 pulses per revolution.
  [TUNED] not published: chosen in this file so that the model's top speed,
          turn rate and step response match [SPEC] (tests/test_physics.py
          prints by how much).

  Frame: the free body is base_footprint (on the floor, between the wheels,
  x forward, z up), so its planar pose is the pose q = (x, y, theta) the
  controllers track.
-->
<mujoco model="turtlebot3_burger">
  <compiler angle="radian" autolimits="true"/>
  <!-- implicitfast: the velocity servos' damping is integrated implicitly,
       stable at this step; 2 ms is the step the plant uses by default
       (tsfmpc.physics.Robot.timestep) -->
  <option timestep="0.002" integrator="implicitfast" cone="elliptic"/>

  <default>
    <!-- contact stiffness: a time constant of 2 timesteps (the smallest
         MuJoCo allows) and an impedance of 0.95-0.99 keep the wheels' sinking
         under 0.01 mm at rest and 0.1 mm driving [TUNED] -->
    <geom solref="0.004 1" solimp="0.95 0.99 0.001"/>
    <default class="wheel">
      <!-- armature: the rotor's inertia seen through the 258.5:1 gear
           [XL430 ratio]; the rotor's own inertia is not published: 0.0015
           kg m^2 (2.2e-8 kg m^2 at the rotor, a small coreless motor's order)
           [TUNED: a full-speed step settles in about 0.1 s] -->
      <joint type="hinge" axis="0 1 0" armature="0.0015"/>
      <!-- a sphere of the wheel's radius touches the floor in one point, as
           a tyre's contact patch does; rubber on a hard floor mu = 1.0 [TUNED] -->
      <geom type="sphere" size="0.033" condim="3" friction="1.0 0.005 0.0001"
            rgba="0.2 0.2 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <!-- the floor's condim is 1 so that each contact takes the condim of the
         robot's geom (MuJoCo uses the larger of the two): the wheels' 3
         (sliding friction), the caster's 1 (none) -->
    <geom name="floor" type="plane" size="0 0 0.05" condim="1"
          friction="1.0 0.005 0.0001" rgba="0.8 0.8 0.8 1"/>
    <body name="base_footprint" pos="0 0 0">
      <freejoint name="root"/>
      <!-- chassis: 0.82573504 kg [URDF base_link]; its centre of mass at the
           centre of the collision box, x = -0.032 m, z = 0.010 + 0.070 [URDF]
           (the URDF puts it on the axle, which would balance the robot on its
           wheels); inertia [URDF base_link] -->
      <geom name="chassis" type="box" size="0.070 0.070 0.0715" pos="-0.032 0 0.080"
            mass="0" rgba="0.4 0.4 0.4 1"/>
      <inertial pos="-0.032 0 0.080" mass="0.82573504"
                diaginertia="2.2124416e-03 2.1193702e-03 2.0064271e-03"/>
      <body name="lds" pos="-0.017 0 0.1755">
        <!-- LDS-01: 0.114 kg, cylinder r 0.055 m, length 0.0315 m [URDF base_scan] -->
        <geom name="lds" type="cylinder" size="0.055 0.01575" mass="0.114"
              rgba="0.3 0.3 0.3 1"/>
      </body>
      <body name="caster" pos="-0.081 0 0.005">
        <!-- ball caster at x = -0.081 m [URDF caster_back_joint], 0.005 kg
             [URDF]; a ball rolls freely in every direction: a frictionless
             contact (condim 1), so it carries weight but no traction -->
        <geom name="caster" type="sphere" size="0.005" mass="0.005" condim="1"
              rgba="0.6 0.6 0.6 1"/>
      </body>
      <body name="wheel_left" pos="0 0.080 0.033">
        <!-- wheel: 0.0284989 kg, axial inertia 2.0712558e-05 kg m^2 [URDF] -->
        <inertial pos="0 0 0" mass="2.8498940e-02"
                  diaginertia="1.1175580e-05 2.0712558e-05 1.1192413e-05"/>
        <joint name="wheel_left" class="wheel"/>
        <geom name="wheel_left" class="wheel" mass="0"/>
      </body>
      <body name="wheel_right" pos="0 -0.080 0.033">
        <inertial pos="0 0 0" mass="2.8498940e-02"
                  diaginertia="1.1175580e-05 2.0712558e-05 1.1192413e-05"/>
        <joint name="wheel_right" class="wheel"/>
        <geom name="wheel_right" class="wheel" mass="0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- XL430-W250 as the DC motor it is behind its gear, driven by its
         velocity loop: torque kv (u - omega), kv = stall torque / no-load
         speed = 1.5 N m / 61 rpm (6.388 rad/s) = 0.2348 N m s [XL430, 12 V].
         Both figures scale with the supply; a charged 3-cell LiPo gives
         12.6 V (3 x 4.2 V; [SPEC] names an 11.1 V LiPo), so the set point u is
         clamped to the no-load speed there, 6.388 x 12.6 / 12 = 6.707 rad/s
         (full voltage), and the torque to the stall torque 1.575 N m: the
         torque never leaves the motor's torque-speed line. At 11.1 V the same
         model drives at 57 rpm x 0.033 m = 0.197 m/s. -->
    <velocity name="wheel_left" joint="wheel_left" kv="0.2348" ctrlrange="-6.707 6.707"
              forcerange="-1.575 1.575"/>
    <velocity name="wheel_right" joint="wheel_right" kv="0.2348" ctrlrange="-6.707 6.707"
              forcerange="-1.575 1.575"/>
  </actuator>
</mujoco>

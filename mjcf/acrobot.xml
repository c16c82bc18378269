<!-- The walking acrobot of Table I: two identical straight legs, point feet, one hip motor.
     Leg 1 carries slides x, z and the absolute hinge q1 (at its foot); leg 2 hangs from the hip on
     the relative hinge q2. Each foot can be pinned by a weld to a mocap anchor (torquescale 0 makes
     the weld a pin); one pin is active at a time. The "ground" frame is rotated by the slope in
     code (walkover/scene.py), which also sets masses, lengths and inertias from Params. -->
<mujoco model="walking acrobot">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="Euler" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="0"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.92 0.95 0.98" rgb2="0.62 0.72 0.84" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.70 0.72 0.75" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="20 2" reflectance="0"/>
    <material name="stance" rgba="0.15 0.35 0.8 1"/>
    <material name="swing" rgba="0.85 0.45 0.1 1"/>
  </asset>
  <default>
    <geom contype="0" conaffinity="0"/>
    <equality solref="0.001 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </default>
  <worldbody>
    <light name="key" pos="0 -4 6" dir="0 0.5 -1" directional="true"/>
    <!-- trackcom keeps the compile-time offset from the COM, which is at (l, 0, 0) with all joints at 0 -->
    <camera name="side" pos="1 -4.2 0.25" xyaxes="1 0 0 0 0 1" mode="trackcom"/>
    <body name="anchor1" mocap="true"><site name="anchor1" size="0.01"/></body>
    <body name="anchor2" mocap="true"><site name="anchor2" size="0.01"/></body>
    <body name="ground">
      <geom name="floor" type="plane" size="60 1.5 0.1" material="grid"/>
      <body name="leg1">
        <joint name="x" type="slide" axis="1 0 0"/>
        <joint name="z" type="slide" axis="0 0 1"/>
        <joint name="q1" type="hinge" axis="0 -1 0"/>
        <inertial pos="0.5 0 0" mass="0.3" diaginertia="0.025 0.025 0.025"/>
        <geom name="leg1" type="capsule" fromto="0 0 0 1 0 0" size="0.025" material="stance"/>
        <site name="foot1" size="0.025"/>
        <site name="hip" pos="1 0 0" size="0.03"/>
        <body name="leg2" pos="1 0 0">
          <joint name="q2" type="hinge" axis="0 -1 0"/>
          <inertial pos="0.5 0 0" mass="0.3" diaginertia="0.025 0.025 0.025"/>
          <geom name="leg2" type="capsule" fromto="0 0 0 1 0 0" size="0.025" material="swing"/>
          <site name="foot2" pos="1 0 0" size="0.025"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="hip" joint="q2" gear="1"/>
  </actuator>
  <equality>
    <weld name="pin1" site1="foot1" site2="anchor1" torquescale="0"/>
    <weld name="pin2" site1="foot2" site2="anchor2" torquescale="0" active="false"/>
  </equality>
</mujoco>

<!-- The three-link biped with a torso of the HZD literature: two identical straight legs (point mass m
     at r/2), a point mass M_H at the hip and a point mass M_T on the torso at l from the hip; point
     feet; two hip motors (stance leg-torso, swing leg-torso). Parameters of Grizzle, Abba and Plestan,
     "Asymptotically stable walking for biped robots: analysis via systems with impulse effects",
     IEEE TAC 46(1), 2001, Table I, also Westervelt et al., "Feedback Control of Dynamic Bipedal Robot
     Locomotion", CRC 2007, ch. 6: r = 1 m, m = 5 kg, M_H = 15 kg, M_T = 10 kg, l = 0.5 m, g = 9.81.
     The hip mass rides in the torso body (combined COM 0.2 m from the hip, inertia 1.5 kg m^2 about it);
     the point masses carry 1e-6 kg m^2 because MuJoCo needs a positive inertia (the symbolic model reads
     the same numbers). The chain is rooted at the stance foot (slides x, z and the absolute hinge q1);
     a weld pins each foot, one at a time, as for the acrobot. All joints turn about -y: angles are
     counter-clockwise in the x-z plane, q1 measured from the ground's +x axis. -->
<mujoco model="three-link biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0"/>
    <equality solref="0.001 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </default>
  <worldbody>
    <light name="key" pos="0 -4 6" dir="0 0.5 -1" directional="true"/>
    <body name="anchor1" mocap="true"><site name="anchor1" size="0.01"/></body>
    <body name="anchor2" mocap="true"><site name="anchor2" size="0.01"/></body>
    <body name="ground">
      <geom name="floor" type="plane" size="60 1.5 0.1" rgba="0.8 0.8 0.8 1"/>
      <body name="stance_leg">
        <joint name="x" type="slide" axis="1 0 0"/>
        <joint name="z" type="slide" axis="0 0 1"/>
        <joint name="q1" type="hinge" axis="0 -1 0"/>
        <inertial pos="0.5 0 0" mass="5" diaginertia="1e-6 1e-6 1e-6"/>
        <geom name="stance_leg" type="capsule" fromto="0 0 0 1 0 0" size="0.02" rgba="0.15 0.35 0.8 1"/>
        <site name="foot1" size="0.02"/>
        <site name="hip" pos="1 0 0" size="0.03"/>
        <body name="torso" pos="1 0 0">
          <joint name="torso" type="hinge" axis="0 -1 0"/>
          <inertial pos="0.2 0 0" mass="25" diaginertia="1.5 1.5 1.5"/>
          <geom name="torso" type="capsule" fromto="0 0 0 0.5 0 0" size="0.03" rgba="0.3 0.3 0.3 1"/>
        </body>
        <body name="swing_leg" pos="1 0 0">
          <joint name="swing" type="hinge" axis="0 -1 0"/>
          <inertial pos="0.5 0 0" mass="5" diaginertia="1e-6 1e-6 1e-6"/>
          <geom name="swing_leg" type="capsule" fromto="0 0 0 1 0 0" size="0.02" rgba="0.85 0.45 0.1 1"/>
          <site name="foot2" pos="1 0 0" size="0.02"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="torso" joint="torso" gear="1"/>
    <motor name="swing" joint="swing" gear="1"/>
  </actuator>
  <equality>
    <weld name="pin1" site1="foot1" site2="anchor1" torquescale="0"/>
    <weld name="pin2" site1="foot2" site2="anchor2" torquescale="0" active="false"/>
  </equality>
</mujoco>

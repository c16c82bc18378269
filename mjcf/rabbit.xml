<!-- RABBIT: five links (torso, two femurs, two tibias), point feet, four motors (both hips, both knees),
     one degree of underactuation. Parameters of Chevallereau et al., "RABBIT: a testbed for advanced
     control theory", IEEE Control Systems Magazine 23(5), 2003, and Westervelt, Grizzle and Koditschek,
     "Hybrid zero dynamics of planar biped walkers", IEEE TAC 48(1), 2003 (Westervelt et al. 2007, Table
     6.3): torso 12 kg, 0.625 m, COM 0.24 m from the hip, 1.33 kg m^2; femur 6.8 kg, 0.4 m, COM 0.11 m
     from the hip, 0.47 kg m^2; tibia 3.2 kg, 0.4 m, COM 0.24 m from the knee, 0.20 kg m^2 (inertias
     about the COM; the motors' reflected rotor inertia is left out). The chain is rooted at the stance
     foot: stance tibia (slides x, z and the absolute hinge q1), stance femur (knee), then at the hip the
     torso and the swing femur, then the swing tibia. Leg links point from the foot up in the stance leg
     and from the hip down in the swing leg, so each leg's COM sits at its own distance from its ends.
     All joints turn about -y (counter-clockwise in the x-z plane). -->
<mujoco model="RABBIT">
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
      <body name="stance_tibia">
        <joint name="x" type="slide" axis="1 0 0"/>
        <joint name="z" type="slide" axis="0 0 1"/>
        <joint name="q1" type="hinge" axis="0 -1 0"/>
        <inertial pos="0.16 0 0" mass="3.2" diaginertia="0.2 0.2 0.2"/>
        <geom name="stance_tibia" type="capsule" fromto="0 0 0 0.4 0 0" size="0.02" rgba="0.15 0.35 0.8 1"/>
        <site name="foot1" size="0.02"/>
        <body name="stance_femur" pos="0.4 0 0">
          <joint name="stance_knee" type="hinge" axis="0 -1 0"/>
          <inertial pos="0.29 0 0" mass="6.8" diaginertia="0.47 0.47 0.47"/>
          <geom name="stance_femur" type="capsule" fromto="0 0 0 0.4 0 0" size="0.025" rgba="0.15 0.35 0.8 1"/>
          <site name="hip" pos="0.4 0 0" size="0.03"/>
          <body name="torso" pos="0.4 0 0">
            <joint name="stance_hip" type="hinge" axis="0 -1 0"/>
            <inertial pos="0.24 0 0" mass="12" diaginertia="1.33 1.33 1.33"/>
            <geom name="torso" type="capsule" fromto="0 0 0 0.625 0 0" size="0.04" rgba="0.3 0.3 0.3 1"/>
          </body>
          <body name="swing_femur" pos="0.4 0 0">
            <joint name="swing_hip" type="hinge" axis="0 -1 0"/>
            <inertial pos="0.11 0 0" mass="6.8" diaginertia="0.47 0.47 0.47"/>
            <geom name="swing_femur" type="capsule" fromto="0 0 0 0.4 0 0" size="0.025" rgba="0.85 0.45 0.1 1"/>
            <body name="swing_tibia" pos="0.4 0 0">
              <joint name="swing_knee" type="hinge" axis="0 -1 0"/>
              <inertial pos="0.24 0 0" mass="3.2" diaginertia="0.2 0.2 0.2"/>
              <geom name="swing_tibia" type="capsule" fromto="0 0 0 0.4 0 0" size="0.02" rgba="0.85 0.45 0.1 1"/>
              <site name="foot2" pos="0.4 0 0" size="0.02"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="stance_knee" joint="stance_knee" gear="1"/>
    <motor name="stance_hip" joint="stance_hip" gear="1"/>
    <motor name="swing_hip" joint="swing_hip" gear="1"/>
    <motor name="swing_knee" joint="swing_knee" gear="1"/>
  </actuator>
  <equality>
    <weld name="pin1" site1="foot1" site2="anchor1" torquescale="0"/>
    <weld name="pin2" site1="foot2" site2="anchor2" torquescale="0" active="false"/>
  </equality>
</mujoco>

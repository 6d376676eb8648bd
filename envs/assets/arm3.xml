<!-- A 3-joint arm written from scratch (an example of a user's own arm, esocbf_gym/Arm3Obstacle-v0): masses come from the geoms (no <inertial>),
     so a model that reads only <inertial> elements sees none; torque motors with gear 1. -->
<mujoco model="arm3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <joint damping="0" armature="0.05"/>
    <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/>
  </default>
  <worldbody>
    <body name="base" pos="0 0 0.1">
      <geom type="cylinder" size="0.06 0.05" mass="2.0"/>
      <body name="link1" pos="0 0 0.05">
        <joint name="j1" type="hinge" axis="0 0 1" range="-2.9 2.9"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.04" mass="2.5"/>
        <body name="link2" pos="0 0 0.3">
          <joint name="j2" type="hinge" axis="0 1 0" range="-2.0 2.0"/>
          <geom type="capsule" fromto="0 0 0 0.35 0 0" size="0.035" mass="1.8"/>
          <body name="link3" pos="0.35 0 0">
            <joint name="j3" type="hinge" axis="0 1 0" range="-2.5 2.5"/>
            <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1.0"/>
            <site name="ee" pos="0.3 0 0" size="0.01"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="j1" ctrlrange="-40 40" gear="1"/>
    <motor joint="j2" ctrlrange="-40 40" gear="1"/>
    <motor joint="j3" ctrlrange="-20 20" gear="1"/>
  </actuator>
</mujoco>

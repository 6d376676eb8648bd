<!--
  Franka Emika Panda arm (7 joints) with a rigid Franka Hand (no finger joints), torque-controlled.

  Kinematics: Franka's published DH parameters (FCI documentation, "Robot and interface
  specifications").  Inertial parameters of link0..link7: franka_ros
  franka_description/robots/common/inertial.yaml (Franka's published values, Apache-2.0).  Hand
  inertial: Franka Hand, mass 0.73 kg.  Joint ranges and torque limits: Franka's datasheet.

  Modelling choices (why):
  * motor actuators with gear 1 and ctrlrange = Franka's torque limits, so ctrl is joint torque
    in N*m and eq. 7 of the paper, M q'' + C q' + G + f_dis = u, is the simulator's dynamics;
  * rotor inertia (armature 0.1 kg*m^2 per joint, the value MuJoCo Menagerie uses for the Panda)
    is part of M(q) on both sides (Pinocchio reads it): it keeps the light wrist physically
    plausible (without it joint 7 has 0.006 kg*m^2 and 2 N*m accelerate it at 300 rad/s^2);
  * no joint damping or friction: every unmodelled term then comes from the
    disturbance the environment injects (qfrc_applied = -f_dis), which keeps the dynamics
    checkable against mj_inverse and Pinocchio exactly;
  * collision geometry disabled (contype = conaffinity = 0): the obstacle is virtual, so a
    violation is measured as a penetration of the true end-effector point instead of a contact;
  * site "ee": the end-effector point of the paper's h(q) (eq. 27), i.e. the FCI O_T_EE frame of
    a Panda with Franka Hand: 0.1034 m beyond the flange along the flange z axis.
-->
<mujoco model="esocbf_panda">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <joint axis="0 0 1" damping="0" armature="0.1" frictionloss="0" limited="true"/>
    <geom contype="0" conaffinity="0" type="capsule" rgba="0.95 0.95 0.95 1"/>
    <motor gear="1" ctrllimited="true"/>
  </default>

  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 2.5" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.05" material="grid"/>
    <body name="link0">
      <inertial mass="0.629769" pos="-0.041018 -0.00014 0.049974"
        fullinertia="0.00315 0.00388 0.004285 8.2904e-7 0.00015 8.2299e-6"/>
      <geom fromto="0 0 0 0 0 0.2" size="0.06"/>
      <body name="link1" pos="0 0 0.333">
        <inertial mass="4.970684" pos="0.003875 0.002081 -0.04762"
          fullinertia="0.70337 0.70661 0.0091170 -0.00013900 0.0067720 0.019169"/>
        <joint name="joint1" range="-2.8973 2.8973"/>
        <geom fromto="0 0 -0.14 0 0 0" size="0.06"/>
        <body name="link2" quat="1 -1 0 0">
          <inertial mass="0.646926" pos="-0.003141 -0.02872 0.003495"
            fullinertia="0.0079620 2.8110e-2 2.5995e-2 -3.925e-3 1.0254e-2 7.04e-4"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom fromto="0 0 -0.06 0 -0.2 0" size="0.06"/>
          <body name="link3" pos="0 -0.316 0" quat="1 1 0 0">
            <inertial mass="3.228604" pos="2.7518e-2 3.9252e-2 -6.6502e-2"
              fullinertia="3.7242e-2 3.6155e-2 1.083e-2 -4.761e-3 -1.1396e-2 -1.2805e-2"/>
            <joint name="joint3" range="-2.8973 2.8973"/>
            <geom fromto="0 0 -0.12 0.08 0 0" size="0.055"/>
            <body name="link4" pos="0.0825 0 0" quat="1 1 0 0">
              <inertial mass="3.587895" pos="-5.317e-2 1.04419e-1 2.7454e-2"
                fullinertia="2.5853e-2 1.9552e-2 2.8323e-2 7.796e-3 -1.332e-3 8.641e-3"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom fromto="0 0 0 -0.08 0.1 0" size="0.055"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                <inertial mass="1.225946" pos="-1.1953e-2 4.1065e-2 -3.8437e-2"
                  fullinertia="3.5549e-2 2.9474e-2 8.627e-3 -2.117e-3 -4.037e-3 2.29e-4"/>
                <joint name="joint5" range="-2.8973 2.8973"/>
                <geom fromto="0 0 -0.26 0 0 0" size="0.05"/>
                <body name="link6" quat="1 1 0 0">
                  <inertial mass="1.666555" pos="6.0149e-2 -1.4117e-2 -1.0517e-2"
                    fullinertia="1.964e-3 4.354e-3 5.433e-3 1.09e-4 -1.158e-3 3.41e-4"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom fromto="0 0 -0.03 0.088 0 0" size="0.05"/>
                  <body name="link7" pos="0.088 0 0" quat="1 1 0 0">
                    <inertial mass="7.35522e-01" pos="1.0517e-2 -4.252e-3 6.1597e-2"
                      fullinertia="1.2516e-2 1.0027e-2 4.815e-3 -4.28e-4 -1.196e-3 -7.41e-4"/>
                    <joint name="joint7" range="-2.8973 2.8973"/>
                    <geom fromto="0 0 0 0 0 0.107" size="0.04" rgba="0.3 0.3 0.3 1"/>
                    <site name="flange" pos="0 0 0.107" size="0.005"/>
                    <body name="hand" pos="0 0 0.107" quat="0.9238795 0 0 -0.3826834">
                      <inertial mass="0.73" pos="-0.01 0 0.03" diaginertia="0.001 0.0025 0.0017"/>
                      <geom type="box" pos="0 0 0.03" size="0.02 0.1 0.03" rgba="0.9 0.9 0.9 1"/>
                      <geom type="box" pos="0 0.02 0.08" size="0.01 0.008 0.025" rgba="0.3 0.3 0.3 1"/>
                      <geom type="box" pos="0 -0.02 0.08" size="0.01 0.008 0.025" rgba="0.3 0.3 0.3 1"/>
                      <site name="ee" pos="0 0 0.1034" size="0.006" rgba="1 0 0 1"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="motor1" joint="joint1" ctrlrange="-87 87"/>
    <motor name="motor2" joint="joint2" ctrlrange="-87 87"/>
    <motor name="motor3" joint="joint3" ctrlrange="-87 87"/>
    <motor name="motor4" joint="joint4" ctrlrange="-87 87"/>
    <motor name="motor5" joint="joint5" ctrlrange="-12 12"/>
    <motor name="motor6" joint="joint6" ctrlrange="-12 12"/>
    <motor name="motor7" joint="joint7" ctrlrange="-12 12"/>
  </actuator>
</mujoco>

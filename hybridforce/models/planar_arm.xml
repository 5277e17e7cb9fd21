<!--
  hybridforce's planar arm: three revolute joints (shoulder, elbow, wrist) in the
  vertical x-z plane, pressing a tool tip on a table (issue 26).

  Written for this project; the numbers are those of a small real arm of the
  desktop class (0.3 m / 0.25 m aluminium links with the next motor at their
  ends, e.g. the size of a WidowX-250 or a uFactory Lite arm):
    upper arm  0.30 m, 1.2 kg    forearm 0.25 m, 0.8 kg    tool 0.10 m, 0.3 kg
  Each link is a uniform rod about its centre: I = m L^2 / 12 (about y), with a
  small radial inertia m r^2 / 2 (r = 0.02 m) about its own axis; MuJoCo reads
  them from <inertial>, never from the geoms (inertiafromgeom="false").
  Joint damping 0.1 N m s/rad (geared servo motors of this size: 0.05-0.2).
  Torque limits: 20 / 10 / 3 N m (shoulder / elbow / wrist), as motor
  actuators with gear 1, ctrlrange = forcerange = the limit.
  Gravity is on (-z); hforce's loop compensates it with qfrc_bias.

  Frames: the shoulder is at (0, 0, 0.25) m; the table top is the plane z = 0.
  The links point along their local +x; the joints turn about +y, so q1 + q2 +
  q3 = pi/2 points the tool straight down. The `tool` site is the tip: the
  lowest point of the 5 mm tip sphere when the tool is vertical. The tip
  sphere is the only geom that collides (contype/conaffinity), with margin 0
  and condim 1 (frictionless normal); hybridforce.simulation.mujoco_arm
  overwrites the contact's solref, solimp and condim/friction at run time
  to calibrate it to the design's k_c, b_c (docs/mujoco.md, "The arm").
-->
<mujoco model="hforce_planar_arm">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="5e-5" integrator="Euler" gravity="0 0 -9.81"/>
  <default>
    <joint type="hinge" axis="0 1 0" damping="0.1" armature="0"/>
    <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.7 1"/>
  </default>
  <worldbody>
    <geom name="table" type="plane" size="1 1 0.01" pos="0 0 0" contype="1" conaffinity="1"
          condim="1" margin="0" rgba="0.8 0.7 0.5 1"/>
    <body name="upper_arm" pos="0 0 0.25">
      <joint name="shoulder" range="-3.1416 3.1416"/>
      <inertial pos="0.15 0 0" mass="1.2" diaginertia="0.00024 0.009 0.009"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
      <body name="forearm" pos="0.3 0 0">
        <joint name="elbow" range="-3.1416 3.1416"/>
        <inertial pos="0.125 0 0" mass="0.8" diaginertia="0.00016 0.0041667 0.0041667"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.018"/>
        <body name="tool_link" pos="0.25 0 0">
          <joint name="wrist" range="-3.1416 3.1416"/>
          <inertial pos="0.05 0 0" mass="0.3" diaginertia="0.00006 0.00025 0.00025"/>
          <geom type="capsule" fromto="0 0 0 0.095 0 0" size="0.01"/>
          <geom name="tip" type="sphere" pos="0.095 0 0" size="0.005" contype="1"
                conaffinity="1" condim="1" margin="0" rgba="0.9 0.2 0.2 1"/>
          <site name="tool" pos="0.1 0 0" size="0.003"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder" joint="shoulder" gear="1" ctrlrange="-20 20" forcerange="-20 20"/>
    <motor name="elbow" joint="elbow" gear="1" ctrlrange="-10 10" forcerange="-10 10"/>
    <motor name="wrist" joint="wrist" gear="1" ctrlrange="-3 3" forcerange="-3 3"/>
  </actuator>
</mujoco>

<!-- Hume-like point-foot biped for Footlab: the bare robot file that pinocchio loads (no include, robot first).
     Follows Sec. III-A and Fig. 1 of Kim et al. (2016): 1.5 m tall, 20 kg, per leg hip abduction (x axis),
     hip flexion (y axis) and knee flexion (y axis); no ankles: each shank ends in a point foot (a 12 mm sphere whose
     centre, site *_foot, is the contact point of the controller's model). Floating base = the torso (Appendix A),
     a torso IMU (site imu) and the seven LED markers of the PhaseSpace system (sites led0..led6, Fig. 1).
     This is the RIGID robot of Appendix A (floating base + 6 joints): the series-elastic actuators (rotor inertia,
     spring, motor friction) are integrated by the sim adapter (app/hume_sim.py), never modelled here, so the link
     side carries no armature (the SEA spring decouples the reflected rotor inertia, Sec. V-C).
     Every body carries an explicit <inertial>: pinocchio drops the mass of non-colliding geoms (STACK.md).
     Lengths (thigh 0.5 m, shank 0.5 m, hips 0.18 m apart) are our choice: the paper gives only the height and
     mass; with them a standing CoM height of about 0.95 m matches the h = 0.96 m that Table II's eigenvalues
     imply (controllers/hume_lipm.py). Joint order = paper order (right leg first, as f_R, f_L in (6)-(9)). -->
<mujoco model="hume">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <joint type="hinge" damping="0.02"/>
    <geom contype="0" conaffinity="0" density="0" mass="0"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
    <default class="body_collision">
      <!-- touch only the terrain (terrain: contype 2, conaffinity 1); used for fall detection -->
      <geom contype="1" conaffinity="2" group="3" mass="0" rgba="0.7 0.3 0.3 0.2"/>
    </default>
    <default class="point_foot">
      <geom type="sphere" size="0.012" contype="1" conaffinity="2" condim="3" priority="1" friction="1 0.005 0.0001"
            mass="0" rgba="0.1 0.1 0.1 1" group="2"/>
    </default>
    <default class="led">
      <site type="sphere" size="0.008" rgba="1 0.1 0.1 1" group="4"/>
    </default>
  </default>
  <worldbody>
    <body name="torso" pos="0 0 0.95">
      <freejoint name="root"/>
      <inertial pos="0 0 0.12" mass="13.4" diaginertia="0.38 0.32 0.15"/>
      <site name="imu" pos="0 0 0.2" size="0.01"/>
      <site name="led0" class="led" pos="0.09 0.10 0.42"/>
      <site name="led1" class="led" pos="0.09 -0.10 0.42"/>
      <site name="led2" class="led" pos="-0.08 0.12 0.48"/>
      <site name="led3" class="led" pos="-0.08 -0.12 0.48"/>
      <site name="led4" class="led" pos="0.0 0.0 0.56"/>
      <site name="led5" class="led" pos="0.11 0.0 0.28"/>
      <site name="led6" class="led" pos="-0.10 0.0 0.33"/>
      <geom class="visual" type="box" size="0.07 0.13 0.05" pos="0 0 0" rgba="0.3 0.3 0.35 1"/>
      <geom class="visual" type="box" size="0.09 0.14 0.22" pos="0 0 0.3" rgba="0.85 0.85 0.88 1"/>
      <geom name="torso_collision" class="body_collision" type="box" size="0.09 0.14 0.27" pos="0 0 0.25"/>
      <body name="r_abduction_link" pos="0 -0.09 0">
        <inertial pos="0 0 -0.03" mass="1.0" diaginertia="0.002 0.002 0.001"/>
        <joint name="r_abduction" axis="1 0 0" range="-0.6 0.6"/>
        <geom class="visual" type="cylinder" size="0.04 0.03" pos="0 0 -0.03" quat="0.7071068 0 0.7071068 0"
              rgba="0.35 0.35 0.4 1"/>
        <body name="r_thigh" pos="0 0 -0.06">
          <inertial pos="0 0 -0.15" mass="2.0" diaginertia="0.02 0.02 0.002"/>
          <joint name="r_hip" axis="0 1 0" range="-2.0 1.2"/>
          <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.035" rgba="0.75 0.75 0.78 1"/>
          <geom name="r_thigh_collision" class="body_collision" type="capsule" fromto="0 0 -0.05 0 0 -0.45" size="0.035"/>
          <body name="r_shank" pos="0 0 -0.5">
            <inertial pos="0 0 -0.2" mass="0.3" diaginertia="0.004 0.004 0.0002"/>
            <joint name="r_knee" axis="0 1 0" range="0.0 2.6"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.49" size="0.012" rgba="0.15 0.15 0.15 1"/>
            <geom name="r_knee_collision" class="body_collision" type="capsule" fromto="0 0 0 0 0 -0.25" size="0.03"/>
            <site name="r_foot" pos="0 0 -0.5" size="0.005"/>
            <site name="r_foot_touch" pos="0 0 -0.5" type="sphere" size="0.02" group="4"/>
            <geom name="r_foot" class="point_foot" pos="0 0 -0.5"/>
          </body>
        </body>
      </body>
      <body name="l_abduction_link" pos="0 0.09 0">
        <inertial pos="0 0 -0.03" mass="1.0" diaginertia="0.002 0.002 0.001"/>
        <joint name="l_abduction" axis="1 0 0" range="-0.6 0.6"/>
        <geom class="visual" type="cylinder" size="0.04 0.03" pos="0 0 -0.03" quat="0.7071068 0 0.7071068 0"
              rgba="0.35 0.35 0.4 1"/>
        <body name="l_thigh" pos="0 0 -0.06">
          <inertial pos="0 0 -0.15" mass="2.0" diaginertia="0.02 0.02 0.002"/>
          <joint name="l_hip" axis="0 1 0" range="-2.0 1.2"/>
          <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.035" rgba="0.75 0.75 0.78 1"/>
          <geom name="l_thigh_collision" class="body_collision" type="capsule" fromto="0 0 -0.05 0 0 -0.45" size="0.035"/>
          <body name="l_shank" pos="0 0 -0.5">
            <inertial pos="0 0 -0.2" mass="0.3" diaginertia="0.004 0.004 0.0002"/>
            <joint name="l_knee" axis="0 1 0" range="0.0 2.6"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.49" size="0.012" rgba="0.15 0.15 0.15 1"/>
            <geom name="l_knee_collision" class="body_collision" type="capsule" fromto="0 0 0 0 0 -0.25" size="0.03"/>
            <site name="l_foot" pos="0 0 -0.5" size="0.005"/>
            <site name="l_foot_touch" pos="0 0 -0.5" type="sphere" size="0.02" group="4"/>
            <geom name="l_foot" class="point_foot" pos="0 0 -0.5"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>

<!-- LOLA-like humanoid for Footlab: the bare robot file that pinocchio loads (no include, robot first).
     Follows "System overview" of Sygulla & Rixen 2020: about 60 kg, 1.8 m, 6-DoF legs, rigid torso and arms,
     position-controlled joints at 1 kHz, four pads with contact switches per foot, a 6-axis FT sensor between
     each ankle and foot (site *_ft), an IMU on the torso (site imu). The TCP (site *_tcp) is the sole centre.
     Every body carries an explicit <inertial>: pinocchio drops the mass of non-colliding geoms (STACK.md).
     Ground contact: pad solref="-5292 -50.4" (direct stiffness/damping form) with solimp d = 0.1 gives a measured
     327 kN/m per foot, the paper's 652 kN/m total (app/calibration.py; tests/test_lola_model.py checks it;
     c_z of the contact alone 4.09e7 N/m^3; the default of hybrid.c_z, 1.65e7, is the ground in series with
     the leg servos, the stiffness the force control moves a foot against). The damping is light (B/K ~ 0.01 s): with the
     critically damped default contact the contact force followed the foot velocity, not its position, and the
     static-contact force controller (8) went unstable.
     Why d = 0.1: MuJoCo's soft contact works in acceleration space, so at a high impedance d a contact's force for
     a given penetration scales with the contacting body's effective mass. At d = 0.9 (the default up to f5e8807,
     solref -588 -5.6) the light, servo-driven swing foot met a ground ~20 times softer than the standing robot
     did: on the early_contact impact (0.54 m/s) it sank 10 mm into the board carrying 96-120 N, and on flat ground
     it stood 3 mm inside the floor 20 ms before its planned touchdown carrying ~0 N (measured). A board does not
     soften for a light foot, and the early-contact experiment is an impact experiment. A low d lets MuJoCo's
     regulariser (set by the constant invweight0) dominate the foot's current inverse inertia, so the contact is
     nearly a spring in force units; k = 5880 (1 - d) keeps the standing stiffness (models/contact.py). At d = 0.1
     the impact sinks under 6 mm at over 3 times the force (tests/test_lola_model.py).
     Consequence, measured: every flat touchdown of a variant with the early-contact method now raises an early
     contact, ~51 ms before the planned touchdown (flat, new, 21 of 21 steps). The swing foot arrives 4-5 mm lower
     than planned (the stance foot's 1.8 mm sink, the loaded leg ~3 mm shorter than commanded, and (10) copying
     the stance foot's own modification) and slightly tilted, so a stiff contact carries > 100 N while the plan still has it 5 mm up.
     At d = 0.9 the same touch happened, hidden inside the floor. The paper's threshold is meant to spare ordinary
     touchdowns ("otherwise every real-world contact would trigger this logic"); on this model it does not, and
     the README says so. contact.solimp_d (models/contact.py) sets any other d: `footlab reproduce --set
     contact.solimp_d=0.9` reruns the old contact.
     A hard-stop solimp (0.62 -> 0.999 past 3 mm) was tried at d 0.9 and not adopted. A mass-independent
     compliant-pad model (sole pads on spring slide joints) is on branch proto/compliant-pads.
     Friction: noslip_iterations = 5 (MuJoCo's noslip solver). MuJoCo's soft friction lets a loaded contact creep
     under any tangential load: walking flat ground without it, the stance foot slid 16 mm and turned 2.6 deg in
     one single support, and by step 8 both feet landed 4 cm left of the plan (8 cm by step 16), under a board's
     inner edge; with it they land within 3 mm of the plan sideways over 16 s (models/contact.py has the figures).
     Joint servos: kp = 2e4 N m/rad, kv = 110 N m s/rad, armature 0.1: the servo mode (~430 rad/s) is resolved
     by the 1 kHz target updates; with kp = 5e5 each 1 ms target step rang the servo and shook the feet. -->
<mujoco model="lola">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" noslip_iterations="5"/>
  <default>
    <joint type="hinge" armature="0.1" damping="0.5"/>
    <geom contype="0" conaffinity="0" density="0"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
    <default class="pad">
      <geom type="box" size="0.025 0.02 0.005" contype="1" conaffinity="2" priority="1" friction="1 0.005 0.0001"
            solref="-5292 -50.4" solimp="0.1 0.1 0.001 0.5 2" rgba="0.1 0.1 0.1 1" group="2" mass="0"/>
    </default>
    <default class="touch">
      <site type="box" size="0.026 0.021 0.0065" group="4"/>
    </default>
    <position kp="20000" kv="110" forcerange="-2000 2000"/>
  </default>
  <worldbody>
    <body name="torso" pos="0 0 1.065">
      <freejoint name="root"/>
      <inertial pos="0 0 0.25" mass="40" diaginertia="2.6 2.3 0.7"/>
      <site name="imu" pos="0 0 0.25" size="0.01"/>
      <geom class="visual" type="box" size="0.09 0.15 0.07" pos="0 0 0" rgba="0.3 0.3 0.35 1"/>
      <geom class="visual" type="box" size="0.11 0.17 0.22" pos="0 0 0.33" rgba="0.85 0.85 0.88 1"/>
      <geom class="visual" type="sphere" size="0.1" pos="0 0 0.64" rgba="0.85 0.85 0.88 1"/>
      <geom class="visual" type="capsule" fromto="0 0.22 0.5 0 0.22 0.05" size="0.04" rgba="0.75 0.75 0.78 1"/>
      <geom class="visual" type="capsule" fromto="0 -0.22 0.5 0 -0.22 0.05" size="0.04" rgba="0.75 0.75 0.78 1"/>
      <body name="l_hip_yaw_link" pos="0 0.09 -0.05">
        <inertial pos="0 0 -0.02" mass="1.5" diaginertia="0.004 0.004 0.003"/>
        <joint name="l_hip_yaw" axis="0 0 1"/>
        <geom class="visual" type="cylinder" size="0.05 0.03" pos="0 0 -0.02" rgba="0.35 0.35 0.4 1"/>
        <body name="l_hip_roll_link" pos="0 0 -0.05">
          <inertial pos="0 0 0" mass="2.0" diaginertia="0.006 0.006 0.004"/>
          <joint name="l_hip_roll" axis="1 0 0"/>
          <geom class="visual" type="box" size="0.05 0.045 0.04" rgba="0.35 0.35 0.4 1"/>
          <body name="l_thigh" pos="0 0 0">
            <inertial pos="0 0 -0.10" mass="3.0" diaginertia="0.04 0.04 0.006"/>
            <joint name="l_hip_pitch" axis="0 1 0"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.44" size="0.055" rgba="0.75 0.75 0.78 1"/>
            <body name="l_shank" pos="0 0 -0.44">
              <inertial pos="0 0 -0.12" mass="1.6" diaginertia="0.025 0.025 0.003"/>
              <joint name="l_knee" axis="0 1 0"/>
              <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.44" size="0.045" rgba="0.75 0.75 0.78 1"/>
              <body name="l_ankle_link" pos="0 0 -0.44">
                <inertial pos="0 0 0" mass="0.4" diaginertia="0.0006 0.0006 0.0006"/>
                <joint name="l_ankle_pitch" axis="0 1 0"/>
                <geom class="visual" type="box" size="0.03 0.03 0.02" rgba="0.35 0.35 0.4 1"/>
                <body name="l_ankle_roll_link" pos="0 0 0">
                  <inertial pos="0 0 -0.01" mass="0.3" diaginertia="0.0004 0.0004 0.0004"/>
                  <joint name="l_ankle_roll" axis="1 0 0"/>
                  <body name="l_foot" pos="0 0 -0.02">
                    <inertial pos="0 0 -0.045" mass="1.2" diaginertia="0.002 0.006 0.007"/>
                    <site name="l_ft" pos="0 0 0" size="0.01"/>
                    <site name="l_tcp" pos="0 0 -0.065" size="0.01"/>
                    <geom class="visual" type="box" size="0.11 0.065 0.0125" pos="0 0 -0.0425" rgba="0.2 0.2 0.25 1"/>
              <geom name="l_pad0" class="pad" pos="0.085 0.045 -0.06"/>
              <site name="l_pad0_touch" class="touch" pos="0.085 0.045 -0.06"/>
              <geom name="l_pad1" class="pad" pos="0.085 -0.045 -0.06"/>
              <site name="l_pad1_touch" class="touch" pos="0.085 -0.045 -0.06"/>
              <geom name="l_pad2" class="pad" pos="-0.085 0.045 -0.06"/>
              <site name="l_pad2_touch" class="touch" pos="-0.085 0.045 -0.06"/>
              <geom name="l_pad3" class="pad" pos="-0.085 -0.045 -0.06"/>
              <site name="l_pad3_touch" class="touch" pos="-0.085 -0.045 -0.06"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_hip_yaw_link" pos="0 -0.09 -0.05">
        <inertial pos="0 0 -0.02" mass="1.5" diaginertia="0.004 0.004 0.003"/>
        <joint name="r_hip_yaw" axis="0 0 1"/>
        <geom class="visual" type="cylinder" size="0.05 0.03" pos="0 0 -0.02" rgba="0.35 0.35 0.4 1"/>
        <body name="r_hip_roll_link" pos="0 0 -0.05">
          <inertial pos="0 0 0" mass="2.0" diaginertia="0.006 0.006 0.004"/>
          <joint name="r_hip_roll" axis="1 0 0"/>
          <geom class="visual" type="box" size="0.05 0.045 0.04" rgba="0.35 0.35 0.4 1"/>
          <body name="r_thigh" pos="0 0 0">
            <inertial pos="0 0 -0.10" mass="3.0" diaginertia="0.04 0.04 0.006"/>
            <joint name="r_hip_pitch" axis="0 1 0"/>
            <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.44" size="0.055" rgba="0.75 0.75 0.78 1"/>
            <body name="r_shank" pos="0 0 -0.44">
              <inertial pos="0 0 -0.12" mass="1.6" diaginertia="0.025 0.025 0.003"/>
              <joint name="r_knee" axis="0 1 0"/>
              <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.44" size="0.045" rgba="0.75 0.75 0.78 1"/>
              <body name="r_ankle_link" pos="0 0 -0.44">
                <inertial pos="0 0 0" mass="0.4" diaginertia="0.0006 0.0006 0.0006"/>
                <joint name="r_ankle_pitch" axis="0 1 0"/>
                <geom class="visual" type="box" size="0.03 0.03 0.02" rgba="0.35 0.35 0.4 1"/>
                <body name="r_ankle_roll_link" pos="0 0 0">
                  <inertial pos="0 0 -0.01" mass="0.3" diaginertia="0.0004 0.0004 0.0004"/>
                  <joint name="r_ankle_roll" axis="1 0 0"/>
                  <body name="r_foot" pos="0 0 -0.02">
                    <inertial pos="0 0 -0.045" mass="1.2" diaginertia="0.002 0.006 0.007"/>
                    <site name="r_ft" pos="0 0 0" size="0.01"/>
                    <site name="r_tcp" pos="0 0 -0.065" size="0.01"/>
                    <geom class="visual" type="box" size="0.11 0.065 0.0125" pos="0 0 -0.0425" rgba="0.2 0.2 0.25 1"/>
              <geom name="r_pad0" class="pad" pos="0.085 0.045 -0.06"/>
              <site name="r_pad0_touch" class="touch" pos="0.085 0.045 -0.06"/>
              <geom name="r_pad1" class="pad" pos="0.085 -0.045 -0.06"/>
              <site name="r_pad1_touch" class="touch" pos="0.085 -0.045 -0.06"/>
              <geom name="r_pad2" class="pad" pos="-0.085 0.045 -0.06"/>
              <site name="r_pad2_touch" class="touch" pos="-0.085 0.045 -0.06"/>
              <geom name="r_pad3" class="pad" pos="-0.085 -0.045 -0.06"/>
              <site name="r_pad3_touch" class="touch" pos="-0.085 -0.045 -0.06"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>

<!-- LOLA-like humanoid for Footlab: the bare robot file that pinocchio loads (no include, robot first).
     Follows "System overview" of Sygulla & Rixen 2020: about 60 kg, 1.8 m, 6-DoF legs, rigid torso and arms,
     position-controlled joints at 1 kHz, four pads with contact switches per foot, a 6-axis FT sensor between
     each ankle and foot (site *_ft), an IMU on the torso (site imu). The TCP (site *_tcp) is the sole centre.
     Every body carries an explicit <inertial>: pinocchio drops the mass of non-colliding geoms (STACK.md).
     Ground contact: pad solref="-588 -5.6" (direct stiffness/damping form) with solimp d = 0.9 gives a measured
     327 kN/m per foot, the paper's 652 kN/m total (app/calibration.py; tests/test_lola_model.py checks it and
     c_z = k / A = 4.09e7 N/m^3, the default of hybrid.c_z). The damping is light (B/K ~ 0.01 s): with the
     critically damped default contact the contact force followed the foot velocity, not its position, and the
     static-contact force controller (8) went unstable.
     Known limit: MuJoCo scales contact forces by the effective mass of the contacting body, so the light,
     servo-driven swing foot meets a far softer ground than the standing robot: pressed with 200 N a 2 kg pad
     sinks 9 mm, and on impact the swing foot sank up to 15 mm into a rigid board while carrying 5-30 N
     (measured). Boards therefore reach 5 cm into the floor (models/terrain.py) so the foot cannot tunnel.
     A hard-stop solimp (0.62 -> 0.999 past 3 mm, same stance stiffness) halved the sink but made every flat
     step register as an early contact (>100 N before the planned double support), so it was not adopted.
     A lower impedance d makes the contact nearly mass-independent (MuJoCo's regulariser, set by the constant
     invweight0, then dominates the foot's current inverse inertia). Measured at 327 kN/m standing (solref -k -b,
     B/K ~ 0.01 s): d 0.8 (k 1177), 0.7 (1765), 0.5 (2940), 0.3 (4118), 0.1 (5290). The early_contact impact
     sinks 8.5 mm at 122 N at d 0.8 (10 mm at 96 N at 0.9), 6.7 mm at 250 N at 0.5, 4.8 mm at 601 N at 0.2. But
     from d 0.7 down every flat touchdown of the new variant raises an early contact, 10 ms (d 0.7) to 36-49 ms
     (d 0.5-0.3) before the planned double support: the swing foot is set at the stance foot's compressed height
     by (10), and a stiffer swing contact carries > 100 N within that interference. The paper's 100 N threshold
     exists so that ordinary touchdowns do not trigger ("otherwise every real-world contact would trigger this
     logic"), so d stays at 0.9 (no early contact on flat ground at 0.9 or 0.8). For the record, the whole
     reproduce at d 0.1: 4 pass / 6 miss (F_z peaks ref 2 / new 1 pass; step_off 1 cm walks in both variants;
     toe_only -74 % but both fall). The impedance is the parameter contact.solimp_d (models/contact.py, k = 5880 (1 - d)):
     `footlab reproduce --set contact.solimp_d=0.1` reruns that comparison.
     A mass-independent compliant-pad model (sole pads on spring slide joints) is on branch
     proto/compliant-pads; the present gains do not walk on it yet (it shares the early-contact-every-step
     consequence).
     Joint servos: kp = 2e4 N m/rad, kv = 110 N m s/rad, armature 0.1: the servo mode (~430 rad/s) is resolved
     by the 1 kHz target updates; with kp = 5e5 each 1 ms target step rang the servo and shook the feet. -->
<mujoco model="lola">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <joint type="hinge" armature="0.1" damping="0.5"/>
    <geom contype="0" conaffinity="0" density="0"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
    <default class="pad">
      <geom type="box" size="0.025 0.02 0.005" contype="1" conaffinity="2" priority="1" friction="1 0.005 0.0001"
            solref="-588 -5.6" solimp="0.9 0.9 0.001 0.5 2" rgba="0.1 0.1 0.1 1" group="2" mass="0"/>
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

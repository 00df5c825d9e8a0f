<!-- The MuJoCo scene for Hume: the bare robot (hume.xml), a floor, joint torque inputs and sensors.
     Series-elastic actuators: the `motor` actuators below receive the SEA SPRING torque, which the sim adapter
     (app/hume_sim.py) integrates at every physics substep from the motor-side dynamics (rotor inertia, spring
     stiffness, motor friction and stiction) and the joint torque controller of Fig. 2. Contact switches: touch
     sensors around the point feet. Platforms are added at run time (models/terrain.py), wedges by
     app/hume_sim.py (MjSpec). timestep = half the 0.667 ms servo period (two physics substeps per tick). -->
<mujoco model="hume_scene">
  <include file="hume.xml"/>
  <option timestep="0.00033333333" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <default>
    <default class="terrain">
      <geom contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001"/>
    </default>
    <motor ctrllimited="true" ctrlrange="-300 300"/>
  </default>
  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" class="terrain" type="plane" size="0 0 0.05" rgba="0.55 0.6 0.65 1"/>
  </worldbody>
  <actuator>
    <motor name="r_abduction" joint="r_abduction"/>
    <motor name="r_hip" joint="r_hip"/>
    <motor name="r_knee" joint="r_knee"/>
    <motor name="l_abduction" joint="l_abduction"/>
    <motor name="l_hip" joint="l_hip"/>
    <motor name="l_knee" joint="l_knee"/>
  </actuator>
  <sensor>
    <touch name="r_foot_touch" site="r_foot_touch"/>
    <touch name="l_foot_touch" site="l_foot_touch"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>
</mujoco>

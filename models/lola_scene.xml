<!-- The MuJoCo scene for LOLA: the bare robot (lola.xml), a floor, actuators and sensors.
     Boards are added at run time by models/terrain.py (MjSpec), never typed here. -->
<mujoco model="lola_scene">
  <include file="lola.xml"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <default>
    <default class="terrain">
      <geom contype="2" conaffinity="1" friction="1 0.005 0.0001" solref="-5292 -50.4" solimp="0.1 0.1 0.001 0.5 2"/>
    </default>
  </default>
  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" class="terrain" type="plane" size="0 0 0.05" rgba="0.55 0.6 0.65 1"/>
  </worldbody>
  <actuator>
    <position name="l_hip_yaw" joint="l_hip_yaw"/>
    <position name="l_hip_roll" joint="l_hip_roll"/>
    <position name="l_hip_pitch" joint="l_hip_pitch"/>
    <position name="l_knee" joint="l_knee"/>
    <position name="l_ankle_pitch" joint="l_ankle_pitch"/>
    <position name="l_ankle_roll" joint="l_ankle_roll"/>
    <position name="r_hip_yaw" joint="r_hip_yaw"/>
    <position name="r_hip_roll" joint="r_hip_roll"/>
    <position name="r_hip_pitch" joint="r_hip_pitch"/>
    <position name="r_knee" joint="r_knee"/>
    <position name="r_ankle_pitch" joint="r_ankle_pitch"/>
    <position name="r_ankle_roll" joint="r_ankle_roll"/>
  </actuator>
  <sensor>
    <force name="l_ft_force" site="l_ft"/>
    <torque name="l_ft_torque" site="l_ft"/>
    <force name="r_ft_force" site="r_ft"/>
    <torque name="r_ft_torque" site="r_ft"/>
    <touch name="l_pad0" site="l_pad0_touch"/>
    <touch name="l_pad1" site="l_pad1_touch"/>
    <touch name="l_pad2" site="l_pad2_touch"/>
    <touch name="l_pad3" site="l_pad3_touch"/>
    <touch name="r_pad0" site="r_pad0_touch"/>
    <touch name="r_pad1" site="r_pad1_touch"/>
    <touch name="r_pad2" site="r_pad2_touch"/>
    <touch name="r_pad3" site="r_pad3_touch"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>
</mujoco>

<!-- Hume on its planarizer (Sec. VI-B): the scene of hume_scene.xml plus the sliding linkage that holds the torso
     in the sagittal plane. The linkage is a 5 kg carriage on x and z slides with a pitch hinge, welded to the torso
     through a roll hinge with a torsional spring: y and yaw are held rigidly, roll "slightly flexible", x, z and
     pitch free. The controller's model does not include it (the paper: "unmodeled disturbance").
     The carriage's joints come after the robot's in qpos/qvel, so the robot's indices are those of hume_scene.xml. -->
<mujoco model="hume_planar_scene">
  <include file="hume_scene.xml"/>
  <worldbody>
    <body name="planarizer_carriage" pos="0 0 0.95">
      <joint name="planarizer_x" type="slide" axis="1 0 0" damping="1"/>
      <joint name="planarizer_z" type="slide" axis="0 0 1" damping="1"/>
      <joint name="planarizer_pitch" type="hinge" axis="0 1 0" damping="0.1"/>
      <inertial pos="0 0 0" mass="5.0" diaginertia="0.05 0.05 0.05"/>
      <geom class="visual" type="box" size="0.03 0.03 0.03" pos="-0.2 0 0.3" rgba="0.2 0.5 0.8 1"/>
      <body name="planarizer_roll_link" pos="0 0 0">
        <joint name="planarizer_roll" type="hinge" axis="1 0 0" stiffness="300" damping="5"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.001 0.001 0.001"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <weld name="planarizer" body1="planarizer_roll_link" body2="torso" solref="0.004 1"/>
  </equality>
</mujoco>

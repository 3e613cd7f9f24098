<?xml version="1.0"?>
<!-- A UR5e-like 6-DOF arm with a parallel-jaw gripper, built from primitive shapes for bbsea.
     Joint origins follow UR5e's published standard DH parameters:
       d1 = 0.1625, a2 = -0.425, a3 = -0.3922, d4 = 0.1333, d5 = 0.0997, d6 = 0.0996,
       alpha = [pi/2, 0, 0, pi/2, -pi/2, 0].
     The base is turned by pi about z so that the zero pose reaches along +x (the table's front).
     Masses are UR5e's published link masses; inertias are those of the collision primitives.
     The fingers are prismatic: each joint value is that finger's distance from the centre line,
     0 (closed) to 0.0425 (open, 85 mm between the pads). Tool centre point: 0.10 m along the
     flange's z axis (frame `tcp`). -->
<robot name="ur5e_gripper">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="4.0"/>
      <inertia ixx="0.0089" ixy="0" ixz="0" iyy="0.0089" iyz="0" izz="0.0113"/></inertial>
    <collision><origin xyz="0 0 0.045"/><geometry><cylinder radius="0.075" length="0.09"/></geometry></collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="150" velocity="3.14"/>
  </joint>
  <link name="shoulder_link">
    <inertial><origin xyz="0 0 0.13"/><mass value="3.761"/>
      <inertia ixx="0.0102" ixy="0" ixz="0" iyy="0.0102" iyz="0" izz="0.0067"/></inertial>
    <collision><origin xyz="0 0 0.135"/><geometry><cylinder radius="0.06" length="0.09"/></geometry></collision>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0 0.1625" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="150" velocity="3.14"/>
  </joint>
  <link name="upper_arm_link">
    <inertial><origin xyz="-0.2125 0 0"/><mass value="8.058"/>
      <inertia ixx="0.0117" ixy="0" ixz="0" iyy="0.1272" iyz="0" izz="0.1272"/></inertial>
    <collision><origin xyz="-0.2125 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.054" length="0.33"/></geometry></collision>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="-0.425 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="150" velocity="3.14"/>
  </joint>
  <link name="forearm_link">
    <inertial><origin xyz="-0.196 0 0"/><mass value="2.846"/>
      <inertia ixx="0.0029" ixy="0" ixz="0" iyy="0.0380" iyz="0" izz="0.0380"/></inertial>
    <collision><origin xyz="-0.196 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.045" length="0.30"/></geometry></collision>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="-0.3922 0 0.1333"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="28" velocity="6.28"/>
  </joint>
  <link name="wrist_1_link">
    <inertial><origin xyz="0 0 0"/><mass value="1.37"/>
      <inertia ixx="0.0016" ixy="0" ixz="0" iyy="0.0016" iyz="0" izz="0.0011"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.04" length="0.09"/></geometry></collision>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="28" velocity="6.28"/>
  </joint>
  <link name="wrist_2_link">
    <inertial><origin xyz="0 0 0.0997"/><mass value="1.3"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0010"/></inertial>
    <collision><origin xyz="0 0 0.0997"/><geometry><cylinder radius="0.04" length="0.08"/></geometry></collision>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0 0 0.0997" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="28" velocity="6.28"/>
  </joint>
  <link name="wrist_3_link">
    <inertial><origin xyz="0 0 0.08"/><mass value="0.365"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/></inertial>
    <collision><origin xyz="0 0 0.075"/><geometry><cylinder radius="0.038" length="0.05"/></geometry></collision>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="gripper_link"/>
    <origin xyz="0 0 0.0996"/>
  </joint>
  <link name="gripper_link">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.6"/>
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0008"/></inertial>
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.04 0.13 0.05"/></geometry></collision>
  </link>
  <joint name="left_finger_joint" type="prismatic">
    <parent link="gripper_link"/><child link="left_finger"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.0425" effort="40" velocity="0.2"/>
  </joint>
  <link name="left_finger">
    <inertial><origin xyz="0 0.006 0.08"/><mass value="0.05"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.000005"/></inertial>
    <collision><origin xyz="0 0.006 0.08"/><geometry><box size="0.024 0.012 0.06"/></geometry></collision>
  </link>
  <joint name="right_finger_joint" type="prismatic">
    <parent link="gripper_link"/><child link="right_finger"/>
    <origin xyz="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.0425" effort="40" velocity="0.2"/>
  </joint>
  <link name="right_finger">
    <inertial><origin xyz="0 -0.006 0.08"/><mass value="0.05"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.000005"/></inertial>
    <collision><origin xyz="0 -0.006 0.08"/><geometry><box size="0.024 0.012 0.06"/></geometry></collision>
  </link>
</robot>

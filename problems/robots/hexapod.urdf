<?xml version="1.0"?>
<!-- forcedist hexapod: a PhantomX-class six-legged walker, written for this project.
     Total mass 2.64 kg: body 1.20 kg (plates, controller, 3S LiPo), each leg 0.24 kg
     (coxa 0.070, femur 0.090, tibia 0.080 kg, each with its Dynamixel AX-12A servo).
     Legs: coxa 0.052 m, femur 0.082 m, tibia 0.140 m. Joints: coxa yaws about the
     body z axis; femur and tibia pitch about the leg's horizontal axis (positive
     lifts). Effort limits 1.5 N m, the AX-12A stall torque at 12 V; velocity 6.17 rad/s.
     Contact frames: L1_foot ... R3_foot at the tibia tips. Inertias are those of boxes
     and cylinders; no meshes. -->
<robot name="forcedist_hexapod">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00281" ixy="0" ixz="0" iyy="0.00701" iyz="0" izz="0.00932"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.26 0.16 0.05"/></geometry>
    </visual>
  </link>

  <!-- leg L1: mounted at (0.12, 0.06) m, pointing 45.0 deg -->
  <joint name="L1_coxa" type="revolute">
    <parent link="base_link"/>
    <child link="L1_coxa_link"/>
    <origin xyz="0.12 0.06 0" rpy="0 0 0.785398"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3" upper="1.3" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="L1_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.42917e-05" ixy="0" ixz="0" iyy="2.29192e-05" iyz="0" izz="2.29192e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <geometry><box size="0.052 0.035 0.035"/></geometry>
    </visual>
  </link>

  <joint name="L1_femur" type="revolute">
    <parent link="L1_coxa_link"/>
    <child link="L1_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.6" upper="1.6" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="L1_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="1.59375e-05" ixy="0" ixz="0" iyy="5.718e-05" iyz="0" izz="5.96175e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <geometry><box size="0.082 0.035 0.030"/></geometry>
    </visual>
  </link>

  <joint name="L1_tibia" type="revolute">
    <parent link="L1_femur_link"/>
    <child link="L1_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.4" upper="1" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="L1_tibia_link">
    <inertial>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="5.76e-06" ixy="0" ixz="0" iyy="0.000133547" iyz="0" izz="0.000133547"/>
    </inertial>
    <visual>
      <origin xyz="0.07 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.012" length="0.14"/></geometry>
    </visual>
  </link>

  <joint name="L1_foot_fixed" type="fixed">
    <parent link="L1_tibia_link"/>
    <child link="L1_foot"/>
    <origin xyz="0.14 0 0" rpy="0 0 0"/>
  </joint>
  <link name="L1_foot">
    <visual>
      <geometry><sphere radius="0.012"/></geometry>
    </visual>
  </link>

  <!-- leg L2: mounted at (0.0, 0.1) m, pointing 90.0 deg -->
  <joint name="L2_coxa" type="revolute">
    <parent link="base_link"/>
    <child link="L2_coxa_link"/>
    <origin xyz="0 0.1 0" rpy="0 0 1.5708"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3" upper="1.3" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="L2_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.42917e-05" ixy="0" ixz="0" iyy="2.29192e-05" iyz="0" izz="2.29192e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <geometry><box size="0.052 0.035 0.035"/></geometry>
    </visual>
  </link>

  <joint name="L2_femur" type="revolute">
    <parent link="L2_coxa_link"/>
    <child link="L2_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.6" upper="1.6" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="L2_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="1.59375e-05" ixy="0" ixz="0" iyy="5.718e-05" iyz="0" izz="5.96175e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <geometry><box size="0.082 0.035 0.030"/></geometry>
    </visual>
  </link>

  <joint name="L2_tibia" type="revolute">
    <parent link="L2_femur_link"/>
    <child link="L2_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.4" upper="1" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="L2_tibia_link">
    <inertial>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="5.76e-06" ixy="0" ixz="0" iyy="0.000133547" iyz="0" izz="0.000133547"/>
    </inertial>
    <visual>
      <origin xyz="0.07 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.012" length="0.14"/></geometry>
    </visual>
  </link>

  <joint name="L2_foot_fixed" type="fixed">
    <parent link="L2_tibia_link"/>
    <child link="L2_foot"/>
    <origin xyz="0.14 0 0" rpy="0 0 0"/>
  </joint>
  <link name="L2_foot">
    <visual>
      <geometry><sphere radius="0.012"/></geometry>
    </visual>
  </link>

  <!-- leg L3: mounted at (-0.12, 0.06) m, pointing 135.0 deg -->
  <joint name="L3_coxa" type="revolute">
    <parent link="base_link"/>
    <child link="L3_coxa_link"/>
    <origin xyz="-0.12 0.06 0" rpy="0 0 2.35619"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3" upper="1.3" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="L3_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.42917e-05" ixy="0" ixz="0" iyy="2.29192e-05" iyz="0" izz="2.29192e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <geometry><box size="0.052 0.035 0.035"/></geometry>
    </visual>
  </link>

  <joint name="L3_femur" type="revolute">
    <parent link="L3_coxa_link"/>
    <child link="L3_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.6" upper="1.6" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="L3_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="1.59375e-05" ixy="0" ixz="0" iyy="5.718e-05" iyz="0" izz="5.96175e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <geometry><box size="0.082 0.035 0.030"/></geometry>
    </visual>
  </link>

  <joint name="L3_tibia" type="revolute">
    <parent link="L3_femur_link"/>
    <child link="L3_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.4" upper="1" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="L3_tibia_link">
    <inertial>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="5.76e-06" ixy="0" ixz="0" iyy="0.000133547" iyz="0" izz="0.000133547"/>
    </inertial>
    <visual>
      <origin xyz="0.07 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.012" length="0.14"/></geometry>
    </visual>
  </link>

  <joint name="L3_foot_fixed" type="fixed">
    <parent link="L3_tibia_link"/>
    <child link="L3_foot"/>
    <origin xyz="0.14 0 0" rpy="0 0 0"/>
  </joint>
  <link name="L3_foot">
    <visual>
      <geometry><sphere radius="0.012"/></geometry>
    </visual>
  </link>

  <!-- leg R1: mounted at (0.12, -0.06) m, pointing -45.0 deg -->
  <joint name="R1_coxa" type="revolute">
    <parent link="base_link"/>
    <child link="R1_coxa_link"/>
    <origin xyz="0.12 -0.06 0" rpy="0 0 -0.785398"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3" upper="1.3" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="R1_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.42917e-05" ixy="0" ixz="0" iyy="2.29192e-05" iyz="0" izz="2.29192e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <geometry><box size="0.052 0.035 0.035"/></geometry>
    </visual>
  </link>

  <joint name="R1_femur" type="revolute">
    <parent link="R1_coxa_link"/>
    <child link="R1_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.6" upper="1.6" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="R1_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="1.59375e-05" ixy="0" ixz="0" iyy="5.718e-05" iyz="0" izz="5.96175e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <geometry><box size="0.082 0.035 0.030"/></geometry>
    </visual>
  </link>

  <joint name="R1_tibia" type="revolute">
    <parent link="R1_femur_link"/>
    <child link="R1_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.4" upper="1" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="R1_tibia_link">
    <inertial>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="5.76e-06" ixy="0" ixz="0" iyy="0.000133547" iyz="0" izz="0.000133547"/>
    </inertial>
    <visual>
      <origin xyz="0.07 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.012" length="0.14"/></geometry>
    </visual>
  </link>

  <joint name="R1_foot_fixed" type="fixed">
    <parent link="R1_tibia_link"/>
    <child link="R1_foot"/>
    <origin xyz="0.14 0 0" rpy="0 0 0"/>
  </joint>
  <link name="R1_foot">
    <visual>
      <geometry><sphere radius="0.012"/></geometry>
    </visual>
  </link>

  <!-- leg R2: mounted at (0.0, -0.1) m, pointing -90.0 deg -->
  <joint name="R2_coxa" type="revolute">
    <parent link="base_link"/>
    <child link="R2_coxa_link"/>
    <origin xyz="0 -0.1 0" rpy="0 0 -1.5708"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3" upper="1.3" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="R2_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.42917e-05" ixy="0" ixz="0" iyy="2.29192e-05" iyz="0" izz="2.29192e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <geometry><box size="0.052 0.035 0.035"/></geometry>
    </visual>
  </link>

  <joint name="R2_femur" type="revolute">
    <parent link="R2_coxa_link"/>
    <child link="R2_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.6" upper="1.6" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="R2_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="1.59375e-05" ixy="0" ixz="0" iyy="5.718e-05" iyz="0" izz="5.96175e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <geometry><box size="0.082 0.035 0.030"/></geometry>
    </visual>
  </link>

  <joint name="R2_tibia" type="revolute">
    <parent link="R2_femur_link"/>
    <child link="R2_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.4" upper="1" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="R2_tibia_link">
    <inertial>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="5.76e-06" ixy="0" ixz="0" iyy="0.000133547" iyz="0" izz="0.000133547"/>
    </inertial>
    <visual>
      <origin xyz="0.07 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.012" length="0.14"/></geometry>
    </visual>
  </link>

  <joint name="R2_foot_fixed" type="fixed">
    <parent link="R2_tibia_link"/>
    <child link="R2_foot"/>
    <origin xyz="0.14 0 0" rpy="0 0 0"/>
  </joint>
  <link name="R2_foot">
    <visual>
      <geometry><sphere radius="0.012"/></geometry>
    </visual>
  </link>

  <!-- leg R3: mounted at (-0.12, -0.06) m, pointing -135.0 deg -->
  <joint name="R3_coxa" type="revolute">
    <parent link="base_link"/>
    <child link="R3_coxa_link"/>
    <origin xyz="-0.12 -0.06 0" rpy="0 0 -2.35619"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3" upper="1.3" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="R3_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="1.42917e-05" ixy="0" ixz="0" iyy="2.29192e-05" iyz="0" izz="2.29192e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <geometry><box size="0.052 0.035 0.035"/></geometry>
    </visual>
  </link>

  <joint name="R3_femur" type="revolute">
    <parent link="R3_coxa_link"/>
    <child link="R3_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.6" upper="1.6" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="R3_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="1.59375e-05" ixy="0" ixz="0" iyy="5.718e-05" iyz="0" izz="5.96175e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <geometry><box size="0.082 0.035 0.030"/></geometry>
    </visual>
  </link>

  <joint name="R3_tibia" type="revolute">
    <parent link="R3_femur_link"/>
    <child link="R3_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.4" upper="1" effort="1.5" velocity="6.17"/>
  </joint>

  <link name="R3_tibia_link">
    <inertial>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="5.76e-06" ixy="0" ixz="0" iyy="0.000133547" iyz="0" izz="0.000133547"/>
    </inertial>
    <visual>
      <origin xyz="0.07 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.012" length="0.14"/></geometry>
    </visual>
  </link>

  <joint name="R3_foot_fixed" type="fixed">
    <parent link="R3_tibia_link"/>
    <child link="R3_foot"/>
    <origin xyz="0.14 0 0" rpy="0 0 0"/>
  </joint>
  <link name="R3_foot">
    <visual>
      <geometry><sphere radius="0.012"/></geometry>
    </visual>
  </link>

</robot>

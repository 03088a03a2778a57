<?xml version="1.0"?>
<!-- forcedist quadruped: a 12 kg-class four-legged robot (Unitree Go1 proportions),
     written for this project. Total mass 12.64 kg: trunk 5.20 kg (0.38 x 0.094 x
     0.114 m box), each leg 1.86 kg (hip 0.68, thigh 1.01, calf 0.17 kg). Hip
     abduction (x axis) at (+-0.1881, +-0.04675) m, thigh joint 0.080 m outboard,
     thigh 0.213 m and calf 0.213 m long, pitch about y (positive swings the foot
     backwards for the thigh, forwards-up for the calf as in Go1). Effort limits
     23.7 N m (hip, thigh) and 35.55 N m (knee), the Go1 actuator peak torques.
     Contact frames FL_foot, FR_foot, HL_foot, HR_foot at the calf tips.
     Inertias of boxes and cylinders; no meshes. -->
<robot name="forcedist_quadruped">
  <link name="trunk">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5.2"/>
      <inertia ixx="0.00946053" ixy="0" ixz="0" iyy="0.0682049" iyz="0" izz="0.0664023"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.38 0.094 0.114"/></geometry>
    </visual>
  </link>

  <!-- leg FL -->
  <joint name="FL_hip_joint" type="revolute">
    <parent link="trunk"/>
    <child link="FL_hip"/>
    <origin xyz="0.1881 0.04675 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.863" upper="0.863" effort="23.7" velocity="30.1"/>
  </joint>

  <link name="FL_hip">
    <inertial>
      <origin xyz="0 0.04 0" rpy="0 0 0"/>
      <mass value="0.68"/>
      <inertia ixx="0.000450387" ixy="0" ixz="0" iyy="0.000450387" iyz="0" izz="0.00071944"/>
    </inertial>
    <visual>
      <origin xyz="0 0.04 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.046" length="0.04"/></geometry>
    </visual>
  </link>

  <joint name="FL_thigh_joint" type="revolute">
    <parent link="FL_hip"/>
    <child link="FL_thigh"/>
    <origin xyz="0 0.08 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.686" upper="4.501" effort="23.7" velocity="30.1"/>
  </joint>

  <link name="FL_thigh">
    <inertial>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <mass value="1.01"/>
      <inertia ixx="0.00391585" ixy="0" ixz="0" iyy="0.00389431" iyz="0" izz="0.000173047"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <geometry><box size="0.03 0.034 0.213"/></geometry>
    </visual>
  </link>

  <joint name="FL_calf_joint" type="revolute">
    <parent link="FL_thigh"/>
    <child link="FL_calf"/>
    <origin xyz="0 0 -0.213" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.818" upper="-0.888" effort="35.55" velocity="20.06"/>
  </joint>

  <link name="FL_calf">
    <inertial>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.000646978" ixy="0" ixz="0" iyy="0.000646978" iyz="0" izz="8.5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.213"/></geometry>
    </visual>
  </link>

  <joint name="FL_foot_fixed" type="fixed">
    <parent link="FL_calf"/>
    <child link="FL_foot"/>
    <origin xyz="0 0 -0.213" rpy="0 0 0"/>
  </joint>
  <link name="FL_foot">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
    </visual>
  </link>

  <!-- leg FR -->
  <joint name="FR_hip_joint" type="revolute">
    <parent link="trunk"/>
    <child link="FR_hip"/>
    <origin xyz="0.1881 -0.04675 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.863" upper="0.863" effort="23.7" velocity="30.1"/>
  </joint>

  <link name="FR_hip">
    <inertial>
      <origin xyz="0 -0.04 0" rpy="0 0 0"/>
      <mass value="0.68"/>
      <inertia ixx="0.000450387" ixy="0" ixz="0" iyy="0.000450387" iyz="0" izz="0.00071944"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.04 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.046" length="0.04"/></geometry>
    </visual>
  </link>

  <joint name="FR_thigh_joint" type="revolute">
    <parent link="FR_hip"/>
    <child link="FR_thigh"/>
    <origin xyz="0 -0.08 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.686" upper="4.501" effort="23.7" velocity="30.1"/>
  </joint>

  <link name="FR_thigh">
    <inertial>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <mass value="1.01"/>
      <inertia ixx="0.00391585" ixy="0" ixz="0" iyy="0.00389431" iyz="0" izz="0.000173047"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <geometry><box size="0.03 0.034 0.213"/></geometry>
    </visual>
  </link>

  <joint name="FR_calf_joint" type="revolute">
    <parent link="FR_thigh"/>
    <child link="FR_calf"/>
    <origin xyz="0 0 -0.213" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.818" upper="-0.888" effort="35.55" velocity="20.06"/>
  </joint>

  <link name="FR_calf">
    <inertial>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.000646978" ixy="0" ixz="0" iyy="0.000646978" iyz="0" izz="8.5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.213"/></geometry>
    </visual>
  </link>

  <joint name="FR_foot_fixed" type="fixed">
    <parent link="FR_calf"/>
    <child link="FR_foot"/>
    <origin xyz="0 0 -0.213" rpy="0 0 0"/>
  </joint>
  <link name="FR_foot">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
    </visual>
  </link>

  <!-- leg HL -->
  <joint name="HL_hip_joint" type="revolute">
    <parent link="trunk"/>
    <child link="HL_hip"/>
    <origin xyz="-0.1881 0.04675 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.863" upper="0.863" effort="23.7" velocity="30.1"/>
  </joint>

  <link name="HL_hip">
    <inertial>
      <origin xyz="0 0.04 0" rpy="0 0 0"/>
      <mass value="0.68"/>
      <inertia ixx="0.000450387" ixy="0" ixz="0" iyy="0.000450387" iyz="0" izz="0.00071944"/>
    </inertial>
    <visual>
      <origin xyz="0 0.04 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.046" length="0.04"/></geometry>
    </visual>
  </link>

  <joint name="HL_thigh_joint" type="revolute">
    <parent link="HL_hip"/>
    <child link="HL_thigh"/>
    <origin xyz="0 0.08 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.686" upper="4.501" effort="23.7" velocity="30.1"/>
  </joint>

  <link name="HL_thigh">
    <inertial>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <mass value="1.01"/>
      <inertia ixx="0.00391585" ixy="0" ixz="0" iyy="0.00389431" iyz="0" izz="0.000173047"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <geometry><box size="0.03 0.034 0.213"/></geometry>
    </visual>
  </link>

  <joint name="HL_calf_joint" type="revolute">
    <parent link="HL_thigh"/>
    <child link="HL_calf"/>
    <origin xyz="0 0 -0.213" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.818" upper="-0.888" effort="35.55" velocity="20.06"/>
  </joint>

  <link name="HL_calf">
    <inertial>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.000646978" ixy="0" ixz="0" iyy="0.000646978" iyz="0" izz="8.5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.213"/></geometry>
    </visual>
  </link>

  <joint name="HL_foot_fixed" type="fixed">
    <parent link="HL_calf"/>
    <child link="HL_foot"/>
    <origin xyz="0 0 -0.213" rpy="0 0 0"/>
  </joint>
  <link name="HL_foot">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
    </visual>
  </link>

  <!-- leg HR -->
  <joint name="HR_hip_joint" type="revolute">
    <parent link="trunk"/>
    <child link="HR_hip"/>
    <origin xyz="-0.1881 -0.04675 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.863" upper="0.863" effort="23.7" velocity="30.1"/>
  </joint>

  <link name="HR_hip">
    <inertial>
      <origin xyz="0 -0.04 0" rpy="0 0 0"/>
      <mass value="0.68"/>
      <inertia ixx="0.000450387" ixy="0" ixz="0" iyy="0.000450387" iyz="0" izz="0.00071944"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.04 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.046" length="0.04"/></geometry>
    </visual>
  </link>

  <joint name="HR_thigh_joint" type="revolute">
    <parent link="HR_hip"/>
    <child link="HR_thigh"/>
    <origin xyz="0 -0.08 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.686" upper="4.501" effort="23.7" velocity="30.1"/>
  </joint>

  <link name="HR_thigh">
    <inertial>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <mass value="1.01"/>
      <inertia ixx="0.00391585" ixy="0" ixz="0" iyy="0.00389431" iyz="0" izz="0.000173047"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <geometry><box size="0.03 0.034 0.213"/></geometry>
    </visual>
  </link>

  <joint name="HR_calf_joint" type="revolute">
    <parent link="HR_thigh"/>
    <child link="HR_calf"/>
    <origin xyz="0 0 -0.213" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.818" upper="-0.888" effort="35.55" velocity="20.06"/>
  </joint>

  <link name="HR_calf">
    <inertial>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.000646978" ixy="0" ixz="0" iyy="0.000646978" iyz="0" izz="8.5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1065" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.213"/></geometry>
    </visual>
  </link>

  <joint name="HR_foot_fixed" type="fixed">
    <parent link="HR_calf"/>
    <child link="HR_foot"/>
    <origin xyz="0 0 -0.213" rpy="0 0 0"/>
  </joint>
  <link name="HR_foot">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
    </visual>
  </link>

</robot>

<robot name="talos">
  <material name="FlatBlack">
    <color rgba="0.1 0.1 0.1 1" />
  </material>
  
  
  
  
  
  
  
  
  
  
  
  
  
  
  
  
  
  
  
  
  
  <link name="base_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="-0.08222 0.00838 -0.07261" />
      <mass value="13.53810" />
      <inertia ixx="0.06989000000" ixy="-0.00011700000" ixz="0.00023000000" iyy="0.03998200000" iyz="-0.00132500000" izz="0.08234500000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/torso/base_link.STL" scale="1 1 1" />
      </geometry>
      <material name="LightGrey" />
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/torso/base_link_collision.STL" scale="1 1 1" />
      </geometry>
    </collision>
  </link>
  <link name="leg_left_1_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="0.02320 -0.00009 0.04949" />
      <mass value="1.88569" />
      <inertia ixx="0.00384800000" ixy="0.00003200000" ixz="-0.00082600000" iyy="0.00599400000" iyz="0.00007800000" izz="0.00322200000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_z_lo_res.stl" scale="1 1.0 1" />
      </geometry>
      <material name="DarkGrey" />
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_z_collision.stl" scale="1 1.0 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_left_1_joint" type="revolute">
    <parent link="base_link" />
    <child link="leg_left_1_link" />
    <origin rpy="0.0 0.0 0.0" xyz="-0.02 0.085 -0.27105" />
    <axis xyz="0 0 1" />
    <limit effort="100" lower="-0.349065850399" upper="1.57079632679" velocity="3.87" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="leg_left_2_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="0.01583 -0.00021 0.00619" />
      <mass value="2.37607" />
      <inertia ixx="0.00342100000" ixy="-0.00011300000" ixz="-0.00022500000" iyy="0.00402400000" iyz="-0.00003100000" izz="0.00416400000" />
    </inertial>
    <visual>
      <origin rpy="0  0  0" xyz="0 0 0.0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_x_lo_res.stl" scale="1 1.0 1" />
      </geometry>
      <material name="DarkGrey" />
    </visual>
    <collision>
      <origin rpy="0  0  0" xyz="0 0 0.0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_x_collision.stl" scale="1 1.0 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_left_2_joint" type="revolute">
    <parent link="leg_left_1_link" />
    <child link="leg_left_2_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.00000 0.00000 0.00000" />
    <axis xyz="1 0 0" />
    <limit effort="160" lower="-0.5236" upper="0.5236" velocity="5.8" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="leg_left_3_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="0.00658 0.06563 -0.17278" />
      <mass value="6.82734" />
      <inertia ixx="0.12390600000" ixy="-0.000412" ixz="-0.00205900000" iyy="0.10844700000" iyz="0.016725" izz="0.02781200000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_y_lo_res.stl" scale="1 1.0 1" />
      </geometry>
      <material name="DarkGrey" />
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_y_collision.stl" scale="1 1.0 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_left_3_joint" type="revolute">
    <parent link="leg_left_2_link" />
    <child link="leg_left_3_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.00000 0.00000 0.00000" />
    <axis xyz="0 1 0" />
    <limit effort="160" lower="-2.095" upper="0.7" velocity="5.8" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="leg_left_4_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="0.01520 0.02331 -0.12063" />
      <mass value="3.63668" />
      <inertia ixx="0.03531500000" ixy="2.9e-05" ixz="-0.00016600000" iyy="0.02933600000" iyz="-0.001305" izz="0.01174000000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/knee_lo_res.stl" scale="1 1.0 1" />
      </geometry>
      <material name="DarkGrey" />
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/knee_collision.stl" scale="1 1.0 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_left_4_joint" type="revolute">
    <parent link="leg_left_3_link" />
    <child link="leg_left_4_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.00000 0.00000 -0.38000" />
    <axis xyz="0 1 0" />
    <limit effort="300" lower="0" upper="2.618" velocity="7" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="leg_left_5_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="-0.01106 0.04708 0.05271" />
      <mass value="1.24433" />
      <inertia ixx="0.01148700000" ixy="-0.000686" ixz="-0.00052600000" iyy="0.00952600000" iyz="0.002633" izz="0.00390800000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/ankle_Y_lo_res.stl" scale="1 1.0 1" />
      </geometry>
      <material name="Grey" />
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/ankle_Y_collision.stl" scale="1 1.0 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_left_5_joint" type="revolute">
    <parent link="leg_left_4_link" />
    <child link="leg_left_5_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.00000 0.00000 -0.32500" />
    <axis xyz="0 1 0" />
    <limit effort="160" lower="-1.309" upper="0.768" velocity="5.8" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="leg_left_6_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="-0.02087 -0.00019 -0.06059" />
      <mass value="1.59457" />
      <inertia ixx="0.00383800000" ixy="0.00001600000" ixz="-0.00104100000" iyy="0.00657200000" iyz="-0.00001700000" izz="0.00504400000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/ankle_X_lo_res.stl" scale="1 1.0 1" />
      </geometry>
      <material name="Grey" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/ankle_X_collision.stl" scale="1 1 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_left_6_joint" type="revolute">
    <parent link="leg_left_5_link" />
    <child link="leg_left_6_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.00000 0.00000 0.00000" />
    <axis xyz="1 0 0" />
    <limit effort="100" lower="-0.5236" upper="0.5236" velocity="4.8" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="left_sole_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <mass value="0.01" />
      <inertia ixx="0.0001" ixy="0.0" ixz="0.0" iyy="0.0001" iyz="0.0" izz="0.0001" />
    </inertial>
  </link>
  <joint name="leg_left_sole_fix_joint" type="fixed">
    <parent link="leg_left_6_link" />
    <child link="left_sole_link" />
    <origin rpy="0 0 0" xyz="0.00 0.00 -0.107" />
    <axis xyz="1 0 0" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="leg_right_1_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="0.02320 -0.00009 0.04949" />
      <mass value="1.88569" />
      <inertia ixx="0.00384800000" ixy="0.00003200000" ixz="-0.00082600000" iyy="0.00599400000" iyz="0.00007800000" izz="0.00322200000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_z_lo_res.stl" scale="1 -1.0 1" />
      </geometry>
      <material name="DarkGrey" />
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_z_collision.stl" scale="1 -1.0 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_right_1_joint" type="revolute">
    <parent link="base_link" />
    <child link="leg_right_1_link" />
    <origin rpy="0.0 0.0 0.0" xyz="-0.02 -0.085 -0.27105" />
    <axis xyz="0 0 1" />
    <limit effort="100" lower="-1.57079632679" upper="0.349065850399" velocity="3.87" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="leg_right_2_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="0.01583 -0.00021 0.00619" />
      <mass value="2.37607" />
      <inertia ixx="0.00342100000" ixy="-0.00011300000" ixz="-0.00022500000" iyy="0.00402400000" iyz="-0.00003100000" izz="0.00416400000" />
    </inertial>
    <visual>
      <origin rpy="0  0  0" xyz="0 0 0.0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_x_lo_res.stl" scale="1 -1.0 1" />
      </geometry>
      <material name="DarkGrey" />
    </visual>
    <collision>
      <origin rpy="0  0  0" xyz="0 0 0.0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_x_collision.stl" scale="1 -1.0 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_right_2_joint" type="revolute">
    <parent link="leg_right_1_link" />
    <child link="leg_right_2_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.00000 0.00000 0.00000" />
    <axis xyz="1 0 0" />
    <limit effort="160" lower="-0.5236" upper="0.5236" velocity="5.8" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="leg_right_3_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="0.00658 -0.06563 -0.17278" />
      <mass value="6.82734" />
      <inertia ixx="0.12390600000" ixy="0.000412" ixz="-0.00205900000" iyy="0.10844700000" iyz="-0.016725" izz="0.02781200000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_y_lo_res.stl" scale="1 -1.0 1" />
      </geometry>
      <material name="DarkGrey" />
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/hip_y_collision.stl" scale="1 -1.0 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_right_3_joint" type="revolute">
    <parent link="leg_right_2_link" />
    <child link="leg_right_3_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.00000 0.00000 0.00000" />
    <axis xyz="0 1 0" />
    <limit effort="160" lower="-2.095" upper="0.7" velocity="5.8" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="leg_right_4_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="0.01520 -0.02331 -0.12063" />
      <mass value="3.63668" />
      <inertia ixx="0.03531500000" ixy="-2.9e-05" ixz="-0.00016600000" iyy="0.02933600000" iyz="0.001305" izz="0.01174000000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/knee_lo_res.stl" scale="1 -1.0 1" />
      </geometry>
      <material name="DarkGrey" />
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/knee_collision.stl" scale="1 -1.0 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_right_4_joint" type="revolute">
    <parent link="leg_right_3_link" />
    <child link="leg_right_4_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.00000 0.00000 -0.38000" />
    <axis xyz="0 1 0" />
    <limit effort="300" lower="0" upper="2.618" velocity="7" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="leg_right_5_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="-0.01106 -0.04708 0.05271" />
      <mass value="1.24433" />
      <inertia ixx="0.01148700000" ixy="0.000686" ixz="-0.00052600000" iyy="0.00952600000" iyz="-0.002633" izz="0.00390800000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/ankle_Y_lo_res.stl" scale="1 -1.0 1" />
      </geometry>
      <material name="Grey" />
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/ankle_Y_collision.stl" scale="1 -1.0 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_right_5_joint" type="revolute">
    <parent link="leg_right_4_link" />
    <child link="leg_right_5_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.00000 0.00000 -0.32500" />
    <axis xyz="0 1 0" />
    <limit effort="160" lower="-1.309" upper="0.768" velocity="5.8" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="leg_right_6_link">
    <inertial>
      <origin rpy="0.00000 0.00000 0.00000" xyz="-0.02087 -0.00019 -0.06059" />
      <mass value="1.59457" />
      <inertia ixx="0.00383800000" ixy="0.00001600000" ixz="-0.00104100000" iyy="0.00657200000" iyz="-0.00001700000" izz="0.00504400000" />
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/ankle_X_lo_res.stl" scale="1 -1.0 1" />
      </geometry>
      <material name="Grey" />
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/talos_data/meshes/v2/ankle_X_collision.stl" scale="1 -1 1" />
      </geometry>
    </collision>
  </link>
  <joint name="leg_right_6_joint" type="revolute">
    <parent link="leg_right_5_link" />
    <child link="leg_right_6_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.00000 0.00000 0.00000" />
    <axis xyz="1 0 0" />
    <limit effort="100" lower="-0.5236" upper="0.5236" velocity="4.8" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  
  <link name="right_sole_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <mass value="0.01" />
      <inertia ixx="0.0001" ixy="0.0" ixz="0.0" iyy="0.0001" iyz="0.0" izz="0.0001" />
    </inertial>
  </link>
  <joint name="leg_right_sole_fix_joint" type="fixed">
    <parent link="leg_right_6_link" />
    <child link="right_sole_link" />
    <origin rpy="0 0 0" xyz="0.00 0.00 -0.107" />
    <axis xyz="1 0 0" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <material name="Blue">
    <color rgba="0.0 0.0 0.8 1.0" />
  </material>
  <material name="Green">
    <color rgba="0.0 0.8 0.0 1.0" />
  </material>
  <material name="Grey">
    <color rgba="0.7 0.7 0.7 1.0" />
  </material>
  <material name="LightGrey">
    <color rgba="0.9 0.9 0.9 1.0" />
  </material>
  <material name="DarkGrey">
    <color rgba="0.2 0.2 0.2 1.0" />
  </material>
  <material name="Red">
    <color rgba="0.8 0.0 0.0 1.0" />
  </material>
  <material name="White">
    <color rgba="1.0 1.0 1.0 1.0" />
  </material>
  <material name="Orange">
    <color rgba="1.0 0.5 0.0 1.0" />
  </material>
</robot>